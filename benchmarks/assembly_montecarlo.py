"""The paper's assembly job on many virtual cells, three ways (issue 5, "What it must show"):
a thin wrapper over `robline twin` (its cells, its Dask cluster, its oracle), with this
issue's tables and bars.

    .venv/bin/python benchmarks/assembly_montecarlo.py [--seeds 200] [--first-seed 0]
        [--jobs 2] [--quick] [--ways off on oracle] [--oracle-without-noise] [--json out.json]
        [--task TASK [--uncalibrated TASK]] [--cell CELL_FILE] [--sim CELL_FILE]

Any cell and task: `--task` is the calibrated task (way "on"; default
`tasks/assembly.yaml`), `--uncalibrated` the task "off" and the oracle run (default: with
`--task`, that task without its `calibrate` steps; else `tasks/assembly_uncalibrated.yaml`),
`--cell` a cell file to run them on instead of the one they name (`--sim`: another virtual
cell of the same cell). For example the UR5:

    .venv/bin/python benchmarks/assembly_montecarlo.py --task tasks/ur5_assembly.yaml

Each seed s is one virtual cell of the task's cell (by default `cells/scara_assembly.yaml`)
drawn by its `simulation:` section as shipped (robot kinematic errors, tool TCF errors, part deliveries up to 2 mm and
5°, repeatability 0.025 mm): `VirtualCell.from_file(cell file, seed=s)`, exactly as
`robline run --seed s` draws it (the database records that file as its virtual cell). Every
way runs on the same seeds, so the comparison is paired: the same truth (robot, tools,
parts) and the same repeatability stream (its draws fall on different motions when the
ways move differently).

- **off**: `tasks/assembly_uncalibrated.yaml` (no calibration) on a fresh database of the cell, as
  `robline run` runs it: `Job(script, db)`, the virtual cell started at `start_joints`,
  `job.run(cell)`.
- **on**: `tasks/assembly.yaml` the same way: whatever calibration stages that
  file holds, then the assembly. A run whose check, calibration (refused or failed) or any
  later step fails places nothing more: its unplaced parts count as failures, and the runs
  are also counted separately with their reasons.
- **oracle**: `tasks/assembly_uncalibrated.yaml` planned with the TRUE cell
  (`robline/cli/twin_oracle.py` has the details): the true frames (parts as delivered,
  the tools' true TCFs) written into a fresh database, and the true robot kinematics (the
  true Pinocchio model, its joint offsets folded into the joint placements) with an IK for
  what a 4-axis robot controls (a point and a yaw: the TCF, or the held part when placing).
  It reads the virtual cell's
  truth (`cell.truth`: `robot`, `T_w`, `T_e_tcf`); nothing in robline does. With the
  repeatability noise zeroed it places every part with 0.00000 mm error, so what it shows is
  the robot's repeatability alone: the physical limit of this robot
  (`--oracle-without-noise` shows it).

Placements are scored by `robline.sim.placement_report` against the true holes: the
position error |(dx, dy)| of the part's frame in its hole's axes and its rotation about the
hole's Z. Per way and part: the success rate (met / runs: a part not placed is a failure),
and over the placed parts the mean, standard deviation (ddof 0), 95th percentile and maximum
of the position error [mm] and of |angle error| [deg]. The targets of issue 5, PASS or FAIL:
with compensation on, at least 99.5 % of all placements within tolerance, at most 0.5
percentage points below the oracle, and for every part a position-error standard deviation
at most 1.5x the oracle's; with it off, the tight parts (position tolerance <= 0.0508 mm:
the cylinder in hole3 and block6 in hole6) fail (success below 10 % each). Also the
calibration's motion time (the executed time of the `calibrate` steps) and the run time.

Run time: a default run (200 seeds, 600 runs) took 44 minutes on the 2-core machine with
the calibrated task of 2026-12-13, 17:00 (per run: off 0.4 s, on 24 s, oracle 2 s; the maps'
5 sweeps and images are most of "on"); `--ways on` alone takes about as long. Progress is
printed every 5 % of the runs.

It is a benchmark, not a test: it asserts nothing and tunes nothing (the noise is the cell's).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import sys
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

from robline.cell.loader import CellFile  # noqa: E402
from robline.cli.format import table  # noqa: E402
from robline.cli.run import checked_cell  # noqa: E402
from robline.cli.twin import run_twin  # noqa: E402
from robline.cli.twin_run import CellRecord, CellRun, cell_file, script_of  # noqa: E402
from robline.geometry import DEG, MM  # noqa: E402
from robline.task.steps import Place  # noqa: E402

WAYS = ("off", "on", "oracle")
TASKS = {
    "off": ROOT / "tasks" / "assembly_uncalibrated.yaml",
    "on": ROOT / "tasks" / "assembly.yaml",
    "oracle": ROOT / "tasks" / "assembly_uncalibrated.yaml",
}
DEFAULT_SEEDS = 200
QUICK_SEEDS = 10
#: the issue's bars
ON_MIN_RATE = 99.5  # [%] of all placements
ON_MAX_GAP = 0.5  # [percentage points] below the oracle
STD_RATIO = 1.5  # on's position-error std per part / the oracle's
TIGHT_TOLERANCE = 0.0508 * MM  # parts with a position tolerance up to this are "tight"
OFF_TIGHT_MAX_RATE = 10.0  # [%]: a tight part "fails" with compensation off below this


#: the ways whose task is run without its calibrate steps (`--task` without
#: `--uncalibrated`: the twin's own off and oracle), and a cell file to run every task on
#: instead of its own (`--cell`); set by `main`
UNCALIBRATED: set[str] = set()
CELL: str | None = None

RunRecord = CellRecord  #: one way on one seed (robline.cli.twin_run)


def _item(way: str, seed: int, noise_free: bool, sim: str | None) -> CellRun:
    """The twin's run of a way: its task file; the twin strips the calibrate steps of off
    and oracle (nothing to strip from the uncalibrated task)."""
    return CellRun(str(TASKS[way]), way, seed, sim, noise_free, CELL)


# ---- statistics ------------------------------------------------------------------------
@dataclass(frozen=True)
class PartStats:
    """One part under one way: success over all runs, error distribution over placed ones
    ([mm], [deg]; NaN when nothing was placed)."""

    part: str
    hole: str
    tolerance: float | None  # [m]
    runs: int
    placed: int
    met: int
    pos: tuple[float, float, float, float]  # mean, std, p95, max [mm]
    ang: tuple[float, float, float, float]  # of |angle| [deg]

    @property
    def rate(self) -> float:
        """Success rate [%] (met / runs)."""
        return 100.0 * self.met / self.runs if self.runs else math.nan


def _describe(x: np.ndarray) -> tuple[float, float, float, float]:
    if len(x) == 0:
        return (math.nan,) * 4
    return (float(np.mean(x)), float(np.std(x)), float(np.percentile(x, 95)), float(np.max(x)))


def part_stats(
    records: list[RunRecord], parts: list[tuple[str, str, float | None]]
) -> list[PartStats]:
    """Per part (name, hole, tolerance) over the runs of one way."""
    out = []
    for part, hole, tol in parts:
        got = [p for r in records for p in r.parts if p.part == part]
        placed = [p for p in got if p.placed]
        out.append(
            PartStats(
                part,
                hole,
                tol,
                len(records),
                len(placed),
                sum(p.met for p in got),
                _describe(np.array([p.position_error for p in placed]) / MM),
                _describe(np.abs(np.array([p.angle_error for p in placed])) / DEG),
            )
        )
    return out


def overall_rate(stats: list[PartStats]) -> float:
    """Share [%] of all placements (runs x parts) within tolerance."""
    runs = sum(s.runs for s in stats)
    return 100.0 * sum(s.met for s in stats) / runs if runs else math.nan


def _f(v: float, digits: int = 4) -> str:
    return "-" if math.isnan(v) else f"{v:.{digits}f}"


def stats_table(by_way: dict[str, list[PartStats]]) -> str:
    rows = []
    for way, stats in by_way.items():
        for s in stats:
            rows.append(
                [
                    way,
                    s.part,
                    s.hole,
                    _f(s.tolerance / MM) if s.tolerance else "-",
                    f"{s.met}/{s.runs}",
                    f"{s.rate:.2f}",
                    s.placed,
                    *(_f(v) for v in s.pos),
                    *(_f(v, 3) for v in s.ang),
                ]
            )
        placements = sum(s.runs for s in stats)
        rows.append(
            [
                way,
                "all",
                "",
                "",
                f"{sum(s.met for s in stats)}/{placements}",
                f"{overall_rate(stats):.2f}",
                sum(s.placed for s in stats),
            ]
            + [""] * 8
        )
    head = [
        "way",
        "part",
        "hole",
        "tol mm",
        "met/runs",
        "success %",
        "placed",
        "pos mean",
        "pos std",
        "pos p95",
        "pos max",
        "ang mean",
        "ang std",
        "ang p95",
        "ang max",
    ]
    return table(head, rows, right=list(range(3, 15)))


def targets(by_way: dict[str, list[PartStats]]) -> list[list[str]]:
    """The issue's bars, each [target, measured, PASS | FAIL | n/a]."""
    rows: list[list[str]] = []
    on, oracle, off = by_way.get("on"), by_way.get("oracle"), by_way.get("off")

    def verdict(ok: bool) -> str:
        return "PASS" if ok else "FAIL"

    if on is not None:
        rate = overall_rate(on)
        rows.append(
            [
                f"on: >= {ON_MIN_RATE} % of all placements within tolerance",
                f"{rate:.2f} %",
                verdict(rate >= ON_MIN_RATE),
            ]
        )
    if on is not None and oracle is not None:
        gap = overall_rate(oracle) - overall_rate(on)
        rows.append(
            [
                f"on: within {ON_MAX_GAP} pp of the oracle's rate",
                f"{overall_rate(on):.2f} vs {overall_rate(oracle):.2f} % ({gap:+.2f} pp below)",
                verdict(gap <= ON_MAX_GAP),
            ]
        )
        for a, b in zip(on, oracle):
            ratio = a.pos[1] / b.pos[1] if b.pos[1] > 0 else math.nan
            rows.append(
                [
                    f"on: {a.part} position std <= {STD_RATIO}x the oracle's",
                    f"{_f(a.pos[1])} / {_f(b.pos[1])} mm = {ratio:.2f}x",
                    verdict(ratio <= STD_RATIO),
                ]
            )
    if off is not None:
        tight = [s for s in off if s.tolerance is not None and s.tolerance <= TIGHT_TOLERANCE]
        for s in tight:
            rows.append(
                [
                    (
                        f"off: tight part {s.part} (+-{s.tolerance / MM:g} mm) fails "
                        f"(success < {OFF_TIGHT_MAX_RATE:g} %)"
                    ),
                    f"{s.rate:.2f} %",
                    verdict(s.rate < OFF_TIGHT_MAX_RATE),
                ]
            )
    return rows


def failures(records: list[RunRecord]) -> list[str]:
    """The runs that did not end normally, grouped by way, status and reason (numbers
    blanked so that like reasons group), with their seeds."""
    groups: dict[tuple[str, str, str], list[RunRecord]] = {}
    for r in records:
        if r.status == "ok":
            continue
        first = r.reason.splitlines()[0] if r.reason else ""
        key = (r.way, r.status, re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", first))
        groups.setdefault(key, []).append(r)
    out = []

    def order(kv: tuple[tuple[str, str, str], list[RunRecord]]) -> tuple[int, int]:
        way = kv[0][0]
        return (WAYS.index(way) if way in WAYS else len(WAYS), -len(kv[1]))

    for (way, status, _), rs in sorted(groups.items(), key=order):
        seeds = ", ".join(str(r.seed) for r in rs[:12]) + (", ..." if len(rs) > 12 else "")
        out.append(
            f"  {way}: {status}: {len(rs)} run(s) (seeds {seeds}); e.g. seed "
            f"{rs[0].seed}: {rs[0].reason.strip()}"
        )
    return out


# ---- main --------------------------------------------------------------------------------
def say(*parts: object, flush: bool = False) -> None:
    """One line of the benchmark's report, on standard output."""
    print(*parts, flush=flush)  # noqa: T201 - a benchmark script reports on stdout


def _machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    return (
        f"machine: {platform.processor() or platform.machine()} ({os.cpu_count()} CPUs), "
        f"python {platform.python_version()}, numpy {np.__version__}; load average "
        f"{load:.1f} at the start"
    )


def _section(cell_file: CellFile) -> str:
    """The error model the cells are drawn from (the cell file's units: mm, deg)."""
    spec, sim = cell_file.spec, cell_file.simulation
    parts = []
    for key in ("robot", "tools", "parts", "references"):
        if isinstance(sim.get(key), Mapping):
            parts.append(f"{key}: " + ", ".join(f"{k} {v}" for k, v in sim[key].items()))
    return (
        f"cell {spec.name} ({os.path.relpath(spec.source, ROOT)}), its simulation section "
        f"as shipped: repeatability {spec.robot.repeatability / MM:g} mm; " + "; ".join(parts)
    )


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--seeds",
        type=int,
        default=DEFAULT_SEEDS,
        help=f"number of virtual cells (default {DEFAULT_SEEDS})",
    )
    ap.add_argument("--first-seed", type=int, default=0, help="the first seed (default 0)")
    ap.add_argument(
        "--jobs", type=int, default=min(2, os.cpu_count() or 1), help="worker processes (default 2)"
    )
    ap.add_argument("--quick", action="store_true", help=f"{QUICK_SEEDS} seeds")
    ap.add_argument(
        "--ways",
        nargs="+",
        choices=WAYS,
        default=list(WAYS),
        help="which ways to run (default all three)",
    )
    ap.add_argument(
        "--oracle-without-noise",
        action="store_true",
        help="a check of the oracle: its cells' repeatability noise set to 0 "
        "(every oracle error should then be ~0)",
    )
    ap.add_argument(
        "--task", help="the calibrated task (way on; default tasks/assembly.yaml)", metavar="TASK"
    )
    ap.add_argument(
        "--uncalibrated",
        metavar="TASK",
        help="the task of ways off and oracle (default: --task without its calibrate steps)",
    )
    ap.add_argument(
        "--cell",
        metavar="CELL_FILE",
        help="run the tasks on this cell file instead of the one they name",
    )
    ap.add_argument("--json", help="write every run's record here")
    ap.add_argument(
        "--sim",
        metavar="CELL_FILE",
        help="run on the virtual cell of this cell file (the same cell with another "
        "simulation section) instead of the task's own",
    )
    args = ap.parse_args(argv)
    global CELL
    if args.task is not None:
        TASKS["on"] = Path(args.task).resolve()
        off = args.uncalibrated or args.task
        TASKS["off"] = TASKS["oracle"] = Path(off).resolve()
        if args.uncalibrated is None:
            UNCALIBRATED.update(("off", "oracle"))
    elif args.uncalibrated is not None:
        ap.error("--uncalibrated goes with --task")
    if args.cell is not None:
        CELL = str(Path(args.cell).resolve())
        checked_cell(CELL)  # a bad file is refused before any run
    if args.quick:
        args.seeds = QUICK_SEEDS
    if args.seeds < 1 or args.first_seed < 0 or args.jobs < 1:
        ap.error("--seeds and --jobs must be >= 1, --first-seed >= 0")
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    ways = [w for w in WAYS if w in args.ways]
    say(_machine())
    first = script_of(str(TASKS[ways[0]]), ways[0], CELL)
    assert first.cell is not None, f"{first.source}: the task names no cell file"
    own = cell_file(first.cell)
    spec = own.spec
    if args.sim is not None:
        args.sim = str(Path(args.sim).resolve())
        say(f"virtual cell from {args.sim}")
    say(_section(cell_file(args.sim) if args.sim else own))
    for way in ways:
        note = ""
        if way == "oracle":
            note = "  (planned with the true cell: robline/cli/twin_oracle.py)"
            if args.oracle_without_noise:
                note += "; REPEATABILITY NOISE OFF (--oracle-without-noise)"
        if way in UNCALIBRATED:
            note = "  (without its calibrate steps)" + note
        say(f"  {way:6} {os.path.relpath(TASKS[way], ROOT)}{note}")
    say(
        f"{len(seeds)} seeds ({seeds[0]}..{seeds[-1]}) x {len(ways)} way(s) = "
        f"{len(seeds) * len(ways)} runs on a Dask LocalCluster of {args.jobs} worker(s) "
        "(robline twin's)\n",
        flush=True,
    )

    items = [_item(way, seed, args.oracle_without_noise, args.sim) for seed in seeds for way in ways]
    t0 = time.perf_counter()
    records: list[RunRecord] = []
    step = max(1, len(items) // 20)

    def progress(r: RunRecord) -> None:
        records.append(r)
        n = len(records)
        if r.status != "ok":
            say(
                f"  seed {r.seed} {r.way}: {r.status}: {r.reason.splitlines()[0][:160]}", flush=True
            )
        if n % step == 0 or n == len(items):
            elapsed = time.perf_counter() - t0
            eta = elapsed / n * (len(items) - n)
            say(
                f"[{n:>{len(str(len(items)))}}/{len(items)}] {elapsed / 60:5.1f} min, "
                f"about {eta / 60:.1f} min to go",
                flush=True,
            )

    run_twin(items, workers=args.jobs, done=progress)
    wall = time.perf_counter() - t0
    records.sort(key=lambda r: (WAYS.index(r.way), r.seed))

    holes = {n: f for n, f in spec.frames.items() if f.kind == "target" and "part" in f.attrs}
    placed = [s.part for s in first.steps if isinstance(s, Place)]
    parts = [
        (f.attrs["part"], n, f.attrs.get("tolerance", {}).get("position"))
        for n, f in holes.items()
        if f.attrs["part"] in placed
    ]
    by_way = {w: part_stats([r for r in records if r.way == w], parts) for w in ways}

    say(
        "\nplacement errors: position |(dx, dy)| in the hole's axes [mm], |angle| about the "
        "hole's Z [deg]; success = met / runs (not placed = failure); mean, std (ddof 0), "
        "p95, max over the placed parts"
    )
    say(stats_table(by_way))
    say("\ntargets (issue 5):")
    bars = targets(by_way)
    say(
        table(["target", "measured", ""], bars)
        if bars
        else "  none applies to the ways run (--ways)"
    )
    for way in ways:
        rs = [r for r in records if r.way == way]
        counts = Counter(r.status for r in rs)
        summary = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
        executed = np.array([r.executed_s for r in rs if r.status == "ok"])
        line = (
            f"\n{way}: runs {len(rs)}: {summary}; computer time per run mean "
            f"{np.mean([r.wall_s for r in rs]):.2f} s"
        )
        if len(executed):
            line += f"; executed cycle time mean {executed.mean():.1f} s"
        say(line)
        if way == "on":
            cal = np.array([r.calibration_s for r in rs if r.status == "ok"])
            if len(cal):
                say(
                    f"on: calibration motion time (the calibrate steps, completed runs): mean "
                    f"{cal.mean():.1f} s, min {cal.min():.1f} s, max {cal.max():.1f} s"
                )
    bad = failures(records)
    if bad:
        say("\nruns that did not complete (their unplaced parts counted as failures):")
        say("\n".join(bad))
    work = sum(r.wall_s for r in records)
    say(
        f"\nwall time {wall / 60:.1f} min ({wall:.0f} s) with {args.jobs} worker(s), "
        f"{work:.0f} s of work"
    )
    if args.json:
        Path(args.json).write_text(
            json.dumps([asdict(r) for r in records], indent=1), encoding="utf-8"
        )
        say(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

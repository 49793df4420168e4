"""`robline twin`: the Monte Carlo of a task over many virtual cells, on Dask distributed.

Each cell is one seed of the cell file's `simulation:` section (seeds `--seed-base` on),
and each runs the whole task, its calibrate steps included, on a fresh database of the
cell (`robline.cli.twin_run`); with `--ways`, also the task without its calibration
(`off`) and planned with the true cell (`oracle`). The cells are Dask tasks: on a
`LocalCluster` of `--workers` processes (one thread each: a cell is pure Python and numpy
on one core) or on the cluster of `--scheduler ADDRESS`, whose workers must have robline
and the task's files at the same paths. A cell that fails is counted with its reason.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robline.cell.spec import CellSpec
from robline.cli.commands import help_of
from robline.cli.format import table, terminal_width
from robline.cli.twin_run import WAYS, CellRecord, CellRun, cell_file, run_cell, script_of
from robline.cli.twin_stats import failures, part_stats, way_stats
from robline.errors import RoblineError
from robline.geometry import MM
from robline.task.steps import TaskScript

if TYPE_CHECKING:
    from robline.predict.placements import PartPrediction

FORMAT = "robline twin 1"

EPILOG = """\
examples:
  robline twin tasks/assembly.yaml --cells 200 --json twin.json
  robline twin tasks/assembly.yaml --cells 200 --seed-base 1000 --ways on oracle
  robline twin tasks/assembly.yaml --scheduler tcp://10.0.0.5:8786 --cells 2000
  robline plot --twin twin.json -o figures

Prints, per way and part: the yield (runs within tolerance; a part not placed counts as
missed) with its 95 % interval (Wilson's), the position error's mean, standard deviation,
p95 and max against the hole's tolerance, and the standard deviations of its x and y in
the hole's axes [mm]; per way: the yield of all placements and of whole runs (every part
within), the calibration's and the rest of the job's robot time, the computer time per
cell; the cells that did not complete, by reason; and each part's predicted error and
yield (robline check's, before anything moves) beside what the cells measured. Exit
status 0 when every cell ran (whatever its yield), 1 when a cell raised, 2 for a mistake
of the user's.
"""


def add_commands(sub: Any) -> None:
    """Register `robline twin`."""
    p = sub.add_parser(
        "twin",
        help=help_of("twin"),
        description="Run a task, its calibration included, on many virtual cells drawn from "
        "its cell's simulation section, in parallel on Dask, and report each part's yield "
        "and error against its tolerance.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EPILOG,
    )
    p.add_argument("task", help="the task script (YAML), with its calibrate steps")
    p.add_argument("--cells", type=int, default=100, help="virtual cells (default 100)")
    p.add_argument("--seed-base", type=int, default=0, help="the first cell's seed (default 0)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="worker processes of a local Dask cluster (default: the CPUs, here "
        f"{os.cpu_count() or 1})",
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on this Dask scheduler's workers instead"
    )
    p.add_argument(
        "--ways",
        nargs="+",
        choices=WAYS,
        default=["on"],
        help="on: the task as written (default); off: without its calibrate steps; "
        "oracle: without them, planned with the true cell",
    )
    p.add_argument(
        "--sim",
        metavar="CELL_FILE",
        help="run on this cell file's virtual cell (the same cell, another simulation section)",
    )
    p.add_argument("--json", metavar="FILE", help="write every cell's record here")
    p.set_defaults(run=_twin)


def _client(workers: int, scheduler: str | None) -> Any:
    """A Dask client: of the scheduler at `scheduler`, else of a new local cluster."""
    from distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.WARNING)  # its own INFO lines: noise
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="20s")
        except OSError as exc:
            raise RoblineError(f"--scheduler {scheduler}: cannot connect: {exc}") from exc
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # any free port: no clash with another cluster
        silence_logs=logging.ERROR,
    )
    return Client(cluster)


def run_twin(
    items: Sequence[CellRun],
    workers: int = 1,
    scheduler: str | None = None,
    done: Callable[[CellRecord], None] | None = None,
) -> list[CellRecord]:
    """Every cell's record, in the order of `items`, run on Dask (module docstring);
    `done` is told of each record as it arrives."""
    from distributed import as_completed

    client = _client(workers, scheduler)
    try:
        futures = client.map(run_cell, list(items), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        out: list[CellRecord | None] = [None] * len(futures)
        for future in as_completed(futures):
            i = index[future.key]
            try:
                record = future.result()
            except Exception as exc:  # a worker lost (killed, out of memory): still counted
                item = items[i]
                record = CellRecord(item.way, item.seed, "error", f"{type(exc).__name__}: {exc}")
            out[i] = record
            if done is not None:
                done(record)
    finally:
        cluster = client.cluster
        client.close()
        if cluster is not None:
            cluster.close()
    return [r for r in out if r is not None]


def _f(v: float, scale: float = 1.0, digits: int = 4) -> str:
    return "-" if v != v else f"{v * scale:.{digits}f}"  # NaN: nothing placed


def report_lines(records: Sequence[CellRecord]) -> list[str]:
    """The tables of the module docstring."""
    rows = [
        [
            s.way,
            s.part,
            s.hole,
            _f(s.tolerance, 1 / MM) if s.tolerance is not None else "-",
            f"{s.met}/{s.runs}",
            f"{s.rate:.2f}",
            f"{s.low:.1f}-{s.high:.1f}",
            _f(s.mean, 1 / MM),
            _f(s.std, 1 / MM),
            _f(s.p95, 1 / MM),
            _f(s.max, 1 / MM),
            f"{_f(s.std_x, 1 / MM)} {_f(s.std_y, 1 / MM)}",
        ]
        for s in part_stats(records)
    ]
    head = ["way", "part", "hole", "tol [mm]", "met/runs", "yield %", "95 % CI"]
    head += ["mean", "std", "p95", "max", "std x y [mm]"]
    lines = [table(head, rows, right=list(range(3, 12)), width=terminal_width()), ""]
    wrows = [
        [
            w.way,
            f"{w.completed}/{w.runs}",
            f"{w.placements_met}/{w.placements} = {w.placement_rate:.2f} %",
            f"{w.runs_met}/{w.runs} = {w.run_rate:.1f} % ({w.runs_low:.1f}-{w.runs_high:.1f})",
            _f(w.calibration_s, digits=1),
            _f(w.assembly_s, digits=1),
            _f(w.compute_s, digits=1),
        ]
        for w in way_stats(records)
    ]
    whead = ["way", "completed", "placements within", "runs all within (95 % CI)"]
    whead += ["calibration [s]", "rest [s]", "computer [s]"]
    lines.append(table(whead, wrows, right=[1, 4, 5, 6], width=terminal_width()))
    lines.append(
        "robot time: the mean over completed cells of the calibrate steps and of the rest of\n"
        "the job as executed; computer: the mean time a cell took"
    )
    bad = failures(records)
    if bad:
        lines += ["", "cells that did not complete (their parts counted as missed):"]
        lines += [f"  {b}" for b in bad]
    return lines


def _twin(args: argparse.Namespace) -> int:
    if args.cells < 1 or args.seed_base < 0:
        raise RoblineError("--cells is at least 1 and --seed-base at least 0")
    if args.scheduler is None and args.workers < 1:
        raise RoblineError(f"--workers is at least 1, found {args.workers}")
    task = str(Path(args.task).resolve())
    script = script_of(task, "on")  # a task that does not parse is refused here, once
    if script.cell is None:
        raise RoblineError(
            f"{args.task}: the task names no cell file (cell:), which the twin draws"
        )
    cell_file(script.cell)
    sim = str(Path(args.sim).resolve()) if args.sim else None
    if sim is not None:
        cell_file(sim)
    if args.json and not os.access(Path(args.json).resolve().parent, os.W_OK):
        raise RoblineError(f"--json {args.json}: cannot write there; nothing was run")
    ways = [w for w in WAYS if w in args.ways]
    seeds = range(args.seed_base, args.seed_base + args.cells)
    items = [CellRun(task, way, seed, sim) for seed in seeds for way in ways]
    where = args.scheduler or f"a local Dask cluster of {args.workers} worker(s)"
    print(
        f"robline twin {args.task}: {args.cells} cells (seeds {seeds[0]}-{seeds[-1]}) x "
        f"{len(ways)} way(s) ({', '.join(ways)}) = {len(items)} runs on {where}",
        flush=True,
    )
    t0 = time.perf_counter()
    records = run_twin(items, args.workers, args.scheduler, _progress(len(items)))
    wall = time.perf_counter() - t0
    print("\n".join(report_lines(records)))
    predictions = predicted_placements(script, cell_file(script.cell).spec)
    if predictions and "on" in ways:
        print("\n" + "\n".join(beside_lines(records, predictions)))
    work = sum(r.wall_s for r in records)
    print(f"wall time {wall:.1f} s for {work:.1f} s of computing ({work / wall:.2f} cells at once)")
    if args.json:
        data = {
            "format": FORMAT,
            "task": task,
            "cells": args.cells,
            "seed_base": args.seed_base,
            "ways": ways,
            "sim": sim,
            "wall_s": wall,
            "predictions": [
                {
                    "part": p.part,
                    "sigma_x": p.sigma_x,
                    "sigma_y": p.sigma_y,
                    "p_within": p.p_within,
                }
                for p in predictions
            ],
            "records": [asdict(r) for r in records],
        }
        try:
            Path(args.json).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
        except OSError as exc:
            raise RoblineError(f"cannot write {args.json}: {exc}") from exc
        print(f"wrote {args.json}")
    return 1 if any(r.status == "error" for r in records) else 0


def predicted_placements(script: TaskScript, spec: CellSpec) -> list[PartPrediction]:
    """The task's placements predicted before anything moves, on a fresh database of its
    cell (what `robline check` prints); none if the task does not check there."""
    from robline.cell.db import CellDatabase
    from robline.cli.run import designed
    from robline.job.runner import Job, start_joints
    from robline.predict.placements import predict_placements

    with (
        tempfile.TemporaryDirectory(prefix="robline-twin-") as tmp,
        CellDatabase.create(os.path.join(tmp, "c.db"), spec) as db,
    ):
        job = Job(script, db)
        q0 = start_joints(job)
        job, _ = designed(job, q0)  # the cells' design, made the same way
        plan = job.plan(q0)
        return predict_placements(job, plan, q0) if plan.ok else []


def beside_lines(records: Sequence[CellRecord], predictions: Sequence[PartPrediction]) -> list[str]:
    """The prediction beside the measurement of way `on`: per part the standard deviations
    along the hole's x, y [mm] and the yield [%], with the measured yield's 95 % interval."""
    measured = {s.part: s for s in part_stats(records) if s.way == "on"}
    rows = []
    for p in predictions:
        m = measured.get(p.part)
        if m is None:
            continue
        pred = "-" if p.p_within is None else f"{100 * p.p_within:.2f}"
        rows.append(
            [
                p.part,
                f"{p.sigma_x / MM:.4f} {p.sigma_y / MM:.4f}",
                f"{_f(m.std_x, 1 / MM)} {_f(m.std_y, 1 / MM)}",
                f"{p.sigma_x / m.std_x:.2f} {p.sigma_y / m.std_y:.2f}" if m.std_x > 0 else "-",
                pred,
                f"{m.rate:.2f} ({m.low:.1f}-{m.high:.1f})",
            ]
        )
    head = ["part", "predicted sx sy [mm]", "measured sx sy", "ratio", "predicted yield %"]
    head.append("measured (95 % CI)")
    return [
        "the prediction (robline check, before anything moves) beside the measurement (on):",
        table(head, rows, right=[1, 2, 3, 4, 5], width=terminal_width()),
    ]


def _progress(total: int) -> Callable[[CellRecord], None]:
    """A tqdm bar on standard error on a terminal, else a line every twentieth of the runs
    (a log, CI); and a line per cell that did not complete."""
    from tqdm import tqdm

    tty = sys.stderr.isatty()
    bar = tqdm(total=total, unit="cell", file=sys.stderr, disable=not tty, dynamic_ncols=True)
    t0, every = time.perf_counter(), max(1, total // 20)
    count = [0]  # a disabled bar counts nothing

    def done(r: CellRecord) -> None:
        bar.update(1)
        count[0] += 1
        if r.status != "ok":
            first = r.reason.splitlines()[0] if r.reason else ""
            bar.write(f"  seed {r.seed} {r.way}: {r.status}: {first[:160]}", file=sys.stderr)
        n = count[0]
        if not tty and (n % every == 0 or n == total):
            elapsed = time.perf_counter() - t0
            eta = elapsed / n * (total - n)
            print(f"[{n}/{total}] {elapsed:.0f} s, about {eta:.0f} s to go", file=sys.stderr)
        if n == total:
            bar.close()

    return done


__all__ = [
    "FORMAT",
    "add_commands",
    "beside_lines",
    "predicted_placements",
    "report_lines",
    "run_twin",
]

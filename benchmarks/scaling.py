"""Collision cost as a cell fills up (issue 19): parts from 6 to 48, fixtures from 3 to 48, this
checkout against another, interleaved in one run; the growth exponents.

    git worktree add /tmp/robline-old <revision>
    .venv/bin/python benchmarks/scaling.py [--other /tmp/robline-old] [--repeat 7]

Cells are made from cells/scara_assembly.yaml: its six parts and holes are
replaced by N blocks (8 x 8 x 10 mm) in a grid on the part board and N holes in
a grid on the assembly board, and F posts (radius 4 mm, 15 mm high) stand in a
row along the table's far edge, where no motion goes. The task picks and places
every block, uncalibrated. Each size is planned by each checkout's worker
(benchmarks/plan.py's), warm, `--repeat` times alternately; the figure is the
median of the plan's collision time (`Job.plan`'s profile: every path's check,
the contact depths and the line starts' contacts) and its ratio to the samples
checked. The exponent is the least-squares slope of log(time) on log(N) (or
log(F)), and between consecutive sizes. It is a benchmark: it asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from plan import Worker  # noqa: E402

PARTS = (6, 12, 24, 48)
FIXTURES = (3, 6, 12, 24, 48)
PARTS_WITH_FIXTURES = 12


def _grid(n: int) -> list[tuple[float, float]]:
    """n positions [mm] on a board reference, rows of up to 8 at 20 mm, inside 20..170 x 20..120."""
    cols = min(n, 8)
    return [(20.0 + 20.0 * (i % cols), 20.0 + 20.0 * (i // cols)) for i in range(n)]


def make_cell(n_parts: int, n_fixtures: int, folder: Path) -> tuple[Path, Path]:
    """The cell and task files of one size, in `folder`."""
    spec: dict[str, Any] = yaml.safe_load((ROOT / "cells" / "scara_assembly.yaml").read_text())
    spec["robot"]["urdf"] = str(ROOT / "cells" / "scara" / "scara.urdf")
    frames = spec["frames"]
    old = set(spec["parts"])
    for name in [n for n, f in frames.items() if f.get("parent") in old or f.get("part") in old]:
        del frames[name]
    spec["parts"] = {}
    for i, (x, y) in enumerate(_grid(n_parts)):
        spec["parts"][f"b{i}"] = {
            "parent": "p_ref",
            "xyz": [x, y, 0],
            "shape": {"box": [8, 8, 10]},
            "targets": {f"b{i}_grip": {"xyz": [0, 0, 10]}},
        }
        frames[f"h{i}"] = {
            "kind": "target",
            "parent": "a_ref",
            "xyz": [x, y, 0],
            "part": f"b{i}",
            "tolerance": {"position": 0.1},
        }
    for name in [n for n in frames if n.startswith("p_post")]:
        del frames[name]
    for name in [
        n for n, f in frames.items() if f.get("kind") == "feature" and n in ("p9", "p10", "p11")
    ]:
        del frames[name]
    for i in range(
        n_fixtures
    ):  # along the table's far edge (x = 700 mm), out of every motion's way
        frames[f"post{i}"] = {
            "kind": "fixture",
            "xyz": [700.0, -450.0 + 900.0 * i / max(1, n_fixtures - 1), 7.5],
            "shape": {"cylinder": {"radius": 4, "height": 15}},
        }
    cell = folder / f"cell_{n_parts}_{n_fixtures}.yaml"
    cell.write_text(yaml.safe_dump(spec, sort_keys=False))
    steps = (
        ["home"]
        + [s for i in range(n_parts) for s in (f"pick: b{i}", f"place: {{part: b{i}, at: h{i}}}")]
        + ["home"]
    )
    task = folder / f"task_{n_parts}_{n_fixtures}.yaml"
    task.write_text(
        f"task: scaling_{n_parts}_{n_fixtures}\ncell: {cell.name}\ntool: vacuum\n"
        "speed: {joint: 50%, line: 50 mm/s}\nhome: {shoulder: 0, elbow: 90, quill: 0, wrist: 0}\n"
        "steps:\n" + "".join(f"  - {s}\n" for s in steps)
    )
    return cell, task


def _slope(xs: list[float], ys: list[float]) -> float:
    lx, ly = [math.log(x) for x in xs], [math.log(y) for y in ys]
    mx, my = statistics.mean(lx), statistics.mean(ly)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)


def measure(
    sizes: list[tuple[int, int]], trees: dict[str, Path], repeat: int, folder: Path
) -> dict[str, list[dict[str, float]]]:
    out: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
    for n_parts, n_fixtures in sizes:
        _, task = make_cell(n_parts, n_fixtures, folder)
        args = argparse.Namespace(task=str(task), mapped=False, dt=None)
        workers = {name: Worker(tree, args) for name, tree in trees.items()}
        rounds: dict[str, list[dict[str, Any]]] = {name: [] for name in trees}
        for _ in range(repeat):
            for name, w in workers.items():
                rounds[name].append(w.ask("round"))
        for name, w in workers.items():
            w.close()
            if not w.info["ok"]:
                raise SystemExit(f"{name}: {task}: {w.info['errors']}")
            out[name].append(
                {
                    "parts": n_parts,
                    "fixtures": n_fixtures,
                    "samples": w.info["samples"],
                    "collision": statistics.median(
                        r["profile"].get("collision", 0.0) for r in rounds[name]
                    ),
                    "warm": statistics.median(r["warm"] for r in rounds[name]),
                }
            )
    return out


def report(title: str, key: str, results: dict[str, list[dict[str, float]]]) -> None:
    names = list(results)
    print(f"\n{title}\n")
    print(
        f"| {key} | samples | "
        + " | ".join(f"{n}: collision [ms] | {n}: per sample [µs]" for n in names)
        + " |"
    )
    print("|---|---|" + "---|---|" * len(names))
    rows = results[names[0]]
    for i, row in enumerate(rows):
        cells = []
        for n in names:
            r = results[n][i]
            cells += [f"{r['collision'] * 1e3:.1f}", f"{r['collision'] / r['samples'] * 1e6:.2f}"]
        print(f"| {int(row[key])} | {int(row['samples'])} | " + " | ".join(cells) + " |")
    for n in names:
        xs = [r[key] for r in results[n]]
        ys = [r["collision"] for r in results[n]]
        steps = ", ".join(f"{_slope(xs[i : i + 2], ys[i : i + 2]):.2f}" for i in range(len(xs) - 1))
        print(
            f"{n}: exponent {_slope(xs, ys):.2f} over {int(xs[0])}..{int(xs[-1])} (between sizes: {steps})"
        )


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--other", type=Path, default=None, help="another checkout's tree, interleaved")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    trees = {"this": ROOT}
    if args.other is not None:
        trees["other"] = args.other.resolve()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        os.environ["ROBLINE_ALLOW_PATHS"] = os.pathsep.join([str(folder), str(ROOT / "cells")])
        print(f"load average before: {os.getloadavg()[0]:.2f}")
        parts = measure([(n, 3) for n in PARTS], trees, args.repeat, folder)
        fixtures = measure([(PARTS_WITH_FIXTURES, f) for f in FIXTURES], trees, args.repeat, folder)
        print(f"load average after: {os.getloadavg()[0]:.2f}")
    report("collision time of the warm plan against the parts (3 fixtures)", "parts", parts)
    report(
        f"collision time of the warm plan against the fixtures ({PARTS_WITH_FIXTURES} parts)",
        "fixtures",
        fixtures,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

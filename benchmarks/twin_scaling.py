"""`robline twin` on 1 and on 2 Dask workers, in one run (issue 18's scaling bar).

    .venv/bin/python benchmarks/twin_scaling.py [--task tasks/assembly.yaml] [--cells 16]
        [--workers 1 2] [--seed-base 2000]

The same cells (seeds `--seed-base` on) of the task, calibration included, on a fresh
`LocalCluster` of each worker count in turn (the cluster's start and stop inside the
time: what a user waits for), the records checked equal across the counts (a cell's
result does not depend on where it ran). Speed-up = wall time on 1 / wall time on n.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robline.cli.twin import run_twin  # noqa: E402
from robline.cli.twin_run import CellRun  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default=str(ROOT / "tasks" / "assembly.yaml"))
    ap.add_argument("--cells", type=int, default=16)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seed-base", type=int, default=2000)
    args = ap.parse_args()
    items = [CellRun(str(Path(args.task).resolve()), "on", s) for s in range(args.seed_base, args.seed_base + args.cells)]
    rows, first = [], None
    for n in args.workers:
        t0 = time.perf_counter()
        records = run_twin(items, workers=n)
        wall = time.perf_counter() - t0
        same = [{k: v for k, v in asdict(r).items() if k != "wall_s"} for r in records]
        if first is None:
            first = same
        work = sum(r.wall_s for r in records)
        rows.append((n, wall, work, same == first, sum(r.status == "ok" for r in records)))
        print(f"{n} worker(s): {wall:.1f} s wall, {work:.1f} s of cells", flush=True)
    base = rows[0][1]
    print(f"\n{args.cells} cells of {Path(args.task).name} (seeds {args.seed_base}-{args.seed_base + args.cells - 1})")
    print("| workers | wall [s] | cells' computing [s] | speed-up | records equal | completed |")
    print("|---|---|---|---|---|---|")
    for n, wall, work, equal, ok in rows:
        print(f"| {n} | {wall:.1f} | {work:.1f} | {base / wall:.2f} | {'yes' if equal else 'NO'} | {ok}/{args.cells} |")


if __name__ == "__main__":
    main()

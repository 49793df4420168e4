"""`robline view`: how long the page takes to build and to open, how big it is, and how fast
it scrubs, for each shipped job (issue 17).

    .venv/bin/python benchmarks/view.py [--jobs assembly ur5_assembly panda_assembly] [--repeat 3]

Each job is run once (`robline run`, the calibrated task on its virtual cell, seed 0); then,
`--repeat` times: the scene (`build_scene`), the motion at 25 frames a second
(`motion_of`), the page (`scene_data` + `write_page`); the page opened in headless Chromium
(Debian's, SwiftShader's software WebGL: no GPU here) until it is ready, and 60 scrubs to
random times, each `setTime` (poses, parts, one render) timed inside the page. Medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from helpers.browser import opened  # noqa: E402

from robline.cell.db import CellDatabase  # noqa: E402
from robline.cli import main  # noqa: E402
from robline.trajectory.csvio import read_trajectory  # noqa: E402
from robline.view.motion import motion_of  # noqa: E402
from robline.view.page import scene_data, write_page  # noqa: E402
from robline.view.scene import build_scene, placements_of  # noqa: E402

SCRUBS = 60


def _ms(f) -> tuple[float, object]:
    t = time.perf_counter()
    out = f()
    return 1e3 * (time.perf_counter() - t), out


def bench(job: str, folder: Path, repeat: int) -> dict[str, float]:
    db, rep, traj = folder / f"{job}.db", folder / f"{job}.json", folder / f"{job}.csv"
    argv = ["run", str(ROOT / "tasks" / f"{job}.yaml"), "--db", str(db), "--report", str(rep)]
    status = main([*argv, "--trajectory", str(traj)])
    assert status in (0, 1), f"{job}: robline run exited {status}"
    report = json.loads(rep.read_text())
    rows: dict[str, list[float]] = {}
    page = folder / f"{job}.html"
    for _ in range(repeat):
        with CellDatabase.open(db) as cell:
            t_scene, scene = _ms(lambda cell=cell: build_scene(cell))
            scene.placements = placements_of(report, cell.snapshot())
        t_read, trajectory = _ms(lambda: read_trajectory(traj))
        t_motion, motion = _ms(lambda: motion_of(scene, trajectory))
        t_page, _ = _ms(lambda: write_page(page, scene_data(scene, motion, ["world"])))
        t0 = time.perf_counter()
        with opened(page) as o:
            t_open = 1e3 * (time.perf_counter() - t0)
            per = o.page.evaluate(
                """(n) => { const out = [];
                  for (let i = 0; i < n; i++) {
                    const t = Math.random() * roblineView.duration, a = performance.now();
                    roblineView.setTime(t); out.push(performance.now() - a); }
                  return out; }""",
                SCRUBS,
            )
            assert not o.errors, o.errors
        for k, v in (
            ("scene", t_scene),
            ("read csv", t_read),
            ("motion", t_motion),
            ("page", t_page),
            ("open", t_open),
            ("scrub", statistics.median(per)),
        ):
            rows.setdefault(k, []).append(v)
    out = {k: statistics.median(v) for k, v in rows.items()}
    out["MB"] = page.stat().st_size / 1e6
    out["frames"] = float(len(motion.t))
    out["job_s"] = motion.duration
    return out


def main_() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", nargs="+", default=["assembly", "ur5_assembly", "panda_assembly"])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cols = ["scene", "read csv", "motion", "page", "open", "scrub"]
    print("| job | motion [s] | frames | page [MB] | " + " | ".join(f"{c} [ms]" for c in cols) + " |")
    print("|---" * (4 + len(cols)) + "|")
    with tempfile.TemporaryDirectory() as tmp:
        for job in args.jobs:
            r = bench(job, Path(tmp), args.repeat)
            cells = " | ".join(f"{r[c]:.1f}" for c in cols)
            print(f"| {job} | {r['job_s']:.0f} | {r['frames']:.0f} | {r['MB']:.1f} | {cells} |", flush=True)


if __name__ == "__main__":
    main_()

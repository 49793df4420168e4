"""The main job's computing (issue 19): CPU and wall time of `robline run tasks/assembly.yaml`
from a fresh interpreter, this checkout against another (a revision's tree), alternately.

    git worktree add /tmp/robline-old <revision>
    .venv/bin/python benchmarks/main_job.py --other /tmp/robline-old [--repeat 3] [--seed 0]
                                            [--profile]

Each run is a new `python -c` that puts its checkout first on sys.path and calls
`robline.cli.main(["run", "tasks/assembly.yaml", ...])` in a fresh temporary directory
(a fresh database each time); its CPU time is the child's user + system time from
`os.wait4`, so it counts every thread. Both checkouts run with the same environment
(bytecode may be written, as an installed robline's is). The load average is printed
before and after: the machine is shared, so the ratio of the medians is the figure.

`--profile` runs this checkout once more under cProfile and prints where the time goes,
grouped: the virtual cell's camera (rendering), finding dots, the map fits and their
scoring, the collision checks, planning, the database, imports.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: (group, the functions whose cumulative time it is) for --profile
GROUPS = (
    ("rendering (virtual camera)", ("camera_sensor.py", "capture")),
    ("finding dots", ("sensors/camera.py", "find_dot")),
    ("map fits and scores", ("local_map/select.py", "select")),
    ("map planning", ("local_map/plan.py", "plan_map")),
    ("collision checks", ("collision/world.py", "check_path")),
    ("planning the job", ("job/runner.py", "plan")),
    ("database resolve", ("cell/db.py", "resolve")),
    ("imports", ("<frozen importlib._bootstrap>", "_find_and_load")),
)


def once(tree: Path, seed: int) -> tuple[float, float, int]:
    """(CPU [s], wall [s], exit status) of one run of the main job in `tree`."""
    code = (
        f"import sys; sys.path.insert(0, {str(tree)!r})\n"
        "from robline.cli import main\n"
        f"sys.exit(main(['run', {str(tree / 'tasks/assembly.yaml')!r}, '--seed', '{seed}']))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, "-c", code],
            cwd=tmp,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
    return usage.ru_utime + usage.ru_stime, wall, proc.returncode


def profile(seed: int) -> None:
    """This checkout's main job under cProfile, its time grouped (GROUPS)."""
    sys.path.insert(0, str(ROOT))
    from robline.cli import main as robline_main

    prof = cProfile.Profile()
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        devnull = open(os.devnull, "w")  # noqa: SIM115 - the job's own output is not the point
        out, sys.stdout = sys.stdout, devnull
        try:
            prof.runcall(robline_main, ["run", str(ROOT / "tasks/assembly.yaml"), "--seed", str(seed)])
        finally:
            sys.stdout = out
            devnull.close()
            os.chdir(cwd)
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    total = max(ct for (_, _, _), (_, _, _, ct, _) in stats.items())
    print(f"\nunder cProfile: {total:.2f} s")
    print("| group | cumulative [s] | share |")
    print("|---|---|---|")
    for group, (file_part, func) in GROUPS:
        ct = sum(v[3] for (f, _, name), v in stats.items() if file_part in f and name == func)
        print(f"| {group} | {ct:.2f} | {ct / total:.0%} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--other", type=Path, required=True, help="another checkout's tree")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--profile", action="store_true", help="then profile this checkout once")
    args = ap.parse_args()
    trees = {"this": ROOT, "other": args.other.resolve()}
    for tree in trees.values():  # bytecode written once, as an installed robline's is
        once(tree, args.seed)
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    runs: dict[str, list[tuple[float, float, int]]] = {k: [] for k in trees}
    for _ in range(args.repeat):
        for k, tree in trees.items():
            runs[k].append(once(tree, args.seed))
    print(f"load average after: {os.getloadavg()[0]:.2f}\n")
    print(f"main job, seed {args.seed}, {args.repeat} runs each, medians")
    print("| [s] | this | other | this / other |")
    print("|---|---|---|---|")
    for i, what in ((0, "CPU (user + system)"), (1, "wall")):
        m = {k: statistics.median(r[i] for r in v) for k, v in runs.items()}
        print(f"| {what} | {m['this']:.2f} | {m['other']:.2f} | {m['this'] / m['other']:.2f} |")
    print(f"exit status: this {sorted({r[2] for r in runs['this']})}, other {sorted({r[2] for r in runs['other']})}")
    if args.profile:
        profile(args.seed)


if __name__ == "__main__":
    main()

"""The CLI's start-up (issue 19): wall time of a command from a fresh interpreter, this
checkout against another checkout (a revision's tree), run alternately in one run.

    git worktree add /tmp/robline-old <revision>
    .venv/bin/python benchmarks/startup.py --other /tmp/robline-old [--repeat 15]

Each command is run `--repeat` times per checkout, the two interleaved, each in a new
`python -c` that puts its checkout first on sys.path and calls `robline.cli.main`; the
median and the best wall time are printed with the ratio of the medians, and the load
average before and after (the machine is shared: the ratio is the figure). Each command
runs once in each checkout first and bytecode may be written, as an installed robline's is.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

COMMANDS = (
    ["--help"],
    ["check", "--help"],
    ["check", "tasks/assembly_uncalibrated.yaml"],
)


def once(tree: Path, argv: list[str]) -> float:
    code = (
        f"import sys; sys.path.insert(0, {str(tree)!r})\n"
        "from robline.cli import main\n"
        "try:\n"
        f"    main({argv!r})\n"
        "except SystemExit:\n"
        "    pass\n"
    )
    # bytecode may be written, as an installed robline's is (this machine's shell sets
    # PYTHONDONTWRITEBYTECODE: every module would be compiled again on every run)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-c", code],
        cwd=tree,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        check=False,
    )
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--other", type=Path, required=True, help="another checkout's tree")
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    trees = {"this": ROOT, "other": args.other.resolve()}
    for tree in trees.values():  # the bytecode written once
        for argv in COMMANDS:
            once(tree, argv)
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    print("| command | this median [s] | this best | other median [s] | other best | this / other |")
    print("|---|---|---|---|---|---|")
    for argv in COMMANDS:
        times: dict[str, list[float]] = {k: [] for k in trees}
        for _ in range(args.repeat):
            for k, tree in trees.items():
                times[k].append(once(tree, argv))
        m = {k: statistics.median(v) for k, v in times.items()}
        print(
            f"| robline {' '.join(argv)} | {m['this']:.3f} | {min(times['this']):.3f} "
            f"| {m['other']:.3f} | {min(times['other']):.3f} | {m['this'] / m['other']:.2f} |"
        )
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

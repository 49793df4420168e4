"""Fuzz the cell loader and the task parser with mutated shipped files (issue 16).

    .venv/bin/python benchmarks/fuzz.py [--inputs 10000] [--seed 0] [--jobs 2] [--show 5] [--cli]

Each input is a shipped cell (`cells/*.yaml`, its `simulation:` section checked too) or task
(`tasks/*.yaml`) with one to three mutations (`robline_fuzz.mutate`: a value replaced by a
hostile token, a line deleted, doubled or re-indented, characters inserted, an alias bomb
or a huge number planted). Every input is loaded in-process with a time limit; the outcome
is classed as

- accepted: it loads;
- refused: a `RoblineError` whose every line reads `file:line:col: message`;
- refused, unlocated: a `RoblineError` with a line that does not;
- refused, long: a line of it over `LONG` characters (a value quoted whole);
- traceback: any other exception;
- slow: over `SLOW_S` (a hang, an alias bomb), whatever the outcome.

With `--cli` each input goes through the command line instead (`robline db init` for a
cell, `robline check` for a task; an exit that says `internal error` is a traceback, and
every line of a refusal must be located). It prints the counts by class and kind of mutation, and the first `--show` examples of each
bad class. A benchmark, not a test (tests/fuzz/test_loaders_fuzz.py runs a bounded budget in
CI); it asserts nothing.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "fuzz"))
from robline_fuzz import FILES, LOCATED, load_one, mutate  # noqa: E402

SLOW_S = 10.0  #: a run over this is a hang
LONG = 400  #: a refusal's line longer than this quotes too much [characters]
#: `robline check`'s closing line after its located problems
SUMMARY = re.compile(r"^\S+: \d+ problem\(s\); nothing would move$")


def run_one(job: tuple[int, int]) -> tuple[str, str, str, float]:
    """(class, mutation kinds, first line of the message, seconds) of input `job`."""
    seed, index = job
    rng = np.random.default_rng(np.random.SeedSequence((seed, index)))
    name = FILES[int(rng.integers(len(FILES)))]
    text, kinds = mutate((ROOT / name).read_text(), rng)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        outcome, message = load_one(name, text, Path(d))
        dt = time.perf_counter() - t0
    if outcome == "refused" and not all(LOCATED.match(line) for line in message.splitlines()):
        outcome = "refused, unlocated"
    if outcome == "refused" and any(len(line) > LONG for line in message.splitlines()):
        outcome = "refused, long"
    if dt > SLOW_S:
        outcome = "slow"
    return outcome, "+".join(kinds), message.splitlines()[0][:160] if message else "", dt


def run_cli(job: tuple[int, int]) -> tuple[str, str, str, float]:
    """Input `job` through the command line: `robline db init` (a cell) or `robline check`
    (a task), classed as `run_one` classes; an exit with `internal error` is a traceback."""
    seed, index = job
    rng = np.random.default_rng(np.random.SeedSequence((seed, index, 1)))
    name = FILES[int(rng.integers(len(FILES)))]
    text, kinds = mutate((ROOT / name).read_text(), rng)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / Path(name).name
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        (Path(d) / "scara").symlink_to(ROOT / "cells" / "scara")
        argv = (["db", "init", str(path), "--db", str(Path(d) / "c.db")] if name.startswith(
            "cells/") else ["check", str(path)])
        env = {**os.environ, "ROBLINE_ALLOW_PATHS": str(ROOT)}
        if not name.startswith("cells/"):  # the task's cell beside it, as in tasks/
            text = text.replace("../cells/", str(ROOT / "cells") + "/")
            path.write_text(text, encoding="utf-8", errors="surrogatepass")
        t0 = time.perf_counter()
        try:
            p = subprocess.run([sys.executable, "-m", "robline.cli", *argv], cwd=d, env=env,
                               capture_output=True, text=True, timeout=SLOW_S * 3)
            out, code = p.stderr, p.returncode
        except subprocess.TimeoutExpired:
            out, code = "timeout", -1
        dt = time.perf_counter() - t0
    if code == 0:
        outcome = "accepted"
    elif "internal error" in out or "Traceback" in out:
        outcome = "traceback"
    else:
        lines = [ln.removeprefix("robline: error: ") for ln in out.strip().splitlines()]
        lines = [ln for ln in lines if not SUMMARY.match(ln)]  # check's closing count
        ok = lines and all(LOCATED.match(ln) for ln in lines)
        outcome = "refused" if ok else "refused, unlocated"
    if dt > SLOW_S:
        outcome = "slow"
    return outcome, "+".join(kinds), out.strip().splitlines()[0][:160] if out.strip() else "", dt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--inputs", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--show", type=int, default=5)
    ap.add_argument("--cli", action="store_true",
                    help="through the command line (robline db init / check), one process each")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    jobs = [(args.seed, i) for i in range(args.inputs)]
    with Pool(args.jobs) as pool:
        results = pool.map(run_cli if args.cli else run_one, jobs,
                           chunksize=1 if args.cli else 50)
    counts = collections.Counter(r[0] for r in results)
    by_kind: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    for outcome, kinds, _, _ in results:
        for k in kinds.split("+"):
            by_kind[k][outcome] += 1
    times = np.array([r[3] for r in results])
    print(f"{args.inputs} inputs (seed {args.seed}), {time.perf_counter() - t0:.1f} s wall, "
          f"{args.jobs} worker(s); per input median {np.median(times) * 1e3:.1f} ms, "
          f"max {times.max():.2f} s")
    classes = ["accepted", "refused", "refused, unlocated", "refused, long", "traceback", "slow"]
    for c in classes:
        print(f"  {c:20s} {counts.get(c, 0):6d}")
    print("\nby mutation (an input may carry several):")
    print("  " + f"{'mutation':14s}" + "".join(f"{c[:10]:>11s}" for c in classes))
    for k in sorted(by_kind):
        print("  " + f"{k:14s}" + "".join(f"{by_kind[k].get(c, 0):11d}" for c in classes))
    for c in classes[2:]:
        shown = [r for r in results if r[0] == c][: args.show]
        if shown:
            print(f"\n{c}:")
            for _, kinds, msg, dt in shown:
                print(f"  [{kinds}] {dt:.2f} s: {msg}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Planning benchmark: parse, plan and check a whole task (no execution), its cost split, its floor,
and the same in another checkout, interleaved in one run.

    .venv/bin/python benchmarks/plan.py [--task tasks/assembly_uncalibrated.yaml] [--repeat 20]
                                        [--mapped] [--other /tmp/robline-old]

Each checkout runs in its own worker process (its tree first on sys.path); after
imports and one warm-up, the parent asks them in turn, `--repeat` times each, for
one round: (cold) parse the task and build the job (robot model, IK solver,
collision world) then plan; (warm) plan again with the same job, as `robline run`
does for each step. The load average is printed before and after: the machine is
shared, so the ratio of the two checkouts' medians is the figure.

**The floor** (issue 19's counting method): one more warm plan in which every
library-level call is recorded and, right after it returns, timed alone again in
the same state: collision queries (a path's check; all of a plan's paths bounded at
once, `bound`, and the narrowphase where they do not clear, `certify`; a
configuration's check),
distance queries, IK (single poses, and batches counted by pose) and Ruckig
profiles. Their sum is the least the plan could cost with those calls; the plan's
median over it is the overhead of everything around them.

`--mapped` stores a local error model (a joint_harmonic map of about 0.5 mm with an
affine tilt of 2 mrad, as the local_map stage makes them on the SCARA, on the arm
branch the planner takes from home) for every region first, so that every goal in a
region is pre-corrected. It is a benchmark: it asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


# ---- the worker: runs in the checkout it measures ---------------------------------------------


def _map_every_region(job: Any, q0: Any) -> None:
    """A synthetic joint_harmonic map in every region, on the branch taken from `q0`."""
    from robline.compensation.model import LocalMap
    from robline.plan.targets import tcf_on_target

    snap = job.db.snapshot()
    models = {}
    for name, rec in snap.frames.items():
        if rec.kind != "region" or "size" not in rec.attrs:
            continue
        sol = job.robot.ik_tcf(tcf_on_target(snap.resolve("base", name)), job.script.tool, q0)
        lm = LocalMap(
            "joint_harmonic",
            "harmonic",
            1,
            0,
            False,  # as the stage makes them
            (float(sol.q[0]), float(sol.q[1])),
            0.3,
            (4e-4, 1e-4, -2e-4),
            (-3e-4, 2e-4, 1e-4),
            (),
            {},
            1,
            float(snap.resolve("base", name)[2, 3]),
            (2e-3, 1e-4, -1e-4),
            (-1e-3, 5e-5, 0.0),
        )
        models[name] = lm.to_json() | {"configuration": {"elbow": sol.configuration.elbow}}
    job.db.apply({}, "manual", "benchmark: a synthetic map of every region", models=models)


class Floor:
    """Records library-level calls during a plan and times each again, alone, right after."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._patched: list[tuple[Any, str, Any]] = []

    def wrap(self, owner: Any, name: str, key: str, count: Any = None) -> None:
        fn = getattr(owner, name)
        floor = self

        def timed(*a: Any, **k: Any) -> Any:
            out = fn(*a, **k)
            t0 = time.perf_counter()
            fn(*a, **k)
            floor.seconds[key] += time.perf_counter() - t0
            floor.calls[key] += 1 if count is None else count(*a, **k)
            return out

        setattr(owner, name, timed)
        self._patched.append((owner, name, fn))

    def undo(self) -> None:
        for owner, name, fn in reversed(self._patched):
            setattr(owner, name, fn)


def _floor(job: Any, q0: Any) -> tuple[dict[str, float], dict[str, int]]:
    import robline.trajectory.joint as joint
    import robline.trajectory.line as line
    from robline.robot.collision import CollisionWorld

    f = Floor()
    # a path's check, without the memo of the answers it gave (timed again, it would answer
    # from there)
    path_check = "_check_path" if hasattr(CollisionWorld, "_check_path") else "check_path"
    f.wrap(
        CollisionWorld, path_check, "collision (paths, samples)", lambda self, Q, *a, **k: len(Q)
    )
    if hasattr(CollisionWorld, "bound"):  # a plan's paths bounded at once, then certified
        f.wrap(CollisionWorld, "bound", "collision (a plan's paths bounded at once)")
        f.wrap(CollisionWorld, "certify", "collision (their narrowphase)")
    f.wrap(CollisionWorld, "check", "collision (configurations)")
    f.wrap(CollisionWorld, "distance", "distance")
    solver = type(job.robot.solver)
    f.wrap(solver, "solve", "IK (single)")
    f.wrap(solver, "solve_batch", "IK (batch, poses)", lambda self, T, *a, **k: len(T))
    for mod in (joint, line):
        if hasattr(mod, "time_rest_to_rest"):
            f.wrap(mod, "time_rest_to_rest", "Ruckig profiles")
    try:
        job.plan(q0)
    finally:
        f.undo()
    return dict(f.seconds), dict(f.calls)


def worker(tree: Path, task: str, mapped: bool, dt: float | None) -> None:
    """Serve rounds on stdin ("round" / "floor" / "quit"), one JSON line each on stdout."""
    sys.path.insert(0, str(tree))
    os.chdir(tree)
    from robline.cell.db import CellDatabase
    from robline.cell.loader import load_cell
    from robline.job.runner import Job, start_joints
    from robline.task import parse_task

    script = parse_task(task)
    tmp = tempfile.mkdtemp()
    db = CellDatabase.create(os.path.join(tmp, "cell.db"), load_cell(script.cell))
    kw = {} if dt is None else {"dt": dt}
    job = Job(script, db, **kw)
    q0 = start_joints(job)
    if mapped:
        _map_every_region(job, q0)
    plan = job.plan(q0)  # warm-up
    samples = sum(
        len(t.trajectory) for st in plan.steps for t in st.timed if t.trajectory is not None
    )
    print(
        json.dumps(
            {
                "ok": plan.ok,
                "errors": [str(e) for e in plan.errors],
                "samples": samples,
                "steps": len(plan.steps),
                "duration": plan.duration,
            }
        ),
        flush=True,
    )
    for cmd in sys.stdin:
        cmd = cmd.strip()
        if cmd == "round":
            t0 = time.perf_counter()
            j = Job(parse_task(task), db, **kw)
            j.plan(start_joints(j))
            cold = time.perf_counter() - t0
            t0 = time.perf_counter()
            p = job.plan(q0)
            warm = time.perf_counter() - t0
            print(json.dumps({"cold": cold, "warm": warm, "profile": p.profile}), flush=True)
        elif cmd == "floor":
            seconds, calls = _floor(job, q0)
            print(json.dumps({"seconds": seconds, "calls": calls}), flush=True)
        else:
            break


# ---- the parent ---------------------------------------------------------------------------


class Worker:
    def __init__(self, tree: Path, args: argparse.Namespace) -> None:
        cmd = [sys.executable, __file__, "--worker", str(tree), "--task", args.task]
        if args.mapped:
            cmd.append("--mapped")
        if args.dt is not None:
            cmd += ["--dt", str(args.dt)]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.info = self._read()

    def _read(self) -> dict[str, Any]:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit("a worker died (see its error above)")
        out: dict[str, Any] = json.loads(line)
        return out

    def ask(self, cmd: str) -> dict[str, Any]:
        assert self.proc.stdin is not None
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write("quit\n")
        self.proc.stdin.close()
        self.proc.wait()


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--task", default="tasks/assembly_uncalibrated.yaml", help="relative to each checkout"
    )
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--dt", type=float, default=None, help="sample period [s] (default: robline's)")
    ap.add_argument("--mapped", action="store_true", help="map every region first (synthetic)")
    ap.add_argument("--other", type=Path, default=None, help="another checkout's tree, interleaved")
    ap.add_argument("--worker", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker is not None:
        worker(args.worker.resolve(), args.task, args.mapped, args.dt)
        return 0
    trees = {"this": ROOT}
    if args.other is not None:
        trees["other"] = args.other.resolve()
    print(
        f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, "
        f"load average before: {os.getloadavg()[0]:.2f}"
    )
    workers = {name: Worker(tree, args) for name, tree in trees.items()}
    for name, w in workers.items():
        i = w.info
        print(
            f"{name} ({trees[name]}): {args.task}: {i['steps']} steps, {i['samples']} samples, "
            f"planned cycle time {i['duration']:.2f} s, ok {i['ok']}"
        )
        for e in i["errors"]:
            print("   ", e)
    rounds: dict[str, list[dict[str, Any]]] = {name: [] for name in workers}
    for _ in range(args.repeat):
        for name, w in workers.items():
            rounds[name].append(w.ask("round"))
    floors = {name: w.ask("floor") for name, w in workers.items()}
    for w in workers.values():
        w.close()
    print(f"load average after: {os.getloadavg()[0]:.2f}\n")
    med = {
        name: {k: statistics.median(r[k] for r in rs) for k in ("cold", "warm")}
        for name, rs in rounds.items()
    }
    print(
        f"| median of {args.repeat} [ms] | "
        + " | ".join(workers)
        + (" | this / other |" if "other" in workers else " |")
    )
    print("|---|" + "---|" * (len(workers) + ("other" in workers)))
    for key, label in (
        ("cold", "cold: parse + build job + plan"),
        ("warm", "warm: plan (job built)"),
    ):
        row = [f"{med[n][key] * 1e3:.1f}" for n in workers]
        if "other" in workers:
            row.append(f"{med['this'][key] / med['other'][key]:.2f}")
        print(f"| {label} | " + " | ".join(row) + " |")
    keys = sorted({k for rs in rounds.values() for r in rs for k in r["profile"]})
    for key in keys:
        row = [
            f"{statistics.median(r['profile'].get(key, 0.0) for r in rounds[n]) * 1e3:.1f}"
            for n in workers
        ]
        print(f"| warm: {key} | " + " | ".join(row) + (" | |" if "other" in workers else " |"))
    print("\nthe floor: each library-level call of one warm plan, timed alone again right after it")
    fkeys = sorted({k for f in floors.values() for k in f["seconds"]})
    print("| call | " + " | ".join(f"{n}: calls | {n}: [ms]" for n in workers) + " |")
    print("|---|" + "---|---|" * len(workers))
    for key in fkeys:
        row = []
        for n in workers:
            row += [
                str(floors[n]["calls"].get(key, 0)),
                f"{floors[n]['seconds'].get(key, 0.0) * 1e3:.1f}",
            ]
        print(f"| {key} | " + " | ".join(row) + " |")
    row = []
    for n in workers:
        total = sum(floors[n]["seconds"].values())
        row += ["", f"{total * 1e3:.1f}"]
    print("| floor | " + " | ".join(row) + " |")
    for n in workers:
        total = sum(floors[n]["seconds"].values())
        print(f"{n}: warm median / floor = {med[n]['warm'] / total:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

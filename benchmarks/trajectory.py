"""Benchmark of trajectory planning (not a test): `.venv/bin/python benchmarks/trajectory.py`.

Prints the median time [µs] of a 6-DoF joint move (UR5, random pair) and of a
20 mm SCARA line at 50 mm/s, split into Ruckig (calculation + copy-out),
sampling, IK and the rest (checks, FK at midpoints, derivatives), by wrapping
those functions with timers. Repeats after a warm-up; medians over `REPEATS`.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robline.cell.loader import load_cell  # noqa: E402
from robline.geometry import from_xyz_rpy, trans  # noqa: E402
from robline.robot.ik import make_solver  # noqa: E402
from robline.robot.model import load_robot  # noqa: E402
from robline.trajectory import fkbatch, ik_path, joint, line, profile  # noqa: E402

REPEATS = 300
_spent: dict[str, float] = defaultdict(float)


def _timed(name, fn):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            _spent[name] += time.perf_counter() - t0
    return wrapper


def _instrument() -> None:
    joint.time_rest_to_rest = _timed("ruckig", profile.time_rest_to_rest)
    line.time_rest_to_rest = _timed("ruckig", profile.time_rest_to_rest)
    profile.TimedProfile.sample = _timed("sampling", profile.TimedProfile.sample)
    ik_path.LineIK.solve = _timed("ik", ik_path.LineIK.solve)
    ik_path.LineIK.start = _timed("ik", ik_path.LineIK.start)
    fkbatch.BatchFK.positions = _timed("midpoint FK", fkbatch.BatchFK.positions)
    line.derivatives = _timed("qd/qdd", line.derivatives)
    line.rate_factor = _timed("rate checks", line.rate_factor)


def _run(label: str, fn, n: int = REPEATS) -> None:
    for _ in range(20):
        fn()
    totals, parts = [], defaultdict(list)
    for _ in range(n):
        _spent.clear()
        t0 = time.perf_counter()
        out = fn()
        totals.append(time.perf_counter() - t0)
        for k, v in _spent.items():
            parts[k].append(v)
    med = statistics.median(totals) * 1e6
    split = {k: statistics.median(v) * 1e6 for k, v in parts.items()}
    rest = med - sum(split.values())
    text = ", ".join(f"{k} {v:.0f}" for k, v in split.items())
    print(f"{label}: {len(out)} samples, median {med:.0f} µs ({text}, rest {rest:.0f}); "
          f"min {min(totals) * 1e6:.0f} µs")


def main() -> None:
    ur_spec = load_cell(ROOT / "cells" / "ur5_assembly.yaml")
    ur = load_robot(ur_spec.robot, ur_spec.base_dir)
    sc_spec = load_cell(ROOT / "cells" / "scara_assembly.yaml")
    sc = load_robot(sc_spec.robot, sc_spec.base_dir)
    solver = make_solver(sc)
    _instrument()
    rng = np.random.default_rng(1)
    a, b = ur.random_configuration(rng) * 0.3, ur.random_configuration(rng) * 0.3
    for dt in (0.004, 0.008):
        _run(f"UR5 joint move dt={dt * 1e3:.0f} ms",
             lambda: joint.plan_joint_move(a, b, ur.limits, dt=dt))
    T_e_tcf = from_xyz_rpy([-0.05409, -0.017179, 0.130], [0.0, 0.0, 0.0])
    q0 = np.array([0.3, 1.2, -0.1, 0.2])
    T0 = sc.fk(q0) @ T_e_tcf
    T1 = trans(0.0, 0.0, -0.02) @ T0
    for dt in (0.004, 0.008):
        _run(f"SCARA 20 mm line at 50 mm/s dt={dt * 1e3:.0f} ms",
             lambda: line.plan_line_move(solver, T0, T1, T_e_tcf, q0, sc.limits, 0.05, dt=dt))
    for length in (0.005, 0.02, 0.1):
        T1 = trans(0.0, 0.0, -length) @ T0
        for mode, bmin in (("sequential IK", 10 ** 9), ("batch IK", 2)):
            ik_path.BATCH_MIN = bmin
            _run(f"SCARA {length * 1e3:.0f} mm line, {mode}",
                 lambda: line.plan_line_move(solver, T0, T1, T_e_tcf, q0, sc.limits, 0.05))
    ik_path.BATCH_MIN = 32
    ur_solver = make_solver(ur)
    qu = np.radians([10, -100, 90, -80, -90, 20])
    U0 = ur.fk(qu) @ T_e_tcf
    U1 = trans(0.02, 0.0, -0.01) @ U0
    _run("UR5 22 mm line at 50 mm/s",
         lambda: line.plan_line_move(ur_solver, U0, U1, T_e_tcf, qu, ur.limits, 0.05))


if __name__ == "__main__":
    main()

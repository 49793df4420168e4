"""Joint moves: Ruckig state-to-state, rest to rest, time-synchronised across joints.

Speed scale s in (0, 1]: the limits become velocity·s, acceleration·s², jerk·s³.
This is the one mapping under which a scaled move is the full-speed move played
back slower, q_s(t) = q_1(s·t): the same path, every joint's velocity, acceleration
and jerk scaled by s, s², s³ and the duration by exactly 1/s. (Scaling all three
limits by s instead would change the profile's shape: a slow move with
full-speed-like jerks.)

The duration is the synchronised minimum, that of the slowest joint alone: from
rest to rest every other joint can always be slowed to finish with it. Ruckig's
phase synchronisation is asked for, so that when it is possible the move follows
the straight line in joint space; otherwise Ruckig synchronises time only.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence

import numpy as np

from robline.errors import TrajectoryError
from robline.robot.model import JointLimits
from robline.tolerances import TRAJECTORY_LIMIT_TOL
from robline.trajectory.check import format_joint, scaled_limits
from robline.trajectory.profile import sample_times, time_rest_to_rest
from robline.trajectory.types import SAMPLE_DT, JointTrajectory


def check_scale_dt(scale: float, dt: float) -> None:
    """TrajectoryError unless 0 < scale <= 1 and dt > 0 [s] (both finite)."""
    if not (np.isfinite(scale) and 0.0 < scale <= 1.0):
        raise TrajectoryError(f"speed scale must lie in (0, 1], got {scale!r}")
    if not (np.isfinite(dt) and dt > 0.0):
        raise TrajectoryError(f"sample period dt must be > 0 s, got {dt!r}")


def check_joints(q: Sequence[float] | np.ndarray, limits: JointLimits, what: str) -> np.ndarray:
    """`q` as a new float array of the right length, finite and within the position limits
    (up to TRAJECTORY_LIMIT_TOL, then clipped onto them); TrajectoryError naming the joint
    if not."""
    a = np.array(q, dtype=float).reshape(-1)
    n = len(limits.names)
    if a.shape != (n,):
        raise TrajectoryError(
            f"{what} has {a.size} joint values; the robot has {n} ({', '.join(limits.names)})"
        )
    values = a.tolist()  # scalar checks: cheaper than numpy calls for a handful of joints
    if not all(math.isfinite(x) for x in values):
        raise TrajectoryError(f"{what} is not finite: {values}")
    clip = False
    for j, (x, lo, hi) in enumerate(zip(values, limits.lower.tolist(), limits.upper.tolist())):
        if lo <= x <= hi:
            continue
        if x < lo - TRAJECTORY_LIMIT_TOL or x > hi + TRAJECTORY_LIMIT_TOL:
            kind = limits.kinds[j]
            raise TrajectoryError(
                f"{what}: joint {limits.names[j]!r} is at {format_joint(x, kind)}, outside "
                f"its limits [{format_joint(lo, kind)}, {format_joint(hi, kind)}]",
                joint=limits.names[j],
            )
        clip = True
    return np.minimum(np.maximum(a, limits.lower), limits.upper) if clip else a


def check_rate_limits(
    limits: JointLimits, scale: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`scaled_limits(limits, scale)`, each finite and > 0 (else TrajectoryError naming the
    joint): Ruckig would refuse them with a less readable message."""
    rates = scaled_limits(limits, scale)
    for quantity, values in zip(("velocity", "acceleration", "jerk"), rates):
        for j, x in enumerate(values.tolist()):
            if not 0.0 < x < math.inf:
                raise TrajectoryError(
                    f"joint {limits.names[j]!r} has {quantity} limit {x}; "
                    "every rate limit must be finite and > 0",
                    joint=limits.names[j],
                )
    return rates


def plan_joint_move(
    q0: Sequence[float] | np.ndarray,
    q1: Sequence[float] | np.ndarray,
    limits: JointLimits,
    scale: float = 1.0,
    dt: float = SAMPLE_DT,
) -> JointTrajectory:
    """The time-optimal jerk-limited joint move from rest at `q0` to rest at `q1` [rad|m].

    Limits: `limits` × (scale, scale², scale³) (module docstring). Sampled at
    0, dt, 2dt, ... [s] and at exactly the Ruckig duration, where q is exactly `q1`
    (the last interval lies in [dt/2, 3dt/2)); `qd`, `qdd` are Ruckig's own. A move of
    zero length is one sample. Raises TrajectoryError for bad input or a Ruckig failure.
    A move asked again (the same ends, limits and period) is copied from the last
    `MOVES_KEPT` planned: new arrays each time.
    """
    check_scale_dt(scale, dt)
    a = check_joints(q0, limits, "joint move start")
    b = check_joints(q1, limits, "joint move goal")
    if np.array_equal(a, b):
        z = np.zeros((1, len(a)))
        return JointTrajectory(np.zeros(1), b[None, :].copy(), z, z.copy(), "joint")
    vel, acc, jerk = check_rate_limits(limits, scale)
    key = b"|".join(x.tobytes() for x in (a, b, vel, acc, jerk, np.array([dt])))
    memo = _memo()
    kept = memo.pop(key, None)
    if kept is None:
        prof = time_rest_to_rest(a, b, vel, acc, jerk)
        t = sample_times(prof.duration, dt)
        q, qd, qdd = prof.sample(t)
        q[0], q[-1] = a, b  # exact ends (Ruckig's are within rounding)
        qd[0] = qd[-1] = 0.0
        qdd[0] = qdd[-1] = 0.0
        kept = (t, q, qd, qdd)
    memo[key] = kept  # the newest last
    if len(memo) > MOVES_KEPT:
        del memo[next(iter(memo))]
    t, q, qd, qdd = kept
    return JointTrajectory(t.copy(), q.copy(), qd.copy(), qdd.copy(), "joint")


#: joint moves `plan_joint_move` keeps (per thread), the last asked: a calibration stage
#: plans each of its moves when it is checked and again when it is made
MOVES_KEPT = 512
_local = threading.local()


def _memo() -> dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    memo = getattr(_local, "memo", None)
    if memo is None:
        memo = _local.memo = {}
    return memo

"""Straight-line moves: the TCF on a straight segment, orientation by slerp, timed by Ruckig.

Timing: one 1-DoF Ruckig rest-to-rest profile on an effective length that
combines translation and rotation,

    L = max(|p1 - p0|, ρ θ),     ρ = speed / angular_speed  [m/rad],

with the path's speed, acceleration and jerk limits (speed, accel, jerk). The
TCF moves at u = s/L of the way along both the segment and the rotation, so its
translation never exceeds speed, accel, jerk and its rotation never exceeds
angular_speed and accel/ρ, jerk/ρ [rad/s², rad/s³]: the rotation is timed as
if one radian were ρ metres. A speed scale s multiplies the path limits by
(s, s², s³) and the joint limits likewise (as for joint moves: the same motion,
played back at s).

Sampling and checks, in this order: IK at every sample (ik_path.py: batch or
sequential, branch flips and jumps found by bisection); FK at the joint-space
midpoint of every sample interval must lie within `path_tolerance` of the
segment, else dt is halved (at most `MAX_REFINE` times); joint velocity,
acceleration and jerk from finite differences (check.py) must lie within the
joint limits, else the whole line is slowed uniformly (path limits × (k, k², k³),
which scales every joint rate by k, k², k³) and planned again, down to
`MIN_SPEED_FACTOR` of the requested speed.

Derivatives `qd`, `qdd`: finite differences of the samples in time (second-order
central differences for unequal intervals), 0 at the two ends (rest to rest).
They are weighted means of the rates just checked, so they respect the limits
too. (The IK Jacobian would cost a solve per sample; the chain rule through the
path fraction, Q'(u)·u̇, was measured as accurate but three times the cost.)
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robline.errors import TrajectoryError
from robline.geometry import pose_error
from robline.robot.ik import Configuration, IKSolver
from robline.robot.model import JointLimits, RobotModel
from robline.tolerances import (
    LINE_IK_AGREE_TOL,
    LINE_START_ANGLE_TOL,
    LINE_START_POSITION_TOL,
    POSE_RIGID_TOL,
)
from robline.trajectory.check import finite_rates
from robline.trajectory.fkbatch import BatchFK
from robline.trajectory.ik_path import LineIK
from robline.trajectory.joint import check_joints, check_rate_limits, check_scale_dt
from robline.trajectory.path import StraightLine
from robline.trajectory.profile import sample_times, time_rest_to_rest
from robline.trajectory.types import SAMPLE_DT, JointTrajectory

#: default rotation speed of a line [rad/s] (90°/s)
ANGULAR_SPEED = math.pi / 2
#: default path acceleration [m/s²] and jerk [m/s³] (full acceleration in 56 ms), within
#: both cells' joint rates; a²/j = 55.6 mm/s, away from round speeds, where Ruckig 0.19
#: has a knife edge (profile.py: 5 mm at 50 mm/s would hit it with j = 20)
LINE_ACCEL = 1.0
LINE_JERK = 18.0
#: a line whose effective length is at most this [m] is already at its end: one sample
ZERO_LENGTH = 1e-12
#: default largest distance [m] of the TCF from the line between samples (0.01 mm)
PATH_TOLERANCE = 1e-5
#: a joint step beyond velocity limit × dt × this is examined as a possible jump
JUMP_MARGIN = 2.0
#: halvings of dt allowed to keep the TCF on the line between samples
MAX_REFINE = 3
#: each retiming aims this far below the limits
RETIME_MARGIN = 0.98
#: slowest retimed line allowed, as a fraction of the requested speed: a line that would
#: have to be more than 10x slower than asked passes near a singularity (or asks for far
#: more than the joints can give) and is refused
MIN_SPEED_FACTOR = 0.1
#: planning attempts (retimings and refinements together)
MAX_ATTEMPTS = 8

_fk_cache: weakref.WeakKeyDictionary[RobotModel, BatchFK] = weakref.WeakKeyDictionary()


def batch_fk(robot: RobotModel) -> BatchFK:
    fk = _fk_cache.get(robot)
    if fk is None:
        fk = _fk_cache[robot] = BatchFK(robot)
    return fk


def _rigid(T: np.ndarray, what: str) -> np.ndarray:
    """T as a float 4x4 rigid transform (rotation within POSE_RIGID_TOL), else TrajectoryError.
    Checked on Python floats: a dozen numpy calls would cost more than the arithmetic."""
    A = np.array(T, dtype=float)
    if A.shape != (4, 4):
        raise TrajectoryError(f"{what} must be a finite 4x4 pose, got shape {A.shape}")
    r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz, *last = A.ravel().tolist()
    gram = (
        r00 * r00 + r10 * r10 + r20 * r20 - 1.0,
        r01 * r01 + r11 * r11 + r21 * r21 - 1.0,
        r02 * r02 + r12 * r12 + r22 * r22 - 1.0,
        r00 * r01 + r10 * r11 + r20 * r21,
        r00 * r02 + r10 * r12 + r20 * r22,
        r01 * r02 + r11 * r12 + r21 * r22,
    )
    det = (
        r00 * (r11 * r22 - r12 * r21)
        - r01 * (r10 * r22 - r12 * r20)
        + r02 * (r10 * r21 - r11 * r20)
    )
    if not math.isfinite(px + py + pz + det + sum(gram)):
        raise TrajectoryError(f"{what} must be a finite 4x4 pose, got {A.tolist()}")
    defect = max(*(abs(g) for g in gram), abs(det - 1.0))
    if last != [0.0, 0.0, 0.0, 1.0] or defect > POSE_RIGID_TOL:
        raise TrajectoryError(
            f"{what} is not a rigid transform (last row {last}, "
            f"rotation off orthonormal by {defect:.2e})"
        )
    return A


def _positive(value: float, what: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise TrajectoryError(f"{what} must be a finite number > 0, got {value!r}")
    return v


@dataclass(frozen=True)
class LineRequest:
    """The arguments of one `plan_line_move` (its docstring), for `plan_line_moves`."""

    T_m_tcf0: np.ndarray
    T_m_tcf1: np.ndarray
    T_e_tcf: np.ndarray
    q0: np.ndarray
    limits: JointLimits
    speed: float
    angular_speed: float = ANGULAR_SPEED
    accel: float = LINE_ACCEL
    jerk: float = LINE_JERK
    scale: float = 1.0
    dt: float = SAMPLE_DT
    path_tolerance: float = PATH_TOLERANCE
    configuration: Configuration | None = None
    q_goal: np.ndarray | None = None


@dataclass(frozen=True)
class PreparedLine:
    """A line checked and ready to sample: its geometry, IK, start branch and rate limits."""

    request: LineRequest
    line: StraightLine
    length: float
    ik: LineIK
    q0: np.ndarray
    conf0: Configuration
    vel: np.ndarray
    acc: np.ndarray
    jrk: np.ndarray
    p_e: np.ndarray

    def sample(self, factor: float, step: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Sample times t [s] and path fractions u at speed `factor` every `step` [s]; None
        when Ruckig's duration rounds to 0 (already there)."""
        r = self.request
        prof = time_rest_to_rest(
            np.zeros(1),
            np.array([self.length]),
            np.array([r.speed * factor]),
            np.array([r.accel * factor**2]),
            np.array([r.jerk * factor**3]),
        )
        t = sample_times(prof.duration, step)
        if len(t) < 2:
            return None
        s, _, _ = prof.sample(t)
        u = np.minimum(s[:, 0] * (1.0 / self.length), 1.0)  # rounding may pass 1 by an ulp
        u[0], u[-1] = 0.0, 1.0
        return t, u

    def end_at_goal(self, q: np.ndarray) -> np.ndarray:
        """q with its last sample the requested `q_goal` where that agrees with the line's own
        IK there within LINE_IK_AGREE_TOL; else (the goal on another turn of a joint than
        the line reaches it by) q as the line reaches it."""
        goal = self.request.q_goal
        if goal is not None and float(np.max(np.abs(q[-1] - goal))) <= LINE_IK_AGREE_TOL:
            q[-1] = goal
        return q

    def timed(
        self, t: np.ndarray, q: np.ndarray
    ) -> tuple[JointTrajectory | None, float, tuple[str, int, float, int]]:
        """The samples `q` at times `t` ended at the goal (`end_at_goal`) and their rates
        checked: (the trajectory, or None if a joint rate exceeds its limit; the uniform
        time scaling that would bring every rate within it; the rate that sets it,
        `rate_factor`)."""
        q = self.end_at_goal(q)
        rates = finite_rates(t, q)
        k, worst = rate_factor(rates, self.vel, self.acc, self.jrk)
        if k < 1.0:
            return None, k, worst
        qd, qdd = derivatives(t, rates)
        return JointTrajectory(t, q, qd, qdd, "line"), k, worst


def stay(q0: np.ndarray) -> JointTrajectory:
    """The one-sample trajectory of a line that is already at its end."""
    z = np.zeros((1, len(q0)))
    return JointTrajectory(np.zeros(1), q0[None, :].copy(), z, z.copy(), "line")


def prepare(solver: IKSolver, r: LineRequest) -> PreparedLine | JointTrajectory:
    """Check a line's arguments and set it up (a one-sample trajectory if it is already at
    its end); raises TrajectoryError (`plan_line_move`)."""
    check_scale_dt(r.scale, r.dt)
    speed = _positive(r.speed, "line speed [m/s]")
    angular_speed = _positive(r.angular_speed, "line angular speed [rad/s]")
    _positive(r.accel, "line acceleration [m/s^2]")
    _positive(r.jerk, "line jerk [m/s^3]")
    _positive(r.path_tolerance, "path tolerance [m]")
    robot = solver.robot
    q0 = check_joints(r.q0, r.limits, "line start")
    T_e_tcf = _rigid(r.T_e_tcf, "T_e_tcf")
    T_m_tcf1 = _rigid(r.T_m_tcf1, "the line's end T_m_tcf1")
    T_start = robot.fk(q0) @ T_e_tcf
    dp, da = pose_error(T_start, _rigid(r.T_m_tcf0, "the line's start T_m_tcf0"))
    if dp > LINE_START_POSITION_TOL or da > LINE_START_ANGLE_TOL:
        raise TrajectoryError(
            f"a line must start where the robot is: T_m_tcf0 is {dp * 1e3:.6f} mm and "
            f"{math.degrees(da):.6f}° from FK(q0)·T_e_tcf (allowed {LINE_START_POSITION_TOL * 1e3} "
            "mm, 1e-6 rad); plan the line from the previous motion's end pose",
            u=0.0,
        )
    line = StraightLine(T_start, T_m_tcf1)
    rho = speed / angular_speed
    length = max(line.length, rho * line.angle)
    if length <= ZERO_LENGTH:  # already there (within rounding): one sample
        return stay(q0)
    ik = LineIK(solver, line, T_e_tcf, length, r.configuration)
    conf0 = ik.start(q0)
    vel, acc, jrk = check_rate_limits(r.limits, r.scale)
    return PreparedLine(r, line, length, ik, q0, conf0, vel, acc, jrk, T_e_tcf[:3, 3])


def plan_line_move(
    solver: IKSolver,
    T_m_tcf0: np.ndarray,
    T_m_tcf1: np.ndarray,
    T_e_tcf: np.ndarray,
    q0: Sequence[float] | np.ndarray,
    limits: JointLimits,
    speed: float,
    angular_speed: float = ANGULAR_SPEED,
    accel: float = LINE_ACCEL,
    jerk: float = LINE_JERK,
    scale: float = 1.0,
    dt: float = SAMPLE_DT,
    path_tolerance: float = PATH_TOLERANCE,
    configuration: Configuration | None = None,
) -> JointTrajectory:
    """A rest-to-rest straight TCF line from `T_m_tcf0` (= FK(q0)·T_e_tcf) to `T_m_tcf1`.

    Arguments: TCF poses [m] in the robot base frame, the tool's `T_e_tcf`, the
    start joints `q0` [rad|m], the joint `limits`, path `speed` [m/s],
    `angular_speed` [rad/s], `accel` [m/s²], `jerk` [m/s³], speed `scale` in (0, 1],
    sample period `dt` [s], `path_tolerance` [m], and optionally the branch to keep
    (default: q0's own; `LineRequest.q_goal`, for `plan_line`, also ends the line at the
    planned goal joints). Samples every dt (possibly refined) plus the exact end, where
    FK(q) is T_m_tcf1; `kind` "line". Raises TrajectoryError (module docstring).
    """
    request = LineRequest(
        np.asarray(T_m_tcf0),
        np.asarray(T_m_tcf1),
        np.asarray(T_e_tcf),
        np.asarray(q0),
        limits,
        speed,
        angular_speed,
        accel,
        jerk,
        scale,
        dt,
        path_tolerance,
        configuration,
    )
    return plan_line(solver, request)


def plan_line(solver: IKSolver, request: LineRequest) -> JointTrajectory:
    """`plan_line_move` of one request: attempts with refinements and retimings."""
    ln = prepare(solver, request)
    if isinstance(ln, JointTrajectory):
        return ln
    line, limits = ln.line, request.limits
    factor, step, refinements = request.scale, request.dt, 0
    for _ in range(MAX_ATTEMPTS):
        sampled = ln.sample(factor, step)
        if sampled is None:  # Ruckig's duration rounds to 0: already there
            return stay(ln.q0)
        t, u = sampled
        q = ln.ik.solve(u, ln.q0, ln.conf0, ln.vel * (np.diff(t) * JUMP_MARGIN)[:, None])
        # (b) the TCF between samples: FK at joint-space midpoints
        dev = line.distance(batch_fk(solver.robot).positions(0.5 * (q[1:] + q[:-1]), ln.p_e))
        i = int(np.argmax(dev))
        if dev[i] > request.path_tolerance:
            if refinements < MAX_REFINE:
                refinements += 1
                step *= 0.5
                continue
            um = 0.5 * (u[i] + u[i + 1])
            raise TrajectoryError(
                f"{line}: the TCF leaves the line by {dev[i] * 1e3:.3g} mm (allowed "
                f"{request.path_tolerance * 1e3:.3g} mm) between samples at {line.describe(um)}, "
                f"even sampled every {step * 1e3:.3g} ms: the line passes near a singularity, "
                "or the tolerance is tighter than sampling can keep",
                where=line.where(um),
                u=um,
            )
        # (c) joint rates, from finite differences of the samples
        traj, k, worst = ln.timed(t, q)
        if traj is not None:
            return traj
        factor *= k * RETIME_MARGIN
        if factor < MIN_SPEED_FACTOR * request.scale:
            quantity, j, ratio, idx = worst
            ui = float(u[min(idx, len(u) - 1)])
            raise TrajectoryError(
                f"{line} would need joint {limits.names[j]!r} at {ratio:.3g}× its {quantity} "
                f"limit near {line.describe(ui)}; only a line more than "
                f"{1 / MIN_SPEED_FACTOR:.0f}× slower than asked would respect it: the line passes "
                "near a singularity, or the speed asked is far beyond the joints; move the line, "
                "lower its speed, or use a joint move",
                where=line.where(ui),
                u=ui,
                joint=limits.names[j],
            )
    raise TrajectoryError(
        f"{line}: no timing within the joint limits and the path tolerance "
        f"after {MAX_ATTEMPTS} attempts (last speed factor {factor:.3g})"
    )


def derivatives(
    t: np.ndarray, rates: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """qd, qdd at the samples from the finite rates (check.finite_rates): qd_i the
    central difference, the mean of the slopes on either side weighted by the opposite
    interval (second order for unequal intervals), qdd_i = 2 q[t_i-1, t_i, t_i+1]; both 0
    at the two ends (rest). Convex combinations of the checked rates: within the limits
    whenever the finite differences are."""
    v_fd, a_fd, _ = rates
    n = len(t)
    qd = np.zeros((n, v_fd.shape[1]))
    qdd = np.zeros_like(qd)
    if n >= 3:
        h = np.diff(t)
        a, b = h[:-1, None], h[1:, None]
        qd[1:-1] = (b * v_fd[:-1] + a * v_fd[1:]) / (a + b)
        qdd[1:-1] = a_fd
    return qd, qdd


def rate_factor(
    rates: tuple[np.ndarray, np.ndarray, np.ndarray],
    vel: np.ndarray,
    acc: np.ndarray,
    jrk: np.ndarray,
) -> tuple[float, tuple[str, int, float, int]]:
    """(k, worst): the uniform time scaling k <= 1 that brings every joint rate (finite
    differences) within its limit (1 if already within; a rate of order n scales by k^n),
    and the rate that sets k: (quantity, joint index, rate / limit, sample index)."""
    k, worst = 1.0, ("velocity", 0, 0.0, 0)
    for quantity, arr, lim, order in zip(
        ("velocity", "acceleration", "jerk"), rates, (vel, acc, jrk), (1, 2, 3)
    ):
        if not len(arr):
            continue
        peaks = np.abs(arr).max(axis=0).tolist()
        for j, (peak, bound) in enumerate(zip(peaks, lim.tolist())):
            r = peak / bound
            if r > 1.0 and r ** (-1.0 / order) < k:
                k = r ** (-1.0 / order)
                worst = (quantity, j, r, int(np.argmax(np.abs(arr[:, j]))))
    return k, worst

"""Numeric inverse kinematics for any serial chain: damped least squares with restarts.

Each iteration evaluates the flange pose `oMf` and its LOCAL frame Jacobian J
(`computeJointJacobians` + `updateFramePlacement` + `getFrameJacobian`; see
docs/architecture.md, Pitfalls for why not `computeFrameJacobian`), the error twist

    e = log6(oMf^-1 T)          (LOCAL, like J: J dq = e is the Newton step)

and the Levenberg-Marquardt step of Sugihara (2011)

    dq = J^T (J J^T + λ I)^-1 e,   λ = DAMPING_GAIN |e|^2 + DAMPING_MIN,

so it behaves like damped steepest descent far from the target and like
Gauss-Newton near it: the last iterations converge quadratically, to well below
the 1e-9 m / 1e-9 rad contract (`CONVERGED` = 1e-10 on |e|). Joint limits are
respected by an active set: joints whose step would cross a limit are clamped
onto it, and the remaining joints re-solve for the rest of the error.

A redundant arm (more joints than the pose's six) reaches a pose along a family of
configurations (its self-motion), and which one the descent ends on depends on the seed:
on the Panda two seeds 0.3 rad apart reach the same camera pose with configurations whose
kinematic errors differ by 0.7 mm. A calibration measures the robot's error where it
stood, so the same pose must be the same configuration. With a `rest` posture (the cell's
`robot.home`), each converged solve therefore moves along the self-motion to the
configuration nearest `rest` in every joint but the last (least squares in the joints,
the pose held: the steps dq = J+ e + (I - J+ J) W (rest - q), W = diag(1, ..., 1, 0),
`NULL_ITERATIONS` at most, until the self-motion's step falls below `NULL_CONVERGED`); a
step that would cross a joint limit ends it where it is. The last joint turns the tool
about the flange's axis: left free, a turn of the tool is taken by it alone, as on a
six-axis arm, and the arm behind it stands as it stood (pulled towards `rest`, the
Panda's four near-vertical axes share a tool's turn and the arm's errors change with it).

An attempt starts at the seed (default: the middle of the joint ranges); when
it stalls (|e|^2 fails to drop by 20 % for `STALL_ITERATIONS` iterations) or
runs out of iterations, the next one starts from a configuration drawn
uniformly within the limits. The draws come from a `numpy.random.Generator`
made afresh for each `solve` from one seed the solver fixes at construction
(drawn once from the Generator passed in), so a solve's result depends on its
inputs only, not on the solves before it (a plan checked and the same plan
run get the same joints). After
`max_restarts` restarts it raises `UnreachableError` with the distance to the
nearest reachable flange position found and the best orientation error. It
never returns a configuration that misses the pose or breaks a limit.

The cost is Python glue, not Pinocchio: the loop keeps to ~14 small calls per
iteration (a preallocated 6x6 normal matrix, its diagonal as a view, an eigenpy
LLT reused for every solve: 1.9 µs against 2.7 µs for numpy's raw solve and
~5-9 µs for `np.linalg.solve`; limit checks on `tolist()` with `map`). Measured
on example-robot-data's Panda (panda_hand_tcp), 1000 targets FK(q uniform in
limits), default seed: 100 % success, 9 iterations median (44 at p95, the
attempts after a stall), ~9 µs per iteration without a limit hit, 15-25 µs on
average with the active-set steps (30 % of iterations), 125-210 µs median per
solve on a shared 2-core machine.
"""

from __future__ import annotations

import math
import operator

import eigenpy
import numpy as np
import pinocchio as pin

from robline.errors import (
    ConfigurationError,
    IKError,
    IKInputError,
    RobotModelError,
    UnreachableError,
)
from robline.robot.ik.common import flat_pose, is_rigid, pose_defect
from robline.robot.ik.types import Configuration, IKSolution, IKSolver
from robline.robot.model import RobotModel
from robline.tolerances import IK_ANGLE_TOL, IK_POSITION_TOL, POSE_RIGID_TOL

#: an attempt has converged when |log6(oMf^-1 T)| (m and rad mixed) falls below this
CONVERGED = 1e-10
#: λ = DAMPING_GAIN |e|^2 + DAMPING_MIN (Sugihara's LM damping, |e| in m and rad)
DAMPING_GAIN = 0.05
DAMPING_MIN = 1e-9
#: an iteration "improves" when |e|^2 drops below IMPROVEMENT x the best so far
IMPROVEMENT = 0.8
#: an attempt is abandoned after this many iterations in a row without improvement
STALL_ITERATIONS = 4
#: the self-motion towards the rest posture of a redundant arm: at most this many steps,
#: until the step along it is below this [rad]
NULL_ITERATIONS = 50
NULL_CONVERGED = 1e-10
#: default budgets
MAX_ITERATIONS = 100  # per attempt
MAX_RESTARTS = 100  # attempts after the first
#: the position-only fit that measures how far an unreachable pose is: iterations per
#: start, starts (the best full-pose attempt, then random draws), and when to stop [m]
DISTANCE_ITERATIONS = 100
DISTANCE_STARTS = 3
DISTANCE_RESOLUTION = 1e-8

_NO_BRANCH = Configuration()


class NumericIK(IKSolver):
    """Damped-least-squares IK of a `RobotModel`'s flange, within its joint limits.

    `rng`: the only source of randomness: one seed is drawn from it here (None: seed 0),
    and every `solve` draws its restart configurations from a fresh Generator of that
    seed, so the same call gives the same result whatever was solved before. `max_iterations`
    per attempt, `max_restarts` attempts after the first (from the seed). `rest` [rad | m]:
    the posture a redundant arm's self-motion is resolved towards (module docstring; None:
    none, the configuration the descent ends on).
    `solve(T, seed)` returns the configuration the first converging attempt
    reaches: with a seed near a solution, the solution near the seed. The
    numeric solver cannot choose a branch: a `Configuration` with a field set
    raises `ConfigurationError`. Not thread-safe (it owns the robot's
    `pinocchio.Data` and its work arrays).
    """

    def __init__(
        self,
        robot: RobotModel,
        rng: np.random.Generator | None = None,
        max_iterations: int = MAX_ITERATIONS,
        max_restarts: int = MAX_RESTARTS,
        rest: np.ndarray | None = None,
    ) -> None:
        super().__init__(robot)
        model = robot.model
        if model.nq != model.nv:
            raise RobotModelError(
                f"robot {robot.name!r}: the numeric IK handles joints with nq == nv only "
                f"(nq={model.nq}, nv={model.nv})"
            )
        if max_iterations < 1 or max_restarts < 0:
            raise IKInputError(
                "max_iterations must be >= 1 and max_restarts >= 0, found "
                f"{max_iterations} and {max_restarts}"
            )
        #: the seed of every solve's restart draws (one draw from `rng`, here and never again)
        self.seed = 0 if rng is None else int(rng.integers(2**63))
        self.max_iterations = int(max_iterations)
        self.max_restarts = int(max_restarts)
        self._model = model
        self._data = robot.data
        self._fid = robot.flange_id
        self._n = model.nv
        self._lo = np.array(robot.lower, dtype=float)
        self._hi = np.array(robot.upper, dtype=float)
        self._lo_l = self._lo.tolist()
        self._hi_l = self._hi.tolist()
        # restart draws: the limits where finite, else one turn / one metre
        span = np.where(np.array(robot.limits.kinds) == "prismatic", 1.0, math.pi)
        self._draw_lo = np.where(np.isfinite(self._lo), self._lo, -span)
        self._draw_hi = np.where(np.isfinite(self._hi), self._hi, span)
        self._mid = np.clip((self._draw_lo + self._draw_hi) / 2.0, self._lo, self._hi)
        self._A = np.empty((6, 6))
        self._diag = np.einsum("ii->i", self._A)  # writable view of A's diagonal
        self._llt = eigenpy.LLT(6)
        self._A3 = np.empty((3, 3))
        self._diag3 = np.einsum("ii->i", self._A3)
        self._llt3 = eigenpy.LLT(3)
        #: the rest posture of a redundant arm's self-motion (None: not resolved)
        self.rest = (
            None
            if rest is None or self._n <= 6
            else np.clip(np.array(rest, dtype=float).reshape(self._n), self._lo, self._hi)
        )

    # ------------------------------------------------------------------ API
    def solve(
        self,
        T_m_e: np.ndarray,
        seed: np.ndarray | None = None,
        configuration: Configuration | None = None,
    ) -> IKSolution:
        """A configuration within limits whose flange reaches `T_m_e`, starting at `seed`."""
        if configuration is not None and (
            configuration.shoulder is not None
            or configuration.elbow is not None
            or configuration.wrist is not None
        ):
            raise ConfigurationError(
                f"the numeric IK of robot {self.robot.name!r} cannot select a branch "
                f"({configuration}); give a seed on the wanted branch instead",
                configuration,
            )
        t = flat_pose(T_m_e)
        if not is_rigid(t, POSE_RIGID_TOL):  # a non-rigid target would fool log6
            raise pose_defect(t, self.robot.name) or IKError(
                f"robot {self.robot.name!r}: the requested pose is not a rigid transform; "
                "fix the target"
            )
        T = np.array(t).reshape(4, 4)
        target = pin.SE3(T)
        if seed is None:
            q = self._mid.copy()
        else:
            q = np.array(seed, dtype=float).reshape(self._n)
            np.maximum(q, self._lo, out=q)
            np.minimum(q, self._hi, out=q)
        total = 0
        best_e2, best_q = math.inf, q
        rng = None  # made at the first restart: most solves converge from the seed
        for attempt in range(self.max_restarts + 1):
            if attempt:
                if rng is None:
                    rng = self._rng()
                q = rng.uniform(self._draw_lo, self._draw_hi)
            q_end, its, e2, X = self._attempt(q, target)
            total += its
            if X is not None and self.rest is not None:
                q_end, X = self._to_rest(q_end, target, X)
            if X is not None:
                pos = float(np.linalg.norm(X.translation))
                ang = float(np.linalg.norm(pin.log3(X.rotation)))
                if pos <= IK_POSITION_TOL and ang <= IK_ANGLE_TOL:
                    return IKSolution(q_end, _NO_BRANCH, pos, ang, total)
            if e2 < best_e2:
                best_e2, best_q = e2, q_end
        raise self._unreachable(target, best_q, total, self._rng() if rng is None else rng)

    def _rng(self) -> np.random.Generator:
        """A fresh Generator of the solver's seed: the same stream for every solve."""
        return np.random.Generator(np.random.PCG64(self.seed))

    # ------------------------------------------------------------------ core
    def _attempt(
        self, q: np.ndarray, target: pin.SE3
    ) -> tuple[np.ndarray, int, float, pin.SE3 | None]:
        """One damped-least-squares descent from `q`: (q, iterations, best |e|^2, X or None).

        X = oMf^-1 T at the returned q when it converged (else None).
        """
        model, data, fid = self._model, self._data, self._fid
        cjj, ufp, gfj, log6, LOCAL = (
            pin.computeJointJacobians,
            pin.updateFramePlacement,
            pin.getFrameJacobian,
            pin.log6,
            pin.LOCAL,
        )
        A, diag = self._A, self._diag
        compute, lsolve = self._llt.compute, self._llt.solve
        lo_l, hi_l = self._lo_l, self._hi_l
        dot, le = np.dot, operator.le
        tol2 = CONVERGED * CONVERGED
        best = math.inf
        best_q = q
        stall = 0
        for it in range(1, self.max_iterations + 1):
            cjj(model, data, q)
            X = ufp(model, data, fid).actInv(target)
            ev = log6(X).vector
            a, b, c, x, y, z = ev.tolist()
            e2 = a * a + b * b + c * c + x * x + y * y + z * z
            if e2 < tol2:
                return q, it, e2, X
            if e2 < IMPROVEMENT * best:
                best, best_q, stall = e2, q, 0
            else:
                if e2 < best:
                    best, best_q = e2, q
                stall += 1
                if stall >= STALL_ITERATIONS:
                    return best_q, it, best, None
            J = gfj(model, data, fid, LOCAL)
            lam = DAMPING_GAIN * e2 + DAMPING_MIN
            dot(J, J.T, out=A)
            diag += lam
            compute(A)
            qn = q + lsolve(ev).dot(J)
            ql = qn.tolist()
            if not (all(map(le, lo_l, ql)) and all(map(le, ql, hi_l))):
                qn = self._limited_step(q, qn, J, ev, lam)
            q = qn
        return best_q, self.max_iterations, best, None

    def _to_rest(self, q: np.ndarray, target: pin.SE3, X: pin.SE3) -> tuple[np.ndarray, pin.SE3]:
        """Move the converged `q` along the self-motion towards `rest`, the pose held
        (module docstring); the configuration reached and its residual X."""
        assert self.rest is not None
        model, data, fid = self._model, self._data, self._fid
        eye = np.eye(self._n)
        w = np.ones(self._n)
        w[-1] = 0.0  # the last joint turns the tool about the flange's axis: free
        q_ok, X_ok = q, X
        for _ in range(NULL_ITERATIONS):
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
            Jp = np.linalg.pinv(J)
            null = (eye - Jp @ J) @ (w * (self.rest - q))
            dq = Jp @ pin.log6(X).vector + null
            qn = q + dq
            if np.any(qn < self._lo) or np.any(qn > self._hi):
                break  # a limit in the way: stay where the pose is held
            pin.computeJointJacobians(model, data, qn)
            Xn = pin.updateFramePlacement(model, data, fid).actInv(target)
            q, X = qn, Xn
            if float(np.linalg.norm(pin.log6(X).vector)) < CONVERGED:
                q_ok, X_ok = q, X
            if float(np.linalg.norm(null)) < NULL_CONVERGED:
                break
        return q_ok, X_ok

    def _limited_step(
        self, q: np.ndarray, qn: np.ndarray, J: np.ndarray, ev: np.ndarray, lam: float
    ) -> np.ndarray:
        """The step with the joints that would cross a limit clamped onto it (active set)."""
        lo, hi, A = self._lo, self._hi, self._A
        qc = np.minimum(np.maximum(qn, lo), hi)
        free = qc == qn
        dq_fixed = np.where(free, 0.0, qc - q)
        Jf = J * free
        np.dot(Jf, Jf.T, out=A)
        self._diag += lam
        self._llt.compute(A)
        qn = self._llt.solve(ev - J.dot(dq_fixed)).dot(Jf)
        qn += q
        qn += dq_fixed
        out: np.ndarray = np.minimum(np.maximum(qn, lo, out=qn), hi, out=qn)
        return out

    def _position_distance(self, target: pin.SE3, q: np.ndarray) -> tuple[float, np.ndarray]:
        """Levenberg-Marquardt on the position alone from `q`: the nearest flange position [m].

        An unreachable target is a large-residual problem, where undamped Gauss-Newton
        oscillates: steps that do not reduce the distance are refused and λ grows.
        Joints whose step would cross a limit are clamped onto it and the others
        re-solve (as in `_limited_step`).
        """
        model, data, fid = self._model, self._data, self._fid
        A, diag, llt = self._A3, self._diag3, self._llt3
        lo, hi, n = self._lo, self._hi, self._n
        p_t = target.translation

        def evaluate(q: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
            pin.computeJointJacobians(model, data, q)
            e = p_t - pin.updateFramePlacement(model, data, fid).translation
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3].copy()
            return e, float(np.linalg.norm(e)), J

        e, d, J = evaluate(q)
        lam = 1e-2
        for _ in range(DISTANCE_ITERATIONS):
            if d < 1e-12:
                break
            fixed = np.zeros(n, dtype=bool)
            dq_fixed = np.zeros(n)
            for _ in range(n):  # clamp the joints crossing a limit onto it, re-solve
                Jf = J * ~fixed
                np.dot(Jf, Jf.T, out=A)
                diag += lam
                llt.compute(A)
                qn = q + dq_fixed + llt.solve(e - J.dot(dq_fixed)).dot(Jf)
                qc = np.minimum(np.maximum(qn, lo), hi)
                crossing = qc != qn
                if not crossing.any():
                    break
                fixed |= crossing
                dq_fixed = np.where(fixed, qc - q, 0.0)
            qn = np.minimum(np.maximum(qn, lo), hi)
            en, dn, Jn = evaluate(qn)
            if dn < d:
                converged = d - dn < DISTANCE_RESOLUTION
                q, e, d, J = qn, en, dn, Jn
                lam = max(lam / 3.0, 1e-9)
                if converged:
                    break
            else:
                lam *= 4.0
                if lam > 1e8:
                    break
        return d, q

    def _unreachable(
        self, target: pin.SE3, best_q: np.ndarray, iterations: int, rng: np.random.Generator
    ) -> UnreachableError:
        """The error after every attempt failed, with how far off the best attempts were."""
        name = self.robot.name
        X = pin.SE3(self.robot.fk(best_q)).actInv(target)
        pos_best = float(np.linalg.norm(X.translation))
        ang_best = float(np.linalg.norm(pin.log3(X.rotation)))
        dist = pos_best
        for k in range(DISTANCE_STARTS):
            q0 = best_q if k == 0 else rng.uniform(self._draw_lo, self._draw_hi)
            dist = min(dist, self._position_distance(target, q0)[0])
        attempts = self.max_restarts + 1
        if dist > 1e-6:
            what = (
                f"the target position is {dist * 1e3:.6g} mm from the nearest flange "
                "position found (outside the reach within the joint limits)"
            )
        else:
            what = (
                "the target position is reachable but not with this orientation within "
                "the joint limits"
            )
        return UnreachableError(
            f"pose unreachable for robot {name!r}: {what}; the best of {attempts} attempts "
            f"({iterations} iterations) missed by {pos_best * 1e3:.6g} mm and "
            f"{math.degrees(ang_best):.6g}°",
            distance=dist,
            angle=ang_best,
        )

"""Inverse kinematics along a sampled straight line, with branch-flip and jump detection.

Two ways to solve the samples, chosen for speed and checked to agree:

- batch: one `solve_batch` over all samples, seeded with the start (vectorised
  numpy; SCARA and UR solvers), used when the solver has its own batch and there
  are at least `BATCH_MIN` samples. The branch at the end is read from one scalar
  solve there; if it differs from the start's, or the batch fails a sample, or
  any joint jumps between samples, the samples are solved again one by one;
- sequential: `solve(T_i, seed=q_{i-1})` for every sample, which reports each
  sample's branch (`IKSolution.configuration`): a change is a branch flip.

A jump (a joint step beyond `max_step`, normally its velocity limit × dt × a
margin) is either speed, cured by slowing down, or a discontinuity: a branch
flip, a 2π wrap or a singularity. Bisection tells them apart: halving the
interval halves a continuous step but never a jump; a step still above
`JUMP_ABS` once the interval is `BISECT_RESOLUTION` long is a discontinuity.
"""

from __future__ import annotations

import math

import numpy as np

from robline.errors import IKError, TrajectoryError
from robline.geometry import inv
from robline.robot.ik import Configuration, IKSolution, IKSolver
from robline.tolerances import LINE_IK_AGREE_TOL, LINE_START_Q_TOL
from robline.trajectory.check import format_joint
from robline.trajectory.path import StraightLine

TAU = 2.0 * math.pi

#: from this many samples on, a solver's own vectorised `solve_batch` is used
BATCH_MIN = 32
#: joint step [rad|m] below which an interval counts as continuous
JUMP_ABS = 1e-5
#: bisection stops at intervals this long [m of the path's effective length]
BISECT_RESOLUTION = 1e-9
#: jumps bisected at most per solve (the largest ones)
MAX_BISECT = 4


def has_batch(solver: IKSolver) -> bool:
    """True if the solver overrides `IKSolver.solve_batch` (a vectorised one)."""
    return type(solver).solve_batch is not IKSolver.solve_batch


class LineIK:
    """Joint values along `line` (TCF poses) for a tool `T_e_tcf`, by `solver`.

    `length` [m] is the path's effective length (bisection resolution). With a
    `configuration`, every sample is solved on that branch (sequentially)."""

    def __init__(
        self,
        solver: IKSolver,
        line: StraightLine,
        T_e_tcf: np.ndarray,
        length: float,
        configuration: Configuration | None = None,
    ) -> None:
        self.solver = solver
        self.line = line
        self.T_tcf_e = inv(np.asarray(T_e_tcf, dtype=float))
        self.length = length
        self.configuration = configuration
        self.names = solver.robot.limits.names
        self.kinds = solver.robot.limits.kinds

    def flange_poses(self, u: np.ndarray) -> np.ndarray:
        """(N, 4, 4) `T_m_e` along the line at path fractions u."""
        T = self.line.poses(u)
        n = len(T)
        T_m_e: np.ndarray = (T.reshape(4 * n, 4) @ self.T_tcf_e).reshape(n, 4, 4)
        return T_m_e

    def solve_one(self, T: np.ndarray, seed: np.ndarray, u: float) -> IKSolution:
        try:
            return self.solver.solve(T, seed, self.configuration)
        except IKError as exc:
            raise TrajectoryError(
                f"{self.line} cannot be followed at {self.line.describe(u)}: {exc}",
                where=self.line.where(u),
                u=u,
            ) from exc

    def start(self, q0: np.ndarray) -> Configuration:
        """The branch of the start configuration q0 (TrajectoryError if q0 is not on the
        requested branch)."""
        sol = self.solve_one(self.line.T0 @ self.T_tcf_e, q0, 0.0)
        if self.configuration is not None and np.max(np.abs(sol.q - q0)) > LINE_START_Q_TOL:
            raise TrajectoryError(
                f"{self.line}: the start configuration is not on the requested branch "
                f"({self.configuration}); its pose on that branch is {sol.q.tolist()}",
                u=0.0,
                where=0.0,
            )
        return sol.configuration

    def solve(
        self, u: np.ndarray, q0: np.ndarray, conf0: Configuration, max_step: np.ndarray
    ) -> np.ndarray:
        """(N, nq) joint values at path fractions u (u[0] = 0 gives q0 itself); raises
        TrajectoryError on an unreachable sample, a branch flip or a discontinuity.
        `max_step` (N-1, nq) [rad|m]: steps beyond it are examined as possible jumps."""
        T = self.flange_poses(u)
        if self.configuration is None and has_batch(self.solver) and len(u) >= BATCH_MIN:
            q = self._batch(T, q0, conf0)
            if q is not None and not self._jumps(q, max_step).size:
                return q
        q = self._sequential(T, u, q0, conf0)
        jumps = self._jumps(q, max_step)
        for i in jumps[:MAX_BISECT]:
            self._bisect(float(u[i]), q[i], float(u[i + 1]), q[i + 1], conf0)
        return q

    def _batch(self, T: np.ndarray, q0: np.ndarray, conf0: Configuration) -> np.ndarray | None:
        """All samples by `solve_batch` seeded with q0, or None if a sample fails or the end's
        branch (one scalar solve) is not the start's."""
        b = self.solver.solve_batch(T[1:], q0)
        if not b.ok.all():
            return None
        q = np.empty((len(T), len(q0)))
        q[0] = q0
        q[1:] = b.q
        return q if self.ends_on_branch(T[-1], q[-2], q[-1], conf0) else None

    def ends_on_branch(
        self, T_end: np.ndarray, q_prev: np.ndarray, q_end: np.ndarray, conf0: Configuration
    ) -> bool:
        """Whether the line's end `T_end`, solved alone from the sample before (`q_prev`), is
        on the start's branch `conf0` and agrees with the batch's `q_end` within
        LINE_IK_AGREE_TOL (TrajectoryError if it has no solution)."""
        end = self.solve_one(T_end, q_prev, 1.0)
        off = float(np.max(np.abs(end.q - q_end)))
        return end.configuration == conf0 and not off > LINE_IK_AGREE_TOL

    def _sequential(
        self, T: np.ndarray, u: np.ndarray, q0: np.ndarray, conf0: Configuration
    ) -> np.ndarray:
        """Sample by sample, each seeded with the previous one; a branch change raises."""
        q = np.empty((len(T), len(q0)))
        q[0] = q0
        prev = q0
        check = self.configuration is None
        for i in range(1, len(T)):
            sol = self.solve_one(T[i], prev, float(u[i]))
            if check and sol.configuration != conf0:
                raise self._flip(float(u[i - 1]), float(u[i]), conf0, sol.configuration)
            q[i] = prev = sol.q
        return q

    @staticmethod
    def _jumps(q: np.ndarray, max_step: np.ndarray) -> np.ndarray:
        """Indices i of intervals (i, i+1) with a step beyond max_step, largest first."""
        over = (np.abs(np.diff(q, axis=0)) / max_step).max(axis=1)
        idx = np.flatnonzero(over > 1.0)
        return idx[np.argsort(-over[idx])]

    def _flip(
        self, ua: float, ub: float, conf0: Configuration, conf: Configuration
    ) -> TrajectoryError:
        u = 0.5 * (ua + ub)
        return TrajectoryError(
            f"{self.line} changes the arm's branch from ({conf0}) to ({conf}) at "
            f"{self.line.describe(u)}: it passes through or near a singularity or a joint "
            "limit of that branch; split the move, use a joint move, or move the line",
            where=self.line.where(u),
            u=u,
        )

    def _bisect(
        self, ua: float, qa: np.ndarray, ub: float, qb: np.ndarray, conf0: Configuration
    ) -> None:
        """Return if the path is continuous between ua and ub; raise if it jumps."""
        check = self.configuration is None
        while (ub - ua) * self.length > BISECT_RESOLUTION:
            um = 0.5 * (ua + ub)
            sol = self.solve_one(self.flange_poses(np.array([um]))[0], qa, um)
            if check and sol.configuration != conf0:
                raise self._flip(ua, ub, conf0, sol.configuration)
            d1 = float(np.max(np.abs(sol.q - qa)))
            d2 = float(np.max(np.abs(qb - sol.q)))
            if d1 >= d2:
                ub, qb = um, sol.q
            else:
                ua, qa = um, sol.q
            if max(d1, d2) <= JUMP_ABS:
                return
        jump = qb - qa
        j = int(np.argmax(np.abs(jump)))
        if abs(jump[j]) <= JUMP_ABS:
            return
        u = 0.5 * (ua + ub)
        turns = abs(jump[j]) / TAU
        if self.kinds[j] == "revolute" and turns > 0.5 and abs(turns - round(turns)) < 1e-3:
            why = (
                f"the joint would pass its limit there and the IK takes the in-limit "
                f"value {round(turns)} turn(s) away"
            )
        else:
            why = "the line passes through a singularity or the arm changes branch there"
        raise TrajectoryError(
            f"{self.line} makes joint {self.names[j]!r} jump by "
            f"{format_joint(jump[j], self.kinds[j])} at {self.line.describe(u)}: {why}; split "
            "the move, use a joint move, or move the line",
            where=self.line.where(u),
            u=u,
            joint=self.names[j],
        )

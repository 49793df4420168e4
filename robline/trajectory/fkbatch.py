"""Forward kinematics of one point for many configurations at once, vectorised in numpy.

Used to check straight lines between samples (one FK per sample interval): a
Python loop over Pinocchio costs ≈ 2.5 µs per configuration in glue; this costs
about ten numpy calls per joint for any number of configurations. It reads the
serial chain from the robot's Pinocchio model (joint placements, revolute or
prismatic joints about / along an axis, the flange frame's placement) and maps
the point backwards from the flange to the base,

    x_m = M_1 J_1(q_1) M_2 J_2(q_2) ... M_n J_n(q_n) F x_e,

so the state is one (3, N) array of points, never N rotation matrices. It is
checked against `RobotModel.fk` in the tests; a model it cannot read (a
branching tree, another joint type) falls back to that loop. Units [m], [rad].
"""

from __future__ import annotations

import numpy as np

from robline.robot.chain import joint_axis
from robline.robot.model import RobotModel

#: how one joint moves a point: (kind "R" | "P", unit axis, axis-aligned, the two coordinates
#: an aligned rotation turns, the axis's sign)
_Motion = tuple[str, np.ndarray, bool, int, int, float]
#: one joint of the chain: its placement's rotation and translation (3, 1), motion, q index
_Step = tuple[np.ndarray, np.ndarray, _Motion, int]


class BatchFK:
    """`positions(q, p_e)`: the points `T_m_e(q_i) @ p_e` for many configurations q (N, nq)."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        model = robot.model
        steps: list[_Step] = []
        chain = True  # a serial chain of joints this class reads
        for i in range(1, model.njoints):
            jm = model.joints[i]
            axis = joint_axis(jm)
            if axis is None or model.parents[i] != i - 1 or jm.nq != 1:
                chain = False
                break
            M = model.jointPlacements[i]
            kind, a = axis
            k = int(np.argmax(np.abs(a)))
            aligned = abs(abs(a[k]) - 1.0) < 1e-15
            # a rotation about axis k turns coordinates i, j (cyclic i, j, k); sign for -axis
            motion = (kind, a, aligned, (k + 1) % 3, (k + 2) % 3, float(np.sign(a[k])))
            steps.append((M.rotation.copy(), M.translation.copy()[:, None], motion, jm.idx_q))
        frame = model.frames[robot.flange_id]
        if chain and frame.parentJoint != model.njoints - 1:
            chain = False
        self._steps: list[_Step] | None = steps[::-1] if chain else None
        self._flange = (frame.placement.rotation.copy(), frame.placement.translation.copy())

    @property
    def vectorised(self) -> bool:
        """False when the model is not a chain this class reads (the loop fallback is used)."""
        return self._steps is not None

    def positions(self, q: np.ndarray, p_e: np.ndarray) -> np.ndarray:
        """(N, 3) [m]: the point p_e (3,) given in the flange frame e, in the base frame m."""
        q = np.asarray(q, dtype=float).reshape(-1, self.robot.nq)
        p_e = np.asarray(p_e, dtype=float)
        if self._steps is None:
            out = [self.robot.fk(qi) for qi in q]
            return np.array([T[:3, :3] @ p_e + T[:3, 3] for T in out]).reshape(-1, 3)
        n = len(q)
        Rf, tf = self._flange
        x = np.empty((3, n))
        x[:] = (Rf @ p_e + tf)[:, None]
        for R, t, (kind, a, aligned, i, j, sign), iq in self._steps:
            v = q[:, iq]
            if kind == "P":
                x += a[:, None] * v
            elif aligned:
                c, s = np.cos(v), np.sin(v)
                if sign < 0.0:
                    s = -s
                xi, xj = x[i], x[j]
                x[i], x[j] = c * xi - s * xj, s * xi + c * xj
            else:  # Rodrigues: c x + s (a × x) + (1 - c)(a·x) a
                c, s = np.cos(v), np.sin(v)
                cross = np.cross(a, x, axisb=0).T
                dot = a @ x
                x = c * x + s * cross + a[:, None] * ((1.0 - c) * dot)
            x = R @ x
            x += t
        return x.T.copy()

"""The first-order flange error of a serial robot's kinematic parameters.

The parameters are the classical ones of robot calibration, per joint i (model order): its
zero offset (rad | m, added to the commanded q_i) and its placement's error Delta_i (the
placement in its parent, before the joint's motion, becomes `placement_i @ Delta_i`): three
translations (x, y, z in the placement's frame) [m] and two tilts about the axes normal to
the joint's axis [rad] (a turn about the axis itself is the offset). With every error small,
the true flange is

    T_m_e_true(q) = exp([xi(q)]) T_m_e(q),   xi(q) = G(q) delta                       (1)

xi = (v, w) the spatial twist in the base frame m (v the velocity of the point at m's
origin, pinocchio's order: linear first), and column j of G(q) the twist of parameter j:

    offset of joint i:        Ad(oMi(q)) S_i           (S_i its motion subspace)
    placement error of i:     Ad(oMi(q) J_i(q_i)^-1) e (e = (t, 0) or (0, u), (0, v))

oMi the joint's frame after its motion, J_i(q_i) the motion itself. The error of a point P
[m] of the flange's body (base frame) is then v + w x P; second-order terms are the product
of two errors times a lever (a few um for a 0.1 deg, 0.5 mm class arm over 0.8 m).
The virtual cell draws its true robots in exactly these parameters; a map fitted in them
(`robline.calibration.local_map.kinematic`) has no model error of first order.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import numpy as np
import pinocchio as pin

from robline.robot.model import RobotModel


def joint_axis(robot: RobotModel, i: int) -> np.ndarray:
    """The unit axis of joint i (1-based, model order) in its own frame."""
    jm = robot.model.joints[i]
    jd = jm.createData()
    jm.calc(jd, np.zeros(jm.nq))
    S = np.asarray(jd.S).ravel()
    axis = S[3:] if np.linalg.norm(S[3:]) > 0.5 else S[:3]
    unit: np.ndarray = axis / np.linalg.norm(axis)
    return unit


def axis_normals(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors normal to `axis` and to each other (the tilts' axes)."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


PER_JOINT = ("offset", "x", "y", "z", "tilt_u", "tilt_v")  #: the parameters of each joint


class ErrorJacobian:
    """G(q) of eq. (1) for a robot's nominal model (its own `pinocchio.Data`: not
    thread-safe). `names[j]` is parameter j, '<joint>.<what>' (`PER_JOINT`); `angular[j]`
    whether it is an angle [rad] (else a length [m])."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot_name = robot.name
        self.model = robot.model
        self.data = robot.model.createData()
        self.flange_id = robot.flange_id
        self.names: list[str] = []
        self.angular: list[bool] = []
        self._local: list[tuple[int, bool, np.ndarray]] = []  # (joint, after motion, twist)
        for i, (name, kind) in enumerate(zip(robot.limits.names, robot.limits.kinds), start=1):
            axis = joint_axis(robot, i)
            u, v = axis_normals(axis)
            zero = np.zeros(3)
            offset = np.concatenate([axis, zero] if kind == "prismatic" else [zero, axis])
            twists = [
                (True, offset),
                *((False, np.concatenate([e, zero])) for e in np.eye(3)),
                (False, np.concatenate([zero, u])),
                (False, np.concatenate([zero, v])),
            ]
            for what, (after, tw) in zip(PER_JOINT, twists):
                self.names.append(f"{name}.{what}")
                self.angular.append(
                    what.startswith("tilt") or (what == "offset" and kind != "prismatic")
                )
                self._local.append((i, after, tw))
        self.n = len(self.names)
        self.fk = robot.fk  #: the nominal `T_m_e` [m] at joints q (the robot's own)

    @cached_property
    def scale(self) -> np.ndarray:
        """(n,) what turns a unit of each parameter into its effect [m]: the reach for an
        angle, 1 for a length (the kinematic map's penalty weighs them alike)."""
        reach = self.reach()
        return np.array([reach if a else 1.0 for a in self.angular])

    def twists(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """G(q) (6, n): column j the spatial twist (v, w) in the base frame of a unit of
        parameter j [m | rad per unit], at nominal joints `q` [rad | m]."""
        qa = np.asarray(q, dtype=float)
        pin.forwardKinematics(self.model, self.data, qa)
        G = np.empty((6, self.n))
        adjoint: dict[tuple[int, bool], np.ndarray] = {}
        for j, (i, after, tw) in enumerate(self._local):
            key = (i, after)
            if key not in adjoint:
                M = self.data.oMi[i]
                if not after:  # the placement's frame: before joint i's motion
                    M = self.data.oMi[self.model.parents[i]] * self.model.jointPlacements[i]
                adjoint[key] = M.action
            G[:, j] = adjoint[key] @ tw
        return G

    def point_jacobian(self, q: Sequence[float] | np.ndarray, P: Sequence[float]) -> np.ndarray:
        """(3, n): the error of the point `P` [m] (base frame) of the flange's body per unit
        of each parameter, v + w x P."""
        G = self.twists(q)
        p = np.asarray(P, dtype=float)
        return G[:3] - np.cross(p, G[3:].T).T  # w x P = -P x w

    def reach(self) -> float:
        """The flange's distance from the base origin at q = 0 [m], the lever that turns an
        angle into a length for the fit's prior (at least 0.1 m)."""
        q0 = np.zeros(self.model.nq)
        pin.forwardKinematics(self.model, self.data, q0)
        T = pin.updateFramePlacement(self.model, self.data, self.flange_id)
        return max(0.1, float(np.linalg.norm(T.translation)))


__all__ = ["PER_JOINT", "ErrorJacobian", "axis_normals", "joint_axis"]

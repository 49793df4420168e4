"""Using a region's local map (`robline.compensation.model`, whose docstring has the equations):
the error at a point, eq. (1)'s perturbation of a flange pose and the command that puts
the TRUE tool on a goal.

`predict(model, T_m_e, q, height, lever)` is delta at a nominal configuration (q: its
joints, needed by a joint map; height: of the point [m], default the map's plane, eq. 4;
lever: its depth below the flange [m], default the camera's, eq. 6); `perturb` is (1);
`compensate(model, T_m_tcf_goal, T_e_tcf, solve, tool)` the command whose true TCF lands
on the goal: the fixed point of T_cmd = unperturb(T_goal, delta(T_cmd)); each iteration
shrinks the error by the map's gradient (~0.005), so two leave ~10 nm of a 1 mm
correction; a joint map needs `solve`, the nominal IK of a TCF pose on the map's branch.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from robline.compensation.model import ARM_JOINTS, LocalMap, as_map
from robline.errors import LocalMapError
from robline.geometry import se3
from robline.robot.error_jacobian import ErrorJacobian

COMPENSATE_ITERATIONS = 2


def predict(
    model: LocalMap | Mapping[str, Any],
    T_m_e: np.ndarray,
    q: np.ndarray | None = None,
    height: float | None = None,
    lever: float | None = None,
    jacobian: ErrorJacobian | None = None,
    point_e: Sequence[float] | np.ndarray | None = None,
) -> np.ndarray:
    """delta = (dx, dy, dtheta) [m, m, rad] at the nominal flange pose `T_m_e` (joints `q`
    [rad | m], needed by a joint map) for a point of the tool at `height` [m] in the base
    frame (None: at the map's plane, eq. 1; else eq. 4), `lever` [m] below the flange
    (None: the camera's; else eq. 6); a kinematic map (eq. 7) needs `q`, the robot's
    `jacobian` and the point `point_e` [m] in e (the TCF that must land)."""
    lm = as_map(model)
    if lm.coordinates == "kinematic":
        if jacobian is None or q is None or point_e is None:
            raise LocalMapError("a kinematic map needs the joints, the robot and the point")
        return np.array(lm.kinematic_delta(jacobian.twists(q), T_m_e, point_e))
    s = lm.coords(np.asarray(T_m_e)[:2, 3], q)[0]
    return np.array(lm.delta_at(float(s[0]), float(s[1]), height, lever))


def lever_of(T_m_tcf: np.ndarray, T_e_tcf: np.ndarray, height: float | None = None) -> float:
    """How far below the flange [m] (along its Z) lies the point of the tool at `height` [m]
    (base frame; None: the TCF itself) on the TCF's axis, the TCF at `T_m_tcf`."""
    T = np.asarray(T_m_tcf, dtype=float)
    below = 0.0 if height is None else (float(T[2, 3]) - float(height)) * -float(T[2, 2])
    return float(np.asarray(T_e_tcf)[2, 3]) + below


def perturb(T_m_e: np.ndarray, delta: Sequence[float] | np.ndarray) -> np.ndarray:
    """Eq. (1): the true flange pose for the nominal one and its error delta."""
    T = np.array(T_m_e, dtype=float)
    T[:3, :3] = se3.rot_z(float(delta[2])) @ T[:3, :3]
    T[0, 3] += delta[0]
    T[1, 3] += delta[1]
    return T


def unperturb(T_m_e_true: np.ndarray, delta: Sequence[float] | np.ndarray) -> np.ndarray:
    """The inverse of `perturb`: the nominal pose whose true pose is `T_m_e_true` (eq. 1
    turns about the flange origin and shifts independently: undo both)."""
    return perturb(T_m_e_true, (-float(delta[0]), -float(delta[1]), -float(delta[2])))


def compensate_q(
    model: LocalMap | Mapping[str, Any],
    T_m_tcf_goal: np.ndarray,
    T_e_tcf: np.ndarray,
    solve: Callable[[np.ndarray], np.ndarray] | None = None,
    tool: str | None = None,
    iterations: int = COMPENSATE_ITERATIONS,
    q_goal: np.ndarray | None = None,
    height: float | None = None,
    lever: float | None = None,
    jacobian: ErrorJacobian | None = None,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """The TCF pose to command so that the TRUE TCF of `tool` (TCF `T_e_tcf` as the database
    has it) lands on `T_m_tcf_goal` [m], the joints `solve` gives for it (None without
    `solve`) and delta there. `solve(T_m_tcf) -> q` is the nominal IK of the tool on the
    map's branch (`q_goal`: its answer for the goal, if known); an xy map does without it.
    The map's lever and yaw correction applies if `tool` is the camera that made it.
    `height` [m]: of the point that must land, on the TCF's axis (None: the TCF goal's
    own), e.g. the origin of a part the tool holds: the whole tool moves as the map says,
    and its tilt (eq. 4) and lean (eq. 6) parts depend on the point's height and on how far
    below the flange it lies: `lever` [m] (None: `lever_of` the point at `height` under
    the TCF goal; a pick's approach passes the lever at its contact). A kinematic map
    needs the robot's `jacobian` (its delta is eq. 7 at that point)."""
    lm = as_map(model)
    if lm.coordinates != "xy" and solve is None:
        raise LocalMapError(f"compensating with a {lm.model} map needs the IK (`solve`)")
    if lm.coordinates == "kinematic" and jacobian is None:
        raise LocalMapError("compensating with a kinematic map needs the robot's error Jacobian")
    T_e_true = lm.camera_tcf(tool, T_e_tcf)
    if lever is None:
        lever = lever_of(T_m_tcf_goal, T_e_tcf, height)
    goal = np.asarray(T_m_tcf_goal, dtype=float) @ se3.inv(T_e_true)  # the true flange wanted
    cmd = goal
    q = q_goal if q_goal is not None or solve is None else solve(T_m_tcf_goal)
    delta: tuple[float, float, float] = (0.0, 0.0, 0.0)
    j0, j1 = ARM_JOINTS
    z = float(np.asarray(T_m_tcf_goal)[2, 3]) if height is None else float(height)
    point = (float(T_e_true[0, 3]), float(T_e_true[1, 3]), lever)
    for _ in range(iterations):
        if lm.coordinates == "kinematic":
            assert q is not None and jacobian is not None
            delta = lm.kinematic_delta(jacobian.twists(q), cmd, point)
        elif lm.coordinates == "xy":
            delta = lm.delta_at(float(cmd[0, 3]), float(cmd[1, 3]), z, lever)
        else:
            assert q is not None
            delta = lm.delta_at(float(q[j0]), float(q[j1]), z, lever)
        cmd = unperturb(goal, delta)
        if solve is not None:
            q = solve(cmd @ T_e_tcf)
    return cmd @ T_e_tcf, q, np.array(delta)


def compensate(
    model: LocalMap | Mapping[str, Any],
    T_m_tcf_goal: np.ndarray,
    T_e_tcf: np.ndarray,
    solve: Callable[[np.ndarray], np.ndarray] | None = None,
    tool: str | None = None,
    iterations: int = COMPENSATE_ITERATIONS,
    height: float | None = None,
    jacobian: ErrorJacobian | None = None,
) -> np.ndarray:
    """The TCF pose to command so that the TRUE TCF of `tool` lands on `T_m_tcf_goal` [m]
    (`compensate_q` without the joints)."""
    return compensate_q(
        model, T_m_tcf_goal, T_e_tcf, solve, tool, iterations, height=height, jacobian=jacobian
    )[0]


__all__ = [
    "COMPENSATE_ITERATIONS",
    "compensate",
    "compensate_q",
    "lever_of",
    "perturb",
    "predict",
    "unperturb",
]

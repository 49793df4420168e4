"""Least-squares TCF fits over any number of configurations (beyond the paper, DESIGN §4.3).

Gauss-Newton (numpy only) on all readings at once, started from a linear solution that
treats cos/sin of the unknown angle as independent (exact for noise-free data), with
standard uncertainties from the Jacobian and the residual variance. The measurement
models are those of eqs. 5-9 (camera) and 12-19 (tablet), for flange Z axes parallel
to one joint axis n (SCARA-like; a turn about n may come with any flange move).
Sign conventions as in `robline.calibration.tcf.closed_form`. Units [m], [rad].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from robline.calibration.tcf.closed_form import (
    MAX_TILT,
    MIN_MOVE,
    MIN_ROTATION,
    check_points,
    check_poses,
    flip,
    rot2,
    wrap,
)
from robline.errors import CalibrationError
from robline.geometry import se3
from robline.tolerances import TCF_FIT_STEP_TOL, TCF_RCOND_MIN

MAX_ITERATIONS = 30
_S = np.array([[0.0, -1.0], [1.0, 0.0]])  # d rot2(a) / da = rot2(a) @ _S


@dataclass(frozen=True)
class CameraTcfFit:
    """Camera TCF `T_e_v` = trans(x, y, z) Rz(theta) [Rx(pi)] fitted over all configurations:
    x, y [m], theta [rad]; `dot_m` the dot in m [m] (its component along the joint axis
    fixed by z); `residual_rms` [m] per reading component; `covariance` of (x, y, theta,
    dot c1, dot c2) [m², rad²]; `std_*` standard uncertainties [m], [rad]; `residuals` (N, 2)
    each configuration's reading minus the fit's [m]."""

    x: float
    y: float
    theta: float
    dot_m: np.ndarray
    residual_rms: float
    covariance: np.ndarray
    std_x: float
    std_y: float
    std_theta: float
    n_configurations: int
    iterations: int
    z: float = 0.0
    z_sign: int = 1
    residuals: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    @property
    def dot_xy_in_m(self) -> tuple[float, float]:
        """x, y of the dot in m [m]."""
        return float(self.dot_m[0]), float(self.dot_m[1])

    def pose(self) -> np.ndarray:
        """`T_e_v` as a 4x4 pose [m]."""
        return se3.pose(se3.rot_z(self.theta) @ flip(self.z_sign), (self.x, self.y, self.z))


@dataclass(frozen=True)
class ToolTcfFit:
    """Axisymmetric tool TCF `T_e_tcf` = trans(x, y, z) fitted over all configurations [m];
    `T_m_D` the tablet's fitted pose (its origin's height along the joint axis set to the
    stylus plane); `covariance` of (x, y, tablet psi, tablet t1, t2) [m², rad²]; `residuals`
    (N, 2) each reading minus the fit's [m]."""

    x: float
    y: float
    T_m_D: np.ndarray
    residual_rms: float
    covariance: np.ndarray
    std_x: float
    std_y: float
    n_configurations: int
    iterations: int
    z: float = 0.0
    residuals: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def pose(self) -> np.ndarray:
        """`T_e_tcf` as a 4x4 pose [m]."""
        return se3.trans(self.x, self.y, self.z)


def plane_basis(
    T: list[np.ndarray], min_move: float, min_rotation: float
) -> tuple[np.ndarray, np.ndarray]:
    """The joint axis n and a basis B (3x2) of the plane normal to it; refuse tilted flange
    axes, too small a spread of turns about n or of flange moves in the plane."""
    zs = np.array([Ti[:3, 2] for Ti in T])
    n = zs.mean(axis=0)
    n /= np.linalg.norm(n)
    tilt = float(np.arccos(np.clip(zs @ n, -1.0, 1.0)).max())
    if tilt > MAX_TILT:
        raise CalibrationError(
            f"the flange Z axes must be parallel, but one is tilted by "
            f"{math.degrees(tilt):.4f}° from their mean (at most "
            f"{math.degrees(MAX_TILT):.4f}°)"
        )
    e = np.array([1.0, 0.0, 0.0]) - n[0] * n
    if np.linalg.norm(e) < 0.5:
        e = np.array([0.0, 1.0, 0.0]) - n[1] * n
    e /= np.linalg.norm(e)
    B = np.column_stack([e, np.cross(n, e)])
    ang = np.array([math.atan2(float(B[:, 1] @ Ti[:3, 0]), float(B[:, 0] @ Ti[:3, 0])) for Ti in T])
    span = max(abs(wrap(a - b)) for a in ang for b in ang)
    if span < min_rotation:
        raise CalibrationError(
            f"the configurations turn about the joint Z by at most "
            f"{math.degrees(span):.4f}°, less than the "
            f"{math.degrees(min_rotation):.4f}° needed (by "
            f"{math.degrees(min_rotation - span):.4f}°)"
        )
    q = np.array([B.T @ Ti[:3, 3] for Ti in T])
    move = float(max(np.linalg.norm(a - b) for a in q for b in q))
    if move < min_move:
        raise CalibrationError(
            f"the flange moves by at most {move * 1e3:.4f} mm in the plane, "
            f"less than the {min_move * 1e3:.4f} mm needed (by "
            f"{(min_move - move) * 1e3:.4f} mm)"
        )
    return n, B


def check_rank(J: np.ndarray, names: Sequence[str]) -> None:
    """Refuse rank-deficient normal equations, naming the worst determined parameter."""
    scale = np.linalg.norm(J, axis=0)
    scale[scale == 0.0] = 1.0
    _, s, Vt = np.linalg.svd(J / scale, full_matrices=False)
    rcond = float(s[-1] / s[0]) if s[0] > 0 else 0.0
    if rcond < TCF_RCOND_MIN:
        worst = names[int(np.argmax(np.abs(Vt[-1])))]
        raise CalibrationError(
            f"the configurations do not determine the TCF: normal "
            f"equations rank-deficient (reciprocal condition "
            f"{rcond:.2e} < {TCF_RCOND_MIN:.0e}), worst determined: {worst}; "
            f"add configurations with other turns and moves"
        )


def _gauss_newton(
    beta: np.ndarray,
    model: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    meas: np.ndarray,
    names: Sequence[str],
) -> tuple[np.ndarray, np.ndarray, float, int, np.ndarray]:
    """Minimise |meas - model(beta)|²; the solution, covariance, RMS residual, iterations
    and the residuals meas - model(solution)."""
    pred, J = model(beta)
    check_rank(J, names)
    it = 0
    for it in range(1, MAX_ITERATIONS + 1):  # noqa: B007 (`it` is the count returned)
        step = np.linalg.lstsq(J, meas - pred, rcond=None)[0]
        beta = beta + step
        pred, J = model(beta)
        if np.abs(step).max() < TCF_FIT_STEP_TOL:
            break
    r = meas - pred
    ssr = float(r @ r)
    dof = max(r.size - beta.size, 1)
    cov = ssr / dof * np.linalg.inv(J.T @ J)
    return beta, cov, math.sqrt(ssr / r.size), it, r


def _linear_init(M: np.ndarray, rhs: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """Solve the linear start-up system; refuse it when rank-deficient."""
    check_rank(M, names)
    return np.linalg.lstsq(M, rhs, rcond=None)[0]


class FitInputs(NamedTuple):
    """The checked inputs of a fit: N configurations, the readings (N, 2) [m], the z-sign
    flip F2, the joint axis n and its plane basis B, the flange rotations R (N, 3, 3) and
    positions p (N, 3) [m]."""

    N: int
    points: np.ndarray
    F2: np.ndarray
    n: np.ndarray
    B: np.ndarray
    R: np.ndarray
    p: np.ndarray


def fit_inputs(
    flange_poses: Sequence[np.ndarray],
    readings: Sequence[Sequence[float]],
    what: str,
    reading: str,
    z_sign: int,
    min_move: float,
    min_rotation: float,
) -> FitInputs:
    """The checked inputs of a fit (`FitInputs`); CalibrationError names what is wrong."""
    T = check_poses(flange_poses)
    N = len(T)
    if N < 3:
        raise CalibrationError(f"{what} needs at least 3 configurations, got {N}")
    points = check_points(readings, N, reading)
    flip(z_sign)  # validates z_sign
    F2 = np.diag([1.0, float(z_sign)])
    n, B = plane_basis(T, min_move, min_rotation)
    R = np.array([Ti[:3, :3] for Ti in T])
    p = np.array([Ti[:3, 3] for Ti in T])
    return FitInputs(N, points, F2, n, B, R, p)


def fit_camera_tcf(
    flange_poses: Sequence[np.ndarray],
    dots_v: Sequence[Sequence[float]],
    z: float,
    *,
    z_sign: int = 1,
    min_move: float = MIN_MOVE,
    min_rotation: float = MIN_ROTATION,
) -> CameraTcfFit:
    """Camera TCF (x, y, theta of T_e_v) and the dot's position by least squares over all
    configurations: dot_m = R_i (R_e_v v_i + p_e_v) + p_i for every i (eqs. 6-8).

    `flange_poses` `T_m_e` (>= 3, flange Z axes parallel, turns about it spanning >=
    `min_rotation` [rad], flange moves >= `min_move` [m]); `dots_v` (X, Y) [m] in v;
    `z` p_e_v's z [m]. Model per reading: v_i = F Rz(-theta) ((R_i^T (dot - p_i))_xy - p).
    """
    N, v, F2, n, B, R, p = fit_inputs(
        flange_poses, dots_v, "a camera TCF fit", "dot positions", z_sign, min_move, min_rotation
    )
    h = float(np.mean(np.einsum("ij,ij->i", R[:, :, 2], p))) + z  # dot along n (v's z = 0)
    w = v @ F2
    # linear start: B^T dot = B^T R_i[:, :2] (c w_i + s S w_i + p_xy) + B^T (R_i[:, 2] z + p_i)
    BR = np.einsum("ka,nkb->nab", B, R[:, :, :2])  # (N, 2, 2)
    M = np.zeros((2 * N, 6))
    rhs = np.zeros(2 * N)
    for i in range(N):
        M[2 * i : 2 * i + 2, 0:2] = np.eye(2)
        M[2 * i : 2 * i + 2, 2:4] = -BR[i]
        M[2 * i : 2 * i + 2, 4] = -BR[i] @ w[i]
        M[2 * i : 2 * i + 2, 5] = -BR[i] @ (_S @ w[i])
        rhs[2 * i : 2 * i + 2] = B.T @ (R[i][:, 2] * z + p[i])
    lin = _linear_init(M, rhs, ("dot c1", "dot c2", "x", "y", "cos theta", "sin theta"))
    beta0 = np.array([lin[2], lin[3], math.atan2(lin[5], lin[4]), lin[0], lin[1]])
    RtB = np.einsum("nka,kb->nab", R[:, :, :2], B)  # (R_i^T B)[:2]: (N, 2, 2)
    s0 = np.einsum("nka,nk->na", R[:, :, :2], h * n - p)  # (R_i^T (h n - p_i))_xy

    def model(beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        A = F2 @ rot2(-beta[2])
        rel = s0 + RtB @ beta[3:5] - beta[0:2]
        pred = rel @ A.T
        J = np.zeros((N, 2, 5))
        J[:, :, 0:2] = -A
        J[:, :, 2] = -(rel @ (A @ _S).T)
        J[:, :, 3:5] = np.einsum("ab,nbc->nac", A, RtB)
        return pred.ravel(), J.reshape(2 * N, 5)

    beta, cov, rms, it, res = _gauss_newton(
        beta0, model, v.ravel(), ("x", "y", "theta", "dot c1", "dot c2")
    )
    dot = h * n + B @ beta[3:5]
    sd = np.sqrt(np.diag(cov))
    return CameraTcfFit(
        float(beta[0]),
        float(beta[1]),
        wrap(float(beta[2])),
        dot,
        rms,
        cov,
        float(sd[0]),
        float(sd[1]),
        float(sd[2]),
        N,
        it,
        float(z),
        z_sign,
        res.reshape(N, 2),
    )


def fit_tool_tcf(
    flange_poses: Sequence[np.ndarray],
    stylus_D: Sequence[Sequence[float]],
    z: float = 0.0,
    *,
    z_sign: int = 1,
    min_move: float = MIN_MOVE,
    min_rotation: float = MIN_ROTATION,
) -> ToolTcfFit:
    """Axisymmetric tool TCF (x, y; parallel to e) and the tablet's in-plane pose by least
    squares over all configurations (eqs. 12-19 for every configuration).

    Model per reading: r_i = F Rz(-psi) (B^T (R_i p + p_i) - t), with (t, psi) the tablet
    in the plane normal to the joint axis; arguments as for `fit_camera_tcf`.
    """
    N, r, F2, n, B, R, p = fit_inputs(
        flange_poses, stylus_D, "a tool TCF fit", "stylus readings", z_sign, min_move, min_rotation
    )
    w = r @ F2
    BR = np.einsum("ka,nkb->nab", B, R[:, :, :2])  # B^T R_i[:, :2]
    q0 = np.einsum("ka,nk->na", B, R[:, :, 2] * z + p)  # B^T (R_i[:, 2] z + p_i)
    # linear start: BR_i p_xy - t - c w_i - s S w_i = -q0_i
    M = np.zeros((2 * N, 6))
    for i in range(N):
        M[2 * i : 2 * i + 2, 0:2] = BR[i]
        M[2 * i : 2 * i + 2, 2:4] = -np.eye(2)
        M[2 * i : 2 * i + 2, 4] = -w[i]
        M[2 * i : 2 * i + 2, 5] = -_S @ w[i]
    lin = _linear_init(M, -q0.ravel(), ("x", "y", "tablet t1", "tablet t2", "cos psi", "sin psi"))
    beta0 = np.array([lin[0], lin[1], math.atan2(lin[5], lin[4]), lin[2], lin[3]])

    def model(beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        A = F2 @ rot2(-beta[2])
        rel = q0 + BR @ beta[0:2] - beta[3:5]
        pred = rel @ A.T
        J = np.zeros((N, 2, 5))
        J[:, :, 0:2] = np.einsum("ab,nbc->nac", A, BR)
        J[:, :, 2] = -(rel @ (A @ _S).T)
        J[:, :, 3:5] = -A
        return pred.ravel(), J.reshape(2 * N, 5)

    beta, cov, rms, it, res = _gauss_newton(
        beta0, model, r.ravel(), ("x", "y", "tablet psi", "tablet t1", "tablet t2")
    )
    axes = B @ rot2(beta[2])
    xD, yD = axes[:, 0], axes[:, 1] * z_sign
    height = float(np.mean(np.einsum("nk,k->n", R[:, :, 2] * z + p, n)))
    T_m_D = se3.pose(np.column_stack([xD, yD, np.cross(xD, yD)]), B @ beta[3:5] + height * n)
    sd = np.sqrt(np.diag(cov))
    return ToolTcfFit(
        float(beta[0]),
        float(beta[1]),
        T_m_D,
        rms,
        cov,
        float(sd[0]),
        float(sd[1]),
        N,
        it,
        float(z),
        res.reshape(N, 2),
    )

"""The camera's TCF as a whole pose, from a dot, or a small dot pattern, seen in tilted
views (a six-axis arm).

The paper's camera TCF (eqs. 5-11, `robline.calibration.tcf.lsq`) is x, y and the yaw
theta of a camera whose view is parallel to the flange's Z: a SCARA turns only about the
vertical, so that is all it can observe. An arm that tilts the camera sees its optical
axis's own tilt too. Model (frames as the paper's: m the robot base, e the flange, v the
camera's vision frame, origin on the object plane, Z along the view): view k has the
reported flange T_m_e,k = (R_k, p_k), the camera T_e_v = (R, t), a pattern of dots at
T_m_p = (Rp, d) whose dot j lies at P_j in it (one dot: P = 0); the camera is
orthographic, so it reads each dot's position across its view,

    (X_kj, Y_kj) = [R^T (R_k^T (d + Rp P_j - p_k) - t)]_xy,                         (P1)

and nothing of where a dot lies along the view. Unknowns: R (three angles, as
exp([w]) R0), t's two components across the view (t = t0 + R (a, b, 0)), the pattern's
origin d (3) and, with two dots or more, its rotation Rp (3): 8 or 11, two equations per
dot and view. t's component along the view is not in (P1) (moving the camera along its
own axis moves no reading): it is the focus's (`tcf_z`, or the blur of these very views
against their depth), given here as `t0`'s. Which views see what: turns about the view
axis with the dot off the image centre give x, y and theta (the paper's; with one dot,
theta only through the offsets, a few mm: the robot's repeatability over that lever); a
pattern's dots in one image give the image's turn directly, to the dots' centroid noise
over their spacing; views tilted about two horizontal axes give the tilts (a tilt tau of
the optical axis moves the reading of a dot at depth h along the view by h tau); without
tilted views the tilts are not determined and the fit refuses (`check_rank`).

The fit is Gauss-Newton on (P1) over every view, started from the database's camera and
pattern, with the exact Jacobian (the rotations re-centred at each step), and standard
uncertainties from the Jacobian and the residual variance. Given the readings' noise
(`ReadingNoise`), it is generalised least squares: each view's readings weighted by their
covariance, the robot's shift and turn shared by its dots (a turn moves each dot by its
lever from the flange) and each dot's own centroid noise. A dot a view did not read (NaN:
out of view) is left out. Units [m], [rad].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robline.calibration.tcf.lsq import check_rank
from robline.errors import CalibrationError
from robline.tolerances import TCF_FIT_STEP_TOL

MAX_ITERATIONS = 30
NAMES = (
    "tilt about X",
    "tilt about Y",
    "theta",
    "x",
    "y",
    "pattern roll",
    "pattern pitch",
    "pattern yaw",
    "dot x",
    "dot y",
    "dot z",
)


@dataclass(frozen=True)
class CameraPoseFit:
    """The camera TCF as a pose: `T_e_v` (4x4) [m], the (first) dot `dot_m` in m [m] and the
    pattern's pose `T_m_pattern`, the RMS residual per reading component [m], the
    `covariance` of the fitted unknowns (w_x, w_y, w_z, a, b, [the pattern's rotation,] d)
    [rad², m²] (w a rotation of the fitted camera in the flange frame e, a, b the origin's
    shift across the view), standard uncertainties: `std_xy` (x, y of the origin in e) [m],
    `std_theta` (about the view axis) [rad], `std_tilt` (the view axis's direction, its
    larger axis) [rad]; `n` views, `iterations` run."""

    T_e_v: np.ndarray
    T_m_pattern: np.ndarray
    residual_rms: float
    covariance: np.ndarray
    std_xy: tuple[float, float]
    std_theta: float
    std_tilt: float
    n: int
    iterations: int

    @property
    def dot_m(self) -> np.ndarray:
        """The (first) dot, the pattern's origin, in m [m]."""
        return self.T_m_pattern[:3, 3].copy()


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]x for the last axis of `v` (..., 3) -> (..., 3, 3)."""
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return S


def _residuals_and_jacobian(
    R: np.ndarray,
    ab: np.ndarray,
    Rp: np.ndarray,
    d: np.ndarray,
    t0: np.ndarray,
    R_k: np.ndarray,
    p_k: np.ndarray,
    P: np.ndarray,
    seen: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(P1)'s predicted minus seen readings, (N * M * 2,) [m], at the camera rotation `R`,
    the origin's shift `ab` across the view, and the pattern (rotation `Rp`, origin `d` in
    m, its M dots at `P` (M, 3) in its own frame), and their Jacobian in rotations
    exp([delta]) R (delta in e), `ab`, exp([delta_p]) Rp (in m) and `d`. With t = t0 + R (a,
    b, 0), (P1) of dot j is R^T (u_kj - t0) - (a, b), u_kj = R_k^T (d + Rp P_j - p_k):
    d/d delta = R^T [u_kj - t0]x, d/d(a, b) = -I, d/d delta_p = -R^T R_k^T [Rp P_j]x,
    d/dd = R^T R_k^T."""
    n, m = len(p_k), len(P)
    q = P @ Rp.T  # (M, 3): Rp P_j in m
    pts = d[None, None, :] + q[None, :, :] - p_k[:, None, :]  # (N, M, 3)
    u = np.einsum("kji,kmj->kmi", R_k, pts) - t0  # R_k^T (...) - t0, in e
    pred = u @ R  # rows R^T u
    r = (pred[..., :2] - ab[None, None, :] - seen).reshape(-1)

    A = np.einsum("ji,kjl->kil", R, R_k.transpose(0, 2, 1))  # R^T R_k^T, (N, 3, 3)
    J = np.zeros((n, m, 2, 11))
    J[..., :3] = np.einsum("ji,kmjl->kmil", R, _skew(u))[..., :2, :]
    J[..., 0, 3] = -1.0
    J[..., 1, 4] = -1.0
    J[..., 5:8] = -np.einsum("kij,mjl->kmil", A, _skew(q))[..., :2, :]
    J[..., 8:] = np.broadcast_to(A[:, None, :2, :], (n, m, 2, 3))
    return r, J.reshape(n * m * 2, 11)


@dataclass(frozen=True)
class ReadingNoise:
    """What a view's readings are uncertain by, for the fit's weights: the robot's
    repeatability as a standard deviation of the flange's position per axis `position` [m]
    and of its orientation per axis `rotation` [rad] (both in the base axes, a view's error
    shared by its dots), and each dot's own centroid noise per axis `own` [m]."""

    position: float
    own: float
    rotation: float = 0.0

    def __post_init__(self) -> None:
        if not self.own > 0.0 or self.position < 0.0 or self.rotation < 0.0:
            raise CalibrationError(
                "camera pose: a dot's own noise must be positive and the robot's not negative"
            )


def _whitening(
    noise: ReadingNoise, R: np.ndarray, R_k: np.ndarray, pts: np.ndarray, present: np.ndarray
) -> np.ndarray:
    """W_k (N, 2M, 2M) with W_k^T W_k = Sigma_k^-1 over the readings of the dots `present`
    in view k ((N, M) bool; zero rows and columns for the others), scaled so that a dot's
    own error keeps its unit. Sigma_k = own^2 I + J_k diag(sp^2 I3, sr^2 I3) J_k^T, J_k the
    readings' derivative in the flange's error: a shift dp of the flange moves every dot
    by -R^T R_k^T dp, a turn exp([w]) R_k about its origin by R^T R_k^T [x_kj]x w, x_kj =
    d + Rp P_j - p_k the dot from the flange (`pts`, (N, M, 3) in m)."""
    n, m = pts.shape[:2]
    A = np.einsum("ji,kjl->kil", R, R_k.transpose(0, 2, 1))[:, :2, :]  # (R^T R_k^T)_xy
    J4 = np.zeros((n, m, 2, 6))
    J4[..., :3] = -A[:, None]
    J4[..., 3:] = np.einsum("kil,kmlj->kmij", A, _skew(pts))
    J = J4.reshape(n, 2 * m, 6)
    D = np.array([noise.position**2] * 3 + [noise.rotation**2] * 3)
    W = np.zeros((n, 2 * m, 2 * m))
    for k in range(n):
        i = np.flatnonzero(np.repeat(present[k], 2))
        S = (J[k, i] * D) @ J[k, i].T + noise.own**2 * np.eye(len(i))
        W[k][np.ix_(i, i)] = np.linalg.cholesky(np.linalg.inv(S)).T * noise.own
    return W


def fit_camera_pose(
    T_m_e: Sequence[np.ndarray],
    dots_v: Sequence[Sequence[tuple[float, float]]] | np.ndarray,
    T_e_v0: np.ndarray,
    T_m_p0: np.ndarray,
    pattern: np.ndarray | None = None,
    noise: ReadingNoise | None = None,
) -> CameraPoseFit:
    """Fit (P1) to the reported flange poses `T_m_e` (4x4, m) and each view's readings
    `dots_v` ((X, Y) in v [m] of each dot of the pattern, in the pattern's order; NaN for a
    dot the view did not see) from the
    camera `T_e_v0` and the pattern's pose `T_m_p0` (4x4, m) [m] (the database's;
    `T_e_v0`'s origin along its view is kept). `pattern` (M, 3): the dots in the pattern's
    frame [m] (None: one dot at its origin; the pattern's rotation is then not fitted).
    `noise`: the robot's repeatability (a view's error, shared by its dots) and each dot's
    own: the readings are then weighted by their covariance per view (generalised least
    squares), so that the dots' differences, which the robot's shift leaves alone, count as
    much as they know (None: equal weights).
    CalibrationError if the views do not determine every unknown (named) or the fit does
    not converge."""
    P = np.zeros((1, 3)) if pattern is None else np.asarray(pattern, dtype=float).reshape(-1, 3)
    n, m = len(T_m_e), len(P)
    seen = np.asarray(dots_v, dtype=float)
    if n != len(dots_v) or seen.size != 2 * n * m or n < 4:
        raise CalibrationError(
            f"camera pose: {n} views, {len(dots_v)} sets of readings of {m} dot(s); the fit "
            "needs a reading (or NaN) of every dot in every view, and at least 4 views"
        )
    seen = seen.reshape(n, m, 2)
    present = np.isfinite(seen).all(axis=2)
    if not present.any(axis=1).all():
        k = int(np.flatnonzero(~present.any(axis=1))[0])
        raise CalibrationError(f"camera pose: view {k + 1} has no reading of any dot")
    seen = np.where(present[..., None], seen, 0.0)
    rows = np.repeat(present, 2, axis=1).reshape(-1)  # the readings there are
    R_k = np.array([np.asarray(T)[:3, :3] for T in T_m_e])
    p_k = np.array([np.asarray(T)[:3, 3] for T in T_m_e])
    R, t0 = np.asarray(T_e_v0)[:3, :3].copy(), np.asarray(T_e_v0)[:3, 3]
    Rp, d = np.asarray(T_m_p0)[:3, :3].copy(), np.asarray(T_m_p0)[:3, 3].copy()
    ab = np.zeros(2)
    keep = list(range(5)) + ([5, 6, 7] if m > 1 else []) + [8, 9, 10]
    names = [NAMES[i] for i in keep]
    W = None
    if noise is not None:  # the weights from the database's camera and pattern
        pts0 = d[None, None, :] + (P @ Rp.T)[None, :, :] - p_k[:, None, :]
        W = _whitening(noise, R, R_k, pts0, present)

    def residuals_and_jacobian() -> tuple[np.ndarray, np.ndarray]:
        r, J = _residuals_and_jacobian(R, ab, Rp, d, t0, R_k, p_k, P, seen)
        if W is not None:
            r = np.einsum("kij,kj->ki", W, r.reshape(n, 2 * m)).reshape(-1)
            J = np.einsum("kij,kjl->kil", W, J.reshape(n, 2 * m, 11)).reshape(-1, 11)
        return r[rows], J[rows]

    r, J = residuals_and_jacobian()
    check_rank(J[:, keep], names)
    its = 0
    while True:
        its += 1
        step = np.zeros(11)
        step[keep] = np.linalg.lstsq(J[:, keep], -r, rcond=None)[0]
        R = pin.exp3(step[:3]) @ R
        Rp = pin.exp3(step[5:8]) @ Rp
        ab, d = ab + step[3:5], d + step[8:]
        r, J = residuals_and_jacobian()
        if float(np.max(np.abs(step))) < TCF_FIT_STEP_TOL:
            break
        if its >= MAX_ITERATIONS:
            raise CalibrationError(
                f"camera pose: the fit did not converge in {MAX_ITERATIONS} iterations; the "
                "views may be too few or the readings of other dots"
            )
    Jk = J[:, keep]
    dof = max(1, len(r) - len(keep))
    cov = float(r @ r) / dof * np.linalg.inv(Jk.T @ Jk)
    if W is not None:  # the residual in metres, not whitened
        r = _residuals_and_jacobian(R, ab, Rp, d, t0, R_k, p_k, P, seen)[0][rows]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t0 + R @ np.array([ab[0], ab[1], 0.0])
    A = R[:2, :2]  # the origin's x, y in e move by R (da, db, 0)
    cov_xy = A @ cov[3:5, 3:5] @ A.T
    cov_w = cov[:3, :3]  # the rotation's, in e: about the view axis R's Z, the tilts across
    tilts = [float(R[:, i] @ cov_w @ R[:, i]) for i in (0, 1)]
    T_m_p = np.eye(4)
    T_m_p[:3, :3], T_m_p[:3, 3] = Rp, d
    return CameraPoseFit(
        T_e_v=T,
        T_m_pattern=T_m_p,
        residual_rms=math.sqrt(float(r @ r) / len(r)),
        covariance=cov,
        std_xy=(math.sqrt(max(0.0, cov_xy[0, 0])), math.sqrt(max(0.0, cov_xy[1, 1]))),
        std_theta=math.sqrt(max(0.0, float(R[:, 2] @ cov_w @ R[:, 2]))),
        std_tilt=math.sqrt(max(0.0, *tilts)),
        n=n,
        iterations=its,
    )


__all__ = ["CameraPoseFit", "ReadingNoise", "fit_camera_pose"]

"""Rigid-body correction of a part's reference frame F (Red & Wang 1997, eqs. 24-41, DESIGN §4.4).

Pure functions (numpy only). A sensor reports the positional deviation Δ_i = p_Mi_Mi' of
measurement feature i in M_i's axes (camera Δx, Δy; touch-off Δz); orientation a sensor
reports directly is never used (rθ error). With T_F_Mi = (R_i, p_i) and T_F_F' = (R, t):

    Δ_i = R_iᵀ (R p_i + t - p_i)                 exact (eq. 29)
    Δ_i ≈ R_iᵀ (δ × p_i + d)                     linear, R ≈ I + [δ]× (eqs. 32, 35)

The printed eqs. 36-37 write r_ij for the entries of (R_F^Mi)⁻¹ = R_iᵀ, not of eq. 33's
R_i: with eq. 33's entries the δ_x coefficient of Δx_i is r_31 p_y - r_21 p_z and
Δx_i = Σ_j r_ji d_j; eq. 38a's "-p_ν δ_z + d_ν" is -p_y δ_z + d_x. Each component
(a = R_i[:, c], the c axis of M_i in F) gives one row: Δ_ic = a·(δ × p_i + d) =
(p_i × a)·δ + a·d. The linear least-squares solve (the paper's, over ≥ 6 components, or
3 in 2-D) is the first Gauss-Newton step from R = I; Gauss-Newton on the exact model,
R ← exp([φ]×) R, t ← t + τ, row Jacobian ((R p_i) × a, a), goes on to the exact rigid
transform (started from weighted Kabsch when every feature has all three components).
Result: T_F_F', so the database update is T_m_F' = T_m_F @ T_F_F'. Units [m], [rad].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from robline.errors import CalibrationError
from robline.geometry import se3
from robline.tolerances import RIGID_FIT_STEP_TOL, RIGID_PLANAR_TOL, RIGID_RCOND_MIN

#: measurement noise assumed where a component gives none: the paper's camera / touch-off [m]
SIGMA_DEFAULT = 0.005e-3
#: a feature disagreeing with the others' rigid motion by more than K_SIGMA sigma is refused
K_SIGMA = 5.0
#: largest rotation of F' from F accepted [rad] (the exact solve is checked to 10°)
MAX_ROTATION = math.radians(15.0)
MAX_ITERATIONS = 25
COLS_3D = (0, 1, 2, 3, 4, 5)  # (δx, δy, δz, dx, dy, dz)
COLS_2D = (2, 3, 4)  # (δz, dx, dy)
_AXES = "XYZ"


@dataclass(frozen=True)
class RigidMeasurement:
    """Feature `name` at ideal pose `T_F_M` (4x4, from the database) [m]; `delta` its measured
    deviation (Δx, Δy, Δz) in M's axes [m], only components with `mask` True used; `sigma`
    their standard deviation [m] (scalar or per component; None: the solver's default)."""

    name: str
    T_F_M: np.ndarray
    delta: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mask: tuple[bool, bool, bool] = (True, True, True)
    sigma: float | Sequence[float] | None = None

    @classmethod
    def of(
        cls,
        name: str,
        T_F_M: np.ndarray,
        dx: float | None = None,
        dy: float | None = None,
        dz: float | None = None,
        sigma: float | Sequence[float] | None = None,
    ) -> RigidMeasurement:
        """From the components measured (None: not measured) [m]."""
        d = (dx, dy, dz)
        return cls(
            name,
            np.asarray(T_F_M, float),
            np.array([0.0 if v is None else v for v in d]),
            (dx is not None, dy is not None, dz is not None),
            sigma,
        )


@dataclass(frozen=True)
class Observability:
    """What a measurement set determines: `rank` of the design of the `n_params` unknowns,
    its `singular_values` (rotations scaled by `length_scale` [m], the features' spread),
    and the motions of F it leaves `undetermined`, named in F's axes."""

    rank: int
    n_params: int
    singular_values: np.ndarray
    length_scale: float
    undetermined: tuple[str, ...]

    @property
    def determined(self) -> bool:
        return self.rank == self.n_params


@dataclass(frozen=True)
class RigidFit:
    """The correction `T_F_Fp` = T_F_F' (exact, iterated) and `T_F_Fp_linear` (the paper's
    linear δ [rad], d [m] with R = exp([δ]×)); `angle` of T_F_F' [rad]; `residuals` per
    feature (measured - fitted, NaN where not measured) [m] and their `residual_rms` [m];
    `covariance` of the fitted parameters `params` [rad², m²] from the sigmas;
    `outlier_sigmas` per feature: its disagreement with the others' rigid motion [sigma];
    `redundancy`: components beyond the unknowns; `components` used ("p1.x", ...)."""

    T_F_Fp: np.ndarray
    T_F_Fp_linear: np.ndarray
    delta: np.ndarray
    d: np.ndarray
    angle: float
    residuals: dict[str, np.ndarray]
    residual_rms: float
    observability: Observability
    covariance: np.ndarray
    params: tuple[str, ...]
    outlier_sigmas: dict[str, float]
    redundancy: int
    components: tuple[str, ...]
    iterations: int
    method: str


@dataclass(frozen=True)
class _Rows:
    """One row per measured component: axis a (F), feature origin p [m], value y, sigma [m]."""

    a: np.ndarray
    p: np.ndarray
    y: np.ndarray
    s: np.ndarray
    feat: np.ndarray
    names: tuple[str, ...]
    labels: tuple[str, ...]

    def subset(self, keep: np.ndarray) -> _Rows:
        return _Rows(
            self.a[keep],
            self.p[keep],
            self.y[keep],
            self.s[keep],
            self.feat[keep],
            self.names,
            tuple(label for label, k in zip(self.labels, keep) if k),
        )


def _rows(measurements: Sequence[RigidMeasurement], sigma: float) -> _Rows:
    """Check the measurements and stack their measured components."""
    a, p, y, s, feat, labels, names = [], [], [], [], [], [], []
    for i, m in enumerate(measurements):
        T, delta = np.asarray(m.T_F_M, dtype=float), np.asarray(m.delta, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)) or not se3.is_rotation(T[:3, :3]):
            raise CalibrationError(
                f"feature {m.name!r}: T_F_M must be a finite 4x4 pose with a proper rotation"
            )
        if m.name in names or not any(m.mask):
            why = (
                "is measured twice: merge its components"
                if m.name in names
                else "has no measured component"
            )
            raise CalibrationError(f"feature {m.name!r} {why}")
        names.append(m.name)
        sig = np.broadcast_to(np.asarray(sigma if m.sigma is None else m.sigma, float), (3,))
        for c in (c for c in range(3) if m.mask[c]):
            if not (np.isfinite(delta[c]) and np.isfinite(sig[c]) and sig[c] > 0):
                raise CalibrationError(
                    f"feature {m.name!r}: Δ{'xyz'[c]} must be finite with "
                    f"a sigma > 0, got {delta[c]!r}, sigma {sig[c]!r} m"
                )
            a.append(T[:3, c])
            p.append(T[:3, 3])
            y.append(delta[c])
            s.append(sig[c])
            feat.append(i)
            labels.append(f"{m.name}.{'xyz'[c]}")
    if not a:
        raise CalibrationError("no feature measured")
    return _Rows(
        np.array(a),
        np.array(p),
        np.array(y),
        np.array(s),
        np.array(feat),
        tuple(names),
        tuple(labels),
    )


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rotation matrix exp([w]×) of a rotation vector w [rad] (Rodrigues)."""
    th = float(np.linalg.norm(w))
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + math.sin(th) / th * K + (1.0 - math.cos(th)) / th**2 * K @ K


def rotation_angle(R: np.ndarray) -> float:
    """Angle of a rotation matrix [rad]."""
    return math.acos(max(-1.0, min(1.0, (float(np.trace(R)) - 1.0) / 2.0)))


def _jacobian(r: _Rows, cols: Sequence[int], R: np.ndarray) -> np.ndarray:
    """Rows ((R p) × a, a) restricted to `cols`, each divided by its sigma."""
    return np.hstack([np.cross(r.p @ R.T, r.a), r.a])[:, list(cols)] / r.s[:, None]


def _residual(r: _Rows, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Measured - modelled components [m] (eq. 29)."""
    return r.y - np.einsum("ij,ij->i", r.a, r.p @ R.T + t - r.p)


def _direction(v: np.ndarray) -> str:
    v = v * np.sign(v[np.argmax(np.abs(v))])
    k = int(np.argmax(np.abs(v)))
    return _AXES[k] if abs(v[k]) > 1 - 1e-6 else "(" + ", ".join(f"{x:.3f}" for x in v) + ")"


def _axis_basis(U: np.ndarray) -> list[np.ndarray]:
    """An orthonormal basis of span(U) (3 x k), F's axes first where they lie in it."""
    out = [e for e in np.eye(3) if np.linalg.norm(U.T @ e) > 1 - 1e-6]
    for u in U.T:
        v = u - sum(((u @ b) * b for b in out), np.zeros(3))
        if len(out) < U.shape[1] and np.linalg.norm(v) > 1e-6:
            out.append(v / np.linalg.norm(v))
    return out


def _name_null(N: np.ndarray, L: float) -> list[str]:
    """Name the motions (6 x k null vectors, rotations scaled by L) in F's axes."""
    names: list[str] = []
    U, sv, Vt = np.linalg.svd(N[:3], full_matrices=True)
    kr = int(np.sum(sv > 1e-6))
    for w in _axis_basis(U[:, :kr]):
        v = N @ (np.linalg.pinv(N[:3]) @ w)
        dl = w * L  # the null vectors are of (L δ, d)
        c = np.cross(dl, v[3:]) / (dl @ dl)  # a point on the axis, d = c × δ
        at = (
            ""
            if np.linalg.norm(c) < 1e-9
            else " through (" + ", ".join(f"{round(x * 1e3, 1) + 0.0:.1f}" for x in c) + ") mm"
        )
        names.append(f"rotation about {_direction(w)}{at}")
    if kr < N.shape[1]:
        Ut, st, _ = np.linalg.svd(N[3:] @ Vt[kr:].T, full_matrices=False)
        names += [f"translation along {_direction(w)}" for w in _axis_basis(Ut[:, st > 1e-6])]
    return names


def _observe(r: _Rows, cols: Sequence[int]) -> Observability:
    c = r.p[np.unique(r.feat, return_index=True)[1]]
    L = float(np.sqrt(np.mean(np.sum((c - c.mean(axis=0)) ** 2, axis=1)))) or 1.0
    scale = np.array([L, L, L, 1.0, 1.0, 1.0])[list(cols)]
    A = np.hstack([np.cross(r.p, r.a), r.a])[:, list(cols)] * scale
    _, s, Vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(s > RIGID_RCOND_MIN * s[0])) if s[0] > 0 else 0
    N = np.zeros((6, len(cols) - rank))
    N[list(cols)] = Vt[rank:].T
    return Observability(rank, len(cols), s, L, tuple(_name_null(N, L)) if rank < len(cols) else ())


def observability(measurements: Sequence[RigidMeasurement], planar: bool = False) -> Observability:
    """What a (planned) measurement set determines of (δ, d) (3-D) or (δz, dx, dy) (`planar`);
    only the poses and masks are used, so it may be checked before measuring."""
    return _observe(_rows(measurements, SIGMA_DEFAULT), COLS_2D if planar else COLS_3D)


def _kabsch(r: _Rows) -> tuple[np.ndarray, np.ndarray] | None:
    """Weighted Kabsch (no reflection, no scale) if every feature has x, y, z with one sigma."""
    Pl: list[np.ndarray] = []
    Ql: list[np.ndarray] = []
    wl: list[float] = []
    for i in sorted(set(r.feat.tolist())):
        k = r.feat == i
        if k.sum() != 3 or np.ptp(r.s[k]) > 0:
            return None
        Pl.append(r.p[k][0])
        Ql.append(r.p[k][0] + r.a[k].T @ r.y[k])
        wl.append(r.s[k][0] ** -2)
    P, Q, w = np.array(Pl), np.array(Ql), np.array(wl) / np.sum(wl)
    pc, qc = w @ P, w @ Q
    U, _, Vt = np.linalg.svd(((P - pc) * w[:, None]).T @ (Q - qc))
    R = Vt.T @ np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))]) @ U.T
    return R, qc - R @ pc


def _outlier_stats(
    J: np.ndarray, e: np.ndarray, feat: np.ndarray, n_feat: int
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Per feature i, with Q = I - H the residual projector of the weighted Jacobian J: the
    drop of the weighted residual sum when i is left out, e_iᵀ Q_ii⁺ e_i, the number of its
    checkable directions (rank of Q_ii) and its deviation from the others' fit, Q_ii⁺ e_i."""
    Q = np.eye(len(e)) - J @ np.linalg.pinv(J)
    drop, rank, dev = np.zeros(n_feat), np.zeros(n_feat, int), []
    for i in range(n_feat):
        k = feat == i
        lam, V = np.linalg.eigh(Q[np.ix_(k, k)])
        keep = lam > 1e-8
        b = V[:, keep] @ ((V[:, keep].T @ e[k]) / lam[keep])
        drop[i], rank[i] = max(float(e[k] @ b), 0.0), int(keep.sum())
        dev.append(b)
    return drop, rank, dev


def _solve(
    r: _Rows,
    cols: Sequence[int],
    k_sigma: float,
    max_rotation: float,
    check_outliers: bool,
    hint: str = "",
) -> RigidFit:
    """Observability, linear solve, Gauss-Newton to the exact transform, range and outliers."""
    obs = _observe(r, cols)
    if not obs.determined:
        raise CalibrationError(
            f"the measurements ({', '.join(r.labels)}) do not determine "
            f"{', '.join(obs.undetermined)} of F (rank {obs.rank} of {obs.n_params}): measure "
            f"components that these motions change{hint}"
        )
    x = np.zeros(6)  # the paper's linear solve (eqs. 35-36 / 37) = GN's first step from I
    x[list(cols)] = np.linalg.lstsq(_jacobian(r, cols, np.eye(3)), r.y / r.s, rcond=None)[0]
    delta, d = x[:3], x[3:]
    T_lin = se3.pose(exp_so3(delta), d)
    start = _kabsch(r) if len(cols) == 6 else None
    method = "kabsch + gauss-newton" if start else "linear + gauss-newton"
    R, t = start or (T_lin[:3, :3], d.copy())
    L = obs.length_scale
    for it in range(1, MAX_ITERATIONS + 1):  # noqa: B007 (`it` is the count returned)
        step = np.zeros(6)
        step[list(cols)] = np.linalg.lstsq(
            _jacobian(r, cols, R), _residual(r, R, t) / r.s, rcond=None
        )[0]
        R, t = exp_so3(step[:3]) @ R, t + step[3:]
        if max(np.linalg.norm(step[:3]) * L, np.linalg.norm(step[3:])) < RIGID_FIT_STEP_TOL:
            break
    else:
        raise CalibrationError(
            f"the rigid-body fit did not converge in {MAX_ITERATIONS} "
            f"iterations: the deviation is beyond the range of the method "
            f"or the measurements are not of one rigid part"
        )
    angle = rotation_angle(R)
    if angle > max_rotation:
        raise CalibrationError(
            f"the measured deviation rotates F by {math.degrees(angle):.2f}°, "
            f"more than the {math.degrees(max_rotation):.1f}° this correction "
            f"holds: check the features' assignment or re-teach F"
        )
    res = _residual(r, R, t)
    J = _jacobian(r, cols, R)
    drop, rank, dev = _outlier_stats(J, res / r.s, r.feat, len(r.names))
    redundancy = len(res) - len(cols)
    if check_outliers and redundancy > 0:
        _diagnose(r, res / r.s, drop, rank, dev, redundancy, k_sigma)
    resid = {n: np.full(3, np.nan) for n in r.names}
    for lab, f, v in zip(r.labels, r.feat, res):
        resid[r.names[f]]["xyz".index(lab[-1])] = v
    params = tuple(
        ("rotation about " if c < 3 else "translation along ") + _AXES[c % 3] for c in cols
    )
    return RigidFit(
        se3.pose(R, t),
        T_lin,
        delta,
        d,
        angle,
        resid,
        float(np.sqrt(np.mean(res**2))),
        obs,
        np.linalg.inv(J.T @ J),
        params,
        dict(zip(r.names, np.sqrt(drop).tolist())),
        redundancy,
        r.labels,
        it,
        method,
    )


def _diagnose(
    r: _Rows,
    e: np.ndarray,
    drop: np.ndarray,
    rank: np.ndarray,
    dev: list[np.ndarray],
    redundancy: int,
    k_sigma: float,
) -> None:
    """Refuse components that disagree with a rigid motion: features whose removal drops the
    weighted residual sum by more than k_sigma²; one is named when leaving it alone out makes
    the others agree (their sum within their redundancy + k_sigma²)."""
    bad = [int(i) for i in np.argsort(-drop) if drop[i] > k_sigma**2]
    if not bad:
        return
    ssr = float(e @ e)
    explains = [i for i in bad if ssr - drop[i] <= redundancy - rank[i] + k_sigma**2]
    worst = (explains or bad)[0]
    k = r.feat == worst
    b = dev[worst] * r.s[k]  # measured - predicted by the others [m]
    comps = ", ".join(f"Δ{lab[-1]} {v * 1e3:+.4f}" for lab, v in zip(np.array(r.labels)[k], b))
    size = (
        f" by {np.linalg.norm(b) * 1e3:.4f} mm ({comps} mm, measured - predicted by the "
        f"others; {math.sqrt(drop[worst]):.1f} sigma > {k_sigma:g})"
    )
    if len(explains) == 1:
        raise CalibrationError(
            f"feature {r.names[worst]!r} disagrees with the rigid motion of the "
            f"others{size}: an outlier or a part that is not rigid; "
            f"correction refused"
        )
    names = ", ".join(r.names[i] for i in explains)
    raise CalibrationError(
        f"the measurements disagree with a rigid motion (worst {r.names[worst]!r}{size}) "
        + (
            f"and leaving out any one of {names} explains it: the set cannot tell which is "
            f"wrong; measure another feature"
            if explains
            else "at more than one feature: the "
            "part may not be rigid or several measurements are wrong; correction refused"
        )
    )


def solve_rigid_3d(
    measurements: Sequence[RigidMeasurement],
    *,
    sigma: float = SIGMA_DEFAULT,
    k_sigma: float = K_SIGMA,
    max_rotation: float = MAX_ROTATION,
    check_outliers: bool = True,
) -> RigidFit:
    """T_F_F' from ≥ 6 independent components at ≥ 3 features (eqs. 24-36), iterated to the
    exact rigid transform; `sigma` [m] for components without one; refuses (CalibrationError)
    an undetermined set (naming the motions), an outlier (naming the feature and by how
    much), a rotation beyond `max_rotation` [rad] or no convergence."""
    return _solve(
        _rows(measurements, sigma),
        COLS_3D,
        k_sigma,
        max_rotation,
        check_outliers,
        " (e.g. touch-off Δz at three features not on a line for translation along Z "
        "and rotations about X and Y)",
    )


def solve_rigid_2d(
    measurements: Sequence[RigidMeasurement],
    *,
    use_all: bool = True,
    sigma: float = SIGMA_DEFAULT,
    k_sigma: float = K_SIGMA,
    max_rotation: float = MAX_ROTATION,
    check_outliers: bool = True,
) -> RigidFit:
    """Planar T_F_F' = (Rz(θ), (tx, ty, 0)) from Δx, Δy at ≥ 2 features whose Z is along F's Z
    (eqs. 37-41), iterated to the exact planar transform. All given components are used in
    least squares; with `use_all` False and two features with all four, the paper's three:
    Δx1, Δy1 and whichever of Δx2, Δy2 is better conditioned (Δy2 when the features lie on a
    line parallel to F's X, eqs. 40-41; Δx2 when parallel to Y, eqs. 38-39)."""
    for m in measurements:
        T = np.asarray(m.T_F_M, dtype=float)
        if T.shape == (4, 4) and math.hypot(T[0, 2], T[1, 2]) > RIGID_PLANAR_TOL:
            raise CalibrationError(
                f"feature {m.name!r}: its Z is tilted from F's Z; a 2-D "
                f"correction needs features in F's plane (use solve_rigid_3d)"
            )
        if m.mask[2]:
            raise CalibrationError(
                f"feature {m.name!r}: a 2-D correction uses Δx, Δy only; "
                f"leave Δz out or use solve_rigid_3d"
            )
    r = _rows(measurements, sigma)
    if not use_all and len(r.names) == 2 and len(r.y) == 4:
        J = _jacobian(r, COLS_2D, np.eye(3))
        det = [abs(np.linalg.det(J[[0, 1, j]])) for j in (2, 3)]
        r = r.subset(np.array([True, True, det[0] >= det[1], det[0] < det[1]]))
    hint = (
        " (two features on a line parallel to F's X need Δy at the second, on a line "
        "parallel to F's Y Δx: eqs. 39, 41)"
    )
    return _solve(r, COLS_2D, k_sigma, max_rotation, check_outliers, hint)

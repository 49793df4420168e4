"""Fitting a local error map to camera readings and choosing its model by the data (the
equations are in `robline.compensation.model`).

Fit: eq. (3) is linear in c_x, c_y, eps and, to first order, in c_theta; the linear solve
starts a Gauss-Newton iteration on the exact (3) (the step is below 1e-15 after two or
three), so a field the model can represent is recovered exactly from exact readings.

Candidates (`CANDIDATES`; parameters with `lever` on, which adds eps (2) and drops the
constant of dtheta (1)): in x, y: constant (3; 4), translation_affine (7; 8: dtheta has
no other term than its constant), affine (9; 10), quadratic (15; 16), cubic (23; 24); in the
joints: joint_harmonic (7; 8: eq. 5 of `robline.compensation.model`, the SCARA's own error
form, dtheta constant), joint_affine (9; 10), joint_quadratic (15; 16), joint_cubic (23; 24).

Camera yaw (`yaw`, with `lever`): psi of `robline.compensation.model`, one more parameter,
determined only by looks that put the dot at offsets in the image (without them it is all
but confounded with the field, so the stage fits it only with offsets:
`MapSetup.fits_yaw`).

Tilt (eq. 4): readings of features raised above the map's plane (`RAISED`: beyond the
camera's depth of field, a dot on a gauge post) add (z - z0) (tx, ty)(u) to eq. (3), fitted
with the rest: constant with one or two raised features, affine in u with three or more
that span the region (`tilt_degree`).

Lean (eq. 6): defocused readings (the camera raised `depth` over a board dot, beyond
`RAISED`) add depth (kx, ky)(u), of degree at most `lean_degree` (as `tilt_degree`, over
the features with defocused readings; `robline.calibration.local_map.select` chooses the degree
by the data); the camera's lever l_c is `Readings.lever`.

Choosing the model by the data, and the lean's degree: `robline.calibration.local_map.select`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from robline.compensation.basis import basis, xy_design, xy_terms
from robline.compensation.model import ARM_JOINTS, SCALES, LocalMap, as_map
from robline.errors import LocalMapError
from robline.robot.error_jacobian import ErrorJacobian
from robline.tolerances import MAP_FIT_STEP_TOL

#: how a fit treats the camera's lever: True fits its correction eps (and drops the
#: constant of dtheta, which eps mimics); a known (eps_x, eps_y) [m] (shared from another
#: region's map: the camera's lever is the camera's, not a region's) keeps it fixed and fits
#: the constant of dtheta: that region's turn relative to the one the eps was fitted in;
#: False trusts the camera's TCF as it is (eps 0) and fits the constant too
Lever = bool | tuple[float, float]
#: how a fit treats the camera's own tilt (its optical axis off the flange's Z, seen only by
#: defocused looks): None fits it when the looks can tell it from the lean
#: (`sees_camera_tilt`), True or False forces it on or off, a known (tx, ty) [rad] (shared
#: from the map that fitted it, like the lever: the camera's, not a region's) is taken out
#: of the readings and not fitted
CameraTilt = bool | tuple[float, float] | None

#: candidate name -> (coordinates, xy_degree, theta_degree), simplest first within each kind
CANDIDATES: dict[str, tuple[str, int, int]] = {
    "constant": ("xy", 0, 0),
    "translation_affine": ("xy", 1, 0),
    "affine": ("xy", 1, 1),
    "quadratic": ("xy", 2, 1),
    "cubic": ("xy", 3, 1),
    "joint_harmonic": ("harmonic", 1, 0),
    "joint_affine": ("joints", 1, 1),
    "joint_quadratic": ("joints", 2, 1),
    "joint_cubic": ("joints", 3, 1),
    "kinematic": ("kinematic", 0, 0),  # `robline.calibration.local_map.kinematic`
}
REDUNDANCY = 3  #: equations beyond the parameter count every fold must keep
MAX_CONDITION = 1e8  #: largest condition number of an accepted (scaled) design
GN_ITERATIONS = 8  #: Gauss-Newton iterations at most
RAISED = 2e-3  #: a feature this far [m] above (or below) the map's plane is a raised one


@dataclass(frozen=True)
class Readings:
    """Eq. (3)'s data, one row per reading: flange positions `p`, lever arms `a`, the
    flange's X and Y axes in the base plane `ex`, `ey` (each (N, 2)), misses `r` (N, 2)
    [m], the nominal joints `q` (N, nq) [rad | m] (None: xy maps only), which feature
    each reading is of, and its height above the map's plane `h` (N,) [m] (eq. 4; the
    plane `z0` [m] in the base frame); `w` (N, 2) [m] the seen offset of the dot from the
    TCF in base axes (the camera yaw's lever) and `zv` (N,) the sign of the vision frame's Z
    along the base Z (-1 looking down: a turn psi about Z_v is -psi about the base Z);
    `depth` (N,) [m] how far beyond the object plane the dot was (a defocused look, eq. 6)
    and `lever` [m] the camera's TCF below the flange."""

    p: np.ndarray
    a: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    r: np.ndarray
    feature: tuple[str, ...]
    h: np.ndarray
    z0: float
    w: np.ndarray
    zv: np.ndarray
    depth: np.ndarray
    lever: float
    q: np.ndarray | None = None
    #: (N, 2, n) the seen point's (x, y) error per unit of each kinematic parameter
    #: (`ErrorJacobian.point_jacobian` at the reading's joints and the dot); None: no
    #: kinematic map can be fitted
    K: np.ndarray | None = None

    @classmethod
    def of(
        cls,
        T_m_e: Sequence[np.ndarray],
        v: Sequence[Sequence[float]],
        p_feature: Sequence[Sequence[float] | np.ndarray],
        T_e_v: np.ndarray,
        feature: Sequence[str],
        q: Sequence[np.ndarray] | None = None,
        z0: float | None = None,
        depth: Sequence[float] | None = None,
        jacobian: ErrorJacobian | None = None,
    ) -> Readings:
        """From nominal flange poses (and their joints `q`), the dot in v (X, Y) [m] and the
        features' positions in m [m] (the database's), with the calibrated camera TCF; `z0`
        the map's plane [m] (None: the median of the features' heights); `depth` [m] of
        each dot beyond the object plane (None: all in focus); `jacobian` the robot's
        (with `q`: the readings can fit a kinematic map)."""
        p, a, r, w, zv = [], [], [], [], []
        for T, (x, y), pf in zip(T_m_e, v, p_feature):
            seen = T[:3, :3] @ (T_e_v[:3, :3] @ np.array([x, y, 0.0]))
            zv.append(1.0 if (T[:3, :3] @ T_e_v[:3, 2])[2] >= 0.0 else -1.0)
            lever = seen + T[:3, :3] @ T_e_v[:3, 3]
            p.append(T[:2, 3])
            a.append(lever[:2])
            w.append(seen[:2])
            r.append(np.asarray(pf, dtype=float)[:2] - T[:2, 3] - lever[:2])
        R = np.array([T[:2, :2] for T in T_m_e])
        qa = None if q is None else np.array(q, dtype=float)
        z = np.array([float(pf[2]) if len(pf) > 2 else 0.0 for pf in p_feature])
        plane = plane_of(dict(zip(feature, z)).values()) if z0 is None else float(z0)
        n = len(p)
        K = None
        if jacobian is not None and qa is not None:
            seen_at = [(x + ax, y + ay, zf) for (x, y), (ax, ay), zf in zip(p, a, z)]
            K = np.array([jacobian.point_jacobian(qk, P)[:2] for qk, P in zip(qa, seen_at)])
        return cls(
            np.array(p),
            np.array(a),
            R[:, :, 0],
            R[:, :, 1],
            np.array(r),
            tuple(feature),
            z - plane,
            plane,
            np.array(w).reshape(n, 2),
            np.array(zv),
            np.zeros(n) if depth is None else np.array(depth, dtype=float),
            float(np.asarray(T_e_v)[2, 3]),
            qa,
            K,
        )

    def subset(self, keep: np.ndarray) -> Readings:
        return Readings(
            self.p[keep],
            self.a[keep],
            self.ex[keep],
            self.ey[keep],
            self.r[keep],
            tuple(f for f, k in zip(self.feature, keep) if k),
            self.h[keep],
            self.z0,
            self.w[keep],
            self.zv[keep],
            self.depth[keep],
            self.lever,
            None if self.q is None else self.q[keep],
            None if self.K is None else self.K[keep],
        )

    def raised(self) -> list[str]:
        """The features raised above (or below) the plane by more than `RAISED`."""
        return list(dict.fromkeys(f for f, h in zip(self.feature, self.h) if abs(h) > RAISED))

    def defocused(self) -> list[str]:
        """The features with a reading beyond the object plane by more than `RAISED`."""
        return list(dict.fromkeys(f for f, z in zip(self.feature, self.depth) if abs(z) > RAISED))

    def coords(self, coordinates: str) -> np.ndarray:
        """The readings' coordinates (N, 2) for `coordinates` ('xy' | 'joints')."""
        if coordinates == "xy":
            return self.p
        if coordinates == "kinematic":
            return self.p
        if self.q is None:
            raise LocalMapError("joint maps need the readings' joints")
        return self.q[:, list(ARM_JOINTS)]

    def __len__(self) -> int:
        return len(self.feature)


def plane_of(heights: Iterable[float]) -> float:
    """The map's plane z0 [m]: the median of its features' heights (one per feature, not
    per reading; 0 with none)."""
    z = list(heights)
    return float(np.median(z)) if z else 0.0


def tilt_degree(d: Readings, coordinates: str) -> int:
    """The tilt term the raised features determine: -1 none, 0 constant, 1 affine (three
    or more raised features whose mean coordinates span the plane)."""
    return _slope_degree(d, coordinates, d.raised())


def lean_degree(d: Readings, coordinates: str) -> int:
    """The lean term (eq. 6) the defocused readings determine (as `tilt_degree`)."""
    return _slope_degree(d, coordinates, d.defocused())


def _slope_degree(d: Readings, coordinates: str, raised: list[str]) -> int:
    if not raised:
        return -1
    if len(raised) < 3:
        return 0
    s = d.coords(coordinates) / SCALES[coordinates]
    mean = np.array([s[[g == f for g in d.feature]].mean(axis=0) for f in raised])
    X = np.column_stack([np.ones(len(raised)), mean - mean.mean(axis=0)])
    return 1 if np.linalg.cond(X) < 1e3 else 0


def sees_camera_tilt(d: Readings) -> bool:
    """Whether the defocused readings tell the camera's own tilt from the flange's lean: the
    tilt turns with the flange's yaw, the lean does not, so they need two yaws or more."""
    deep = np.abs(d.depth) > RAISED
    yaws = {round(math.degrees(math.atan2(y, x))) for x, y in d.ex[deep]}
    return len(yaws) >= 2


def fits_camera_tilt(d: Readings, lean: int, camera_tilt: CameraTilt) -> bool:
    """Whether a fit with lean degree `lean` fits the camera's tilt (`CameraTilt`)."""
    if isinstance(camera_tilt, tuple):
        return False
    return lean >= 0 and (sees_camera_tilt(d) if camera_tilt is None else camera_tilt)


def _predicted(lm: LocalMap, d: Readings, camera: str | None) -> np.ndarray:
    """Eq. (3)'s right side, with eqs. (4) and (6) and the camera's yaw, for the readings
    (N, 2) [m]."""
    s = d.coords(lm.coordinates)
    dl = lm.delta(s)
    dl[:, :2] += (d.h + d.z0 - lm.height)[:, None] * lm.tilt(s) + d.depth[:, None] * lm.lean(s)
    if lm.camera_tilt:  # the camera's optical axis, turning with the flange
        tx, ty = lm.camera_tilt
        dl[:, :2] += d.depth[:, None] * (tx * d.ex + ty * d.ey)
    eps = lm.tcf.get(camera or "", (0.0, 0.0))
    lever = d.a + eps[0] * d.ex + eps[1] * d.ey
    if len(eps) > 2:  # the camera's yaw turns the seen offset: (Rz(zv psi) - I) w
        w, zv = d.w, d.zv
        cp, sp = math.cos(eps[2]) - 1.0, zv * math.sin(eps[2])
        lever = lever + np.stack([cp * w[:, 0] - sp * w[:, 1], sp * w[:, 0] + cp * w[:, 1]], axis=1)
    c, s = np.cos(dl[:, 2]), np.sin(dl[:, 2])
    lx, ly = lever[:, 0], lever[:, 1]
    out = np.stack(
        [dl[:, 0] + c * lx - s * ly - d.a[:, 0], dl[:, 1] + s * lx + c * ly - d.a[:, 1]], axis=1
    )
    if lm.kinematic:  # eq. (7)'s v + w x P at the seen point
        if d.K is None:
            raise LocalMapError("a kinematic map's readings need the robot's error Jacobian")
        out += d.K @ np.asarray(lm.kinematic)
    return out


def residuals(model: LocalMap, d: Readings, camera: str | None = None) -> np.ndarray:
    """r_k - model_k (N, 2) [m]: where the compensated camera (`camera`: the tool the map's
    lever correction is filed under) would miss each reading's dot."""
    return d.r - _predicted(as_map(model), d, camera)


def misses(model: LocalMap, d: Readings, camera: str | None = None) -> np.ndarray:
    """|`residuals`| [m]."""
    return np.linalg.norm(residuals(model, d, camera), axis=1)


def parameters(
    model: str,
    lever: Lever,
    tilt: int = -1,
    yaw: bool = False,
    lean: int = -1,
    camera_tilt: bool = False,
) -> int:
    """The parameter count of a fit of `model` (`Lever` says what `lever` means)."""
    coordinates, nx, nt = CANDIDATES[model]
    n = xy_terms(coordinates, nx)
    fits_eps = lever is True
    if coordinates == "kinematic":  # c, t, eps or w0, the camera's: delta is not counted
        return (
            3
            + (2 if fits_eps else 1 if lever is not False else 0)
            + (1 if lever is not False and yaw else 0)
            + (2 if camera_tilt else 0)
        )
    m = (nt + 1) * (nt + 2) // 2 - (1 if fits_eps else 0)
    return (
        2 * n
        + m
        + (2 if fits_eps else 0)
        + (1 if lever is not False and yaw else 0)
        + (tilt + 1) * (tilt + 2)
        + (lean + 1) * (lean + 2)
        + (2 if camera_tilt else 0)
    )


def fit(
    d: Readings,
    model: str,
    lever: Lever = True,
    camera: str = "camera",
    origin: Sequence[float] | None = None,
    tilt: int | None = None,
    yaw: bool = False,
    lean: int | None = None,
    camera_tilt: CameraTilt = None,
) -> LocalMap:
    """Least squares of eq. (3) (with eqs. 4 and 6) for candidate `model` (linear, then
    Gauss-Newton); `lever` (`Lever`) fits the camera's lever correction (filed under
    `camera`) or takes a known one, and `yaw` with it the camera's yaw psi; `origin`
    (default: the readings' mean) in the
    candidate's coordinates; `tilt`, `lean` the degrees of those terms (None:
    `tilt_degree`, `lean_degree`); `camera_tilt` (`CameraTilt`) the camera's own tilt."""
    coordinates, nx, nt = CANDIDATES[model]
    s = d.coords(coordinates)
    scale = SCALES[coordinates]
    o = np.mean(s, axis=0) if origin is None else np.asarray(origin, dtype=float)
    u = (s - o) / scale
    nz = tilt_degree(d, coordinates) if tilt is None else tilt
    Jx, Jy = xy_design(coordinates, s, u, nx)
    fits_eps = lever is True
    known = np.asarray(lever, dtype=float) if isinstance(lever, tuple) else np.zeros(2)
    C = basis(u, nt, not fits_eps)
    nl = lean_degree(d, coordinates) if lean is None else lean
    Tz = (d.h[:, None] * basis(u, nz)) if nz >= 0 else np.zeros((len(d), 0))
    Kz = (d.depth[:, None] * basis(u, nl)) if nl >= 0 else np.zeros((len(d), 0))
    n, m, N = Jx.shape[1] // 2, C.shape[1], len(d)
    w, g = Tz.shape[1], Kz.shape[1]
    yaw = yaw and lever is not False
    known_tilt = camera_tilt if isinstance(camera_tilt, tuple) else None
    ct = fits_camera_tilt(d, nl, camera_tilt)
    k = parameters(model, lever, nz, yaw, nl, ct)
    b = k - 2 * w - 2 * g - (2 if ct else 0)  # the slopes' first parameter: tx, ty, kx, ky
    if k > 2 * N:
        raise LocalMapError(
            f"a {model} map has {k} parameters; {N} readings give only "
            f"{2 * N} equations: map more features or yaws"
        )
    zt, zk = np.zeros_like(Tz), np.zeros_like(Kz)
    slopes = np.block([[Tz, zt, Kz, zk], [zt, Tz, zk, Kz]])
    if ct:  # the camera's tilt (x, y in e): depth times the flange's X, Y axes
        dep = d.depth[:, None]
        slopes = np.hstack(
            [
                slopes,
                np.vstack([dep * d.ex[:, :1], dep * d.ex[:, 1:]]),
                np.vstack([dep * d.ey[:, :1], dep * d.ey[:, 1:]]),
            ]
        )
    E = np.block([[d.ex[:, :1], d.ey[:, :1]], [d.ex[:, 1:], d.ey[:, 1:]]]) if fits_eps else None
    p_yaw = 2 * n + m + (2 if fits_eps else 0)  # psi's column
    c = np.zeros(k)
    ax, ay = d.a[:, 0], d.a[:, 1]
    (wx, wy), zv = d.w.T, d.zv
    rr = np.concatenate([d.r[:, 0], d.r[:, 1]])
    if known_tilt is not None:  # the known camera tilt's share of the defocused readings
        shift = d.depth[:, None] * (known_tilt[0] * d.ex + known_tilt[1] * d.ey)
        rr = rr - np.concatenate([shift[:, 0], shift[:, 1]])
    for _ in range(GN_ITERATIONS):
        th = C @ c[2 * n : 2 * n + m]
        eps = c[2 * n + m : 2 * n + m + 2] if fits_eps else known
        psi = float(c[p_yaw]) if yaw else 0.0
        lx, ly = (
            ax + eps[0] * d.ex[:, 0] + eps[1] * d.ey[:, 0],
            ay + eps[0] * d.ex[:, 1] + eps[1] * d.ey[:, 1],
        )
        cp, sp = math.cos(psi), zv * math.sin(psi)
        lx, ly = (
            lx + (cp - 1.0) * wx - sp * wy,
            ly + sp * wx + (cp - 1.0) * wy,
        )  # (Rz(zv psi) - I) w
        cs, sn = np.cos(th), np.sin(th)
        gx, gy = -sn * lx - cs * ly, cs * lx - sn * ly  # d/dtheta of Rz(theta) lever
        cols = [np.block([[Jx, gx[:, None] * C], [Jy, gy[:, None] * C]])]
        if E is not None:  # d/d eps of Rz(theta) R eps
            cols.append(
                np.vstack(
                    [
                        cs[:, None] * E[:N] - sn[:, None] * E[N:],
                        sn[:, None] * E[:N] + cs[:, None] * E[N:],
                    ]
                )
            )
        if yaw:  # d/d psi of Rz(theta) Rz(zv psi) w
            px, py = zv * (-sp * wx - cp * wy), zv * (cp * wx - sp * wy)
            cols.append(np.concatenate([cs * px - sn * py, sn * px + cs * py])[:, None])
        cols.append(slopes)
        J = np.hstack(cols)
        pred = (
            np.concatenate(
                [Jx @ c[: 2 * n] + cs * lx - sn * ly - ax, Jy @ c[: 2 * n] + sn * lx + cs * ly - ay]
            )
            + slopes @ c[b:]
        )
        # J = QR: R has J's singular values (its condition, from their SVD) and gives the
        # least-squares step; below MAX_CONDITION lstsq's cut-off drops none of them
        Q, R = np.linalg.qr(J)
        sv = np.linalg.svd(R, compute_uv=False)
        cond = sv[0] / sv[-1] if sv[-1] > 0 else math.inf
        if not cond < MAX_CONDITION:
            raise LocalMapError(
                f"the readings do not determine a {model} map (condition "
                f"{cond:.3g}): look at more features, or at each with more "
                "than one camera yaw" + (", with the dot at offsets in the image" if yaw else "")
            )
        step = np.linalg.solve(R, Q.T @ (rr - pred))
        c = c + step
        if np.max(np.abs(step)) < MAP_FIT_STEP_TOL:
            break
    if fits_eps:
        tcf = {camera: tuple(float(v) for v in c[2 * n + m : 2 * n + m + (3 if yaw else 2)])}
    elif lever is not False:
        tcf = {camera: (float(known[0]), float(known[1])) + ((float(c[p_yaw]),) if yaw else ())}
    else:
        tcf = {}
    return LocalMap(
        model,
        coordinates,
        nx,
        nt,
        not fits_eps,
        (float(o[0]), float(o[1])),
        float(scale),
        tuple(float(v) for v in c[:n]),
        tuple(float(v) for v in c[n : 2 * n]),
        tuple(float(v) for v in c[2 * n : 2 * n + m]),
        tcf,
        nz,
        d.z0,
        tuple(float(v) for v in c[b : b + w]),
        tuple(float(v) for v in c[b + w : b + 2 * w]),
        nl,
        d.lever if nl >= 0 else 0.0,
        tuple(float(v) for v in c[b + 2 * w : b + 2 * w + g]),
        tuple(float(v) for v in c[b + 2 * w + g : b + 2 * w + 2 * g]),
        tuple(float(v) for v in c[b + 2 * w + 2 * g : k])
        if ct
        else tuple(float(v) for v in known_tilt or ()),
    )


__all__ = [
    "CANDIDATES",
    "RAISED",
    "REDUNDANCY",
    "CameraTilt",
    "Lever",
    "Readings",
    "fit",
    "fits_camera_tilt",
    "lean_degree",
    "misses",
    "parameters",
    "plane_of",
    "residuals",
    "sees_camera_tilt",
    "tilt_degree",
]

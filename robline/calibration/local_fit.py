"""Fitting a local error map to camera readings and choosing its model by the data (the
equations are in `robline.plan.local_map`).

Fit: eq. (3) is linear in c_x, c_y, eps and, to first order, in c_theta; the linear solve
starts a Gauss-Newton iteration on the exact (3) (the step is below 1e-15 after two or
three), so a field the model can represent is recovered exactly from exact readings.

Candidates (`CANDIDATES`; parameters with `lever` on, which adds eps (2) and drops the
constant of dtheta (1)): in x, y: constant (3; 4), translation_affine (7; 8: dtheta has
no other term than its constant), affine (9; 10), quadratic (15; 16), cubic (23; 24); in the
joints: joint_affine (9; 10), joint_quadratic (15; 16), joint_cubic (23; 24).

Selection (`select`): leave-one-feature-out, every reading of a feature (all its yaws and
repeats) held out together; the score of a candidate is the RMS of the held-out misses
|r_k - model_k| [m]. The chosen candidate is the simplest whose mean squared held-out miss
is within one standard error (over the folds) of the best one (the one-standard-error
rule: a richer model must beat a simpler one by more than the scatter of the estimate).
A candidate is not scored unless every fold keeps `REDUNDANCY` more equations than
parameters and a design with a condition number below `MAX_CONDITION`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robline.plan.local_map import (ARM_JOINTS, SCALES, LocalMap, LocalMapError, as_map,
                                           basis)

#: candidate name -> (coordinates, xy_degree, theta_degree), simplest first within each kind
CANDIDATES: dict[str, tuple[str, int, int]] = {
    "constant": ("xy", 0, 0), "translation_affine": ("xy", 1, 0), "affine": ("xy", 1, 1),
    "quadratic": ("xy", 2, 1), "cubic": ("xy", 3, 1), "joint_affine": ("joints", 1, 1),
    "joint_quadratic": ("joints", 2, 1), "joint_cubic": ("joints", 3, 1),
}
REDUNDANCY = 3  #: equations beyond the parameter count every fold must keep
MAX_CONDITION = 1e8  #: largest condition number of an accepted (scaled) design
GN_ITERATIONS = 8  #: Gauss-Newton iterations at most
GN_TOL = 1e-15  #: stop when the largest step is below this [m | rad]


@dataclass(frozen=True)
class Readings:
    """Eq. (3)'s data, one row per reading: flange positions `p`, lever arms `a`, the
    flange's X and Y axes in the base plane `ex`, `ey` (each (N, 2)), misses `r` (N, 2)
    [m], the nominal joints `q` (N, nq) [rad | m] (None: xy maps only), and which feature
    each reading is of."""

    p: np.ndarray
    a: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    r: np.ndarray
    feature: tuple[str, ...]
    q: np.ndarray | None = None

    @classmethod
    def of(cls, T_m_e: Sequence[np.ndarray], v: Sequence[Sequence[float]],
           p_feature: Sequence[Sequence[float]], T_e_v: np.ndarray,
           feature: Sequence[str], q: Sequence[np.ndarray] | None = None) -> Readings:
        """From nominal flange poses (and their joints `q`), the dot in v (X, Y) [m] and the
        features' positions in m [m] (the database's), with the calibrated camera TCF."""
        p, a, r = [], [], []
        for T, (x, y), pf in zip(T_m_e, v, p_feature):
            lever = T[:3, :3] @ (T_e_v[:3, :3] @ np.array([x, y, 0.0]) + T_e_v[:3, 3])
            p.append(T[:2, 3])
            a.append(lever[:2])
            r.append(np.asarray(pf, dtype=float)[:2] - T[:2, 3] - lever[:2])
        R = np.array([T[:2, :2] for T in T_m_e])
        qa = None if q is None else np.array(q, dtype=float)
        return cls(np.array(p), np.array(a), R[:, :, 0], R[:, :, 1], np.array(r),
                   tuple(feature), qa)

    def subset(self, keep: np.ndarray) -> Readings:
        return Readings(self.p[keep], self.a[keep], self.ex[keep], self.ey[keep], self.r[keep],
                        tuple(f for f, k in zip(self.feature, keep) if k),
                        None if self.q is None else self.q[keep])

    def coords(self, coordinates: str) -> np.ndarray:
        """The readings' coordinates (N, 2) for `coordinates` ('xy' | 'joints')."""
        if coordinates == "xy":
            return self.p
        if self.q is None:
            raise LocalMapError("joint maps need the readings' joints")
        return self.q[:, list(ARM_JOINTS)]

    def __len__(self) -> int:
        return len(self.feature)


def _predicted(lm: LocalMap, d: Readings, camera: str | None) -> np.ndarray:
    """Eq. (3)'s right side for the readings (N, 2) [m]."""
    dl = lm.delta(d.coords(lm.coordinates))
    eps = lm.tcf.get(camera or "", (0.0, 0.0))
    lever = d.a + eps[0] * d.ex + eps[1] * d.ey
    c, s = np.cos(dl[:, 2]), np.sin(dl[:, 2])
    lx, ly = lever[:, 0], lever[:, 1]
    return np.stack([dl[:, 0] + c * lx - s * ly - d.a[:, 0],
                     dl[:, 1] + s * lx + c * ly - d.a[:, 1]], axis=1)


def misses(model: LocalMap, d: Readings, camera: str | None = None) -> np.ndarray:
    """|r_k - model_k| [m]: where the compensated camera (`camera`: the tool the map's lever
    correction is filed under) would miss each reading's dot."""
    lm = as_map(model)
    return np.linalg.norm(d.r - _predicted(lm, d, camera), axis=1)


def parameters(model: str, lever: bool) -> int:
    _, nx, nt = CANDIDATES[model]
    n = (nx + 1) * (nx + 2) // 2
    m = (nt + 1) * (nt + 2) // 2 - (1 if lever else 0)
    return 2 * n + m + (2 if lever else 0)


def fit(d: Readings, model: str, lever: bool = True, camera: str = "camera",
        origin: Sequence[float] | None = None) -> LocalMap:
    """Least squares of eq. (3) for candidate `model` (linear, then Gauss-Newton); `lever`
    fits the camera's lever correction (filed under `camera`); `origin` (default: the
    readings' mean) in the candidate's coordinates."""
    coordinates, nx, nt = CANDIDATES[model]
    s = d.coords(coordinates)
    scale = SCALES[coordinates]
    o = np.mean(s, axis=0) if origin is None else np.asarray(origin, dtype=float)
    u = (s - o) / scale
    B, C = basis(u, nx), basis(u, nt, not lever)
    n, m, N = B.shape[1], C.shape[1], len(d)
    k = parameters(model, lever)
    if 2 * N < k:
        raise LocalMapError(f"a {model} map has {k} parameters; {N} readings give only "
                            f"{2 * N} equations: map more features or yaws")
    z = np.zeros_like(B)
    E = np.block([[d.ex[:, :1], d.ey[:, :1]], [d.ex[:, 1:], d.ey[:, 1:]]]) if lever else None
    c = np.zeros(k)
    ax, ay = d.a[:, 0], d.a[:, 1]
    rr = np.concatenate([d.r[:, 0], d.r[:, 1]])
    for _ in range(GN_ITERATIONS):
        th = C @ c[2 * n:2 * n + m]
        eps = c[2 * n + m:] if lever else np.zeros(2)
        lx, ly = ax + eps[0] * d.ex[:, 0] + eps[1] * d.ey[:, 0], ay + eps[0] * d.ex[:, 1] + eps[1] * d.ey[:, 1]
        cs, sn = np.cos(th), np.sin(th)
        gx, gy = -sn * lx - cs * ly, cs * lx - sn * ly  # d/dtheta of Rz(theta) lever
        cols = [np.block([[B, z, gx[:, None] * C], [z, B, gy[:, None] * C]])]
        if E is not None:  # d/d eps of Rz(theta) R eps
            cols.append(np.vstack([cs[:, None] * E[:N] - sn[:, None] * E[N:],
                                   sn[:, None] * E[:N] + cs[:, None] * E[N:]]))
        J = np.hstack(cols)
        pred = np.concatenate([B @ c[:n] + cs * lx - sn * ly - ax,
                               B @ c[n:2 * n] + sn * lx + cs * ly - ay])
        cond = np.linalg.cond(J)
        if not cond < MAX_CONDITION:
            raise LocalMapError(f"the readings do not determine a {model} map (condition "
                                f"{cond:.3g}): look at more features, or at each with more "
                                "than one camera yaw")
        step = np.linalg.lstsq(J, rr - pred, rcond=None)[0]
        c = c + step
        if np.max(np.abs(step)) < GN_TOL:
            break
    tcf = {camera: (float(c[-2]), float(c[-1]))} if lever else {}
    return LocalMap(model, coordinates, nx, nt, not lever, (float(o[0]), float(o[1])),
                    float(scale), tuple(float(v) for v in c[:n]),
                    tuple(float(v) for v in c[n:2 * n]),
                    tuple(float(v) for v in c[2 * n:2 * n + m]), tcf)


@dataclass(frozen=True)
class Score:
    """A candidate's leave-one-feature-out score: RMS of the held-out misses [m], the mean
    squared miss and its standard error over the folds [m^2] (None: not scored, `why`)."""

    model: str
    parameters: int
    rms: float | None
    mse: float | None
    se: float | None
    why: str = ""


def score(d: Readings, model: str, lever: bool = True) -> Score:
    """Leave one feature out, for one candidate (module docstring); every fold's map has
    the origin of the whole set (so the folds differ only by the data left out)."""
    coordinates = CANDIDATES[model][0]
    k = parameters(model, lever)
    if coordinates == "joints" and d.q is None:
        return Score(model, k, None, None, None, "no joints given with the readings")
    origin = np.mean(d.coords(coordinates), axis=0)
    names = list(dict.fromkeys(d.feature))
    if len(names) < 3:
        return Score(model, k, None, None, None, f"{len(names)} features: at least 3 needed")
    fold_mse, all_sq = [], []
    for f in names:
        out = np.array([g == f for g in d.feature])
        if 2 * int((~out).sum()) < k + REDUNDANCY:
            return Score(model, k, None, None, None,
                         f"too few readings without {f!r} for {k} parameters")
        try:
            lm = fit(d.subset(~out), model, lever, origin=origin)
        except LocalMapError as exc:
            return Score(model, k, None, None, None, str(exc))
        sq = misses(lm, d.subset(out), "camera") ** 2
        fold_mse.append(float(np.mean(sq)))
        all_sq.extend(sq)
    mse = float(np.mean(all_sq))
    se = float(np.std(fold_mse) / math.sqrt(len(fold_mse)))
    return Score(model, k, math.sqrt(mse), mse, se)


@dataclass(frozen=True)
class Selection:
    """The chosen map (fitted on every reading given), its score and every candidate's."""

    map: LocalMap
    chosen: Score
    scores: list[Score]


def select(d: Readings, candidates: Sequence[str] | None = None, lever: bool = True,
           camera: str = "camera") -> Selection:
    """Score the candidates, pick by the one-standard-error rule, fit the pick on all."""
    names = list(CANDIDATES) if candidates is None else list(candidates)
    for n in names:
        if n not in CANDIDATES:
            raise LocalMapError(f"unknown local map model {n!r}; models: {', '.join(CANDIDATES)}")
    scores = [score(d, n, lever) for n in names]
    ok = [s for s in scores if s.mse is not None]
    if not ok:
        why = "; ".join(f"{s.model}: {s.why}" for s in scores)
        raise LocalMapError(f"no local map model can be scored from {len(d)} readings of "
                            f"{len(set(d.feature))} features ({why})")
    best = min(ok, key=lambda s: s.mse or 0.0)
    bar = (best.mse or 0.0) + (best.se or 0.0)
    chosen = min((s for s in ok if (s.mse or 0.0) <= bar), key=lambda s: s.parameters)
    return Selection(fit(d, chosen.model, lever, camera), chosen, scores)


__all__ = ["CANDIDATES", "Readings", "Score", "Selection", "fit", "misses", "parameters",
           "score", "select"]

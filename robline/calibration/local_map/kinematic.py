"""Fitting a kinematic local map (eq. 7 of `robline.compensation.model`) by ridge regression,
and choosing its penalty by the data.

Unknowns: the board's shift c and turn t (free), the camera's lever correction eps (or, with
it shared, the flange's own turn w0), yaw psi and tilt as for a polynomial map (free,
`fit.Lever`, `fit.CameraTilt`), and the robot's
parameter errors delta (`robline.robot.error_jacobian`), penalized: the fit minimizes

    |r - model(x)|^2 + ridge N |S delta|^2                                              (1)

over the N readings (2N equations), S turning each angle into a length at the robot's
reach (`ErrorJacobian.reach`) so that one penalty weighs every parameter by its effect
[m]. (1) is Gauss-Newton on the exact eq. (3) with (7): delta enters linearly (the readings'
`K`), the free parameters by forward differences of the prediction (t, psi enter through
turns). `ridge` near 0 is least squares (delta is not determined over one board: many
parameters move the seen points alike), large keeps delta near 0 (the board's terms only).

The penalty (`choose_ridge`): leave-one-feature-out on the board's features, as the
polynomial candidates are scored (`robline.calibration.local_map.select`), over
`RIDGES`; the chosen one is the largest whose mean squared held-out miss is within one
standard error of the best (the one-standard-error rule: the most regularized map the
data do not reject). The score's parameter count is the fit's effective one, the trace of
its hat matrix.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robline.calibration.local_map.fit import (
    MAX_CONDITION,
    CameraTilt,
    Lever,
    Readings,
    fits_camera_tilt,
    residuals,
)
from robline.compensation.model import SCALES, LocalMap
from robline.errors import LocalMapError
from robline.robot.error_jacobian import ErrorJacobian

#: the penalties tried (dimensionless: a parameter of effect sigma_p [m] against readings of
#: noise sigma_r [m] is weighed best near (sigma_r / sigma_p)^2)
RIDGES = tuple(float(10.0**k) for k in np.arange(-9.0, 0.01, 0.5))
#: the third step is below 1e-7 [m | rad] on the UR5's looks (the turns are small)
GN_ITERATIONS = 3
FD_STEP = 1e-7  #: forward-difference step of a free parameter [m | rad]


@dataclass(frozen=True)
class KinematicFit:
    """A kinematic map, its penalty and its effective parameter count."""

    map: LocalMap
    ridge: float
    dof: float


def _layout(lever: Lever, yaw: bool, ct: bool) -> list[str]:
    free = ["cx", "cy", "t"]
    if lever is True:
        free += ["eps_x", "eps_y"]
    elif lever is not False:  # the lever shared: the flange's own turn, relative to that map's
        free.append("w0")
    if yaw and lever is not False:
        free.append("psi")
    if ct:
        free += ["tilt_x", "tilt_y"]
    return free


def _map(
    free: list[str],
    x: np.ndarray,
    delta: np.ndarray,
    lever: Lever,
    camera: str,
    origin: Sequence[float] | np.ndarray,
    known_tilt: tuple[float, float] | None,
    robot: str,
    z0: float,
    dof: float = 0.0,
) -> LocalMap:
    v = dict(zip(free, (float(a) for a in x)))
    if lever is True:
        tcf = {camera: (v["eps_x"], v["eps_y"]) + ((v["psi"],) if "psi" in v else ())}
    elif lever is not False:
        known = (float(lever[0]), float(lever[1]))
        tcf = {camera: known + ((v["psi"],) if "psi" in v else ())}
    else:
        tcf = {}
    tilt = (v["tilt_x"], v["tilt_y"]) if "tilt_x" in v else (known_tilt or ())
    return LocalMap(
        "kinematic",
        "kinematic",
        0,
        0,
        True,
        (float(origin[0]), float(origin[1])),
        SCALES["kinematic"],
        (v["cx"],),
        (v["cy"],),
        (v["t"],),
        tcf,
        height=z0,
        camera_tilt=tuple(tilt),
        kinematic=tuple(float(a) for a in delta),
        robot=robot,
        dof=dof,
        flange_turn=v.get("w0", 0.0),
    )


@dataclass(frozen=True)
class Problem:
    """(1) linearized at x: the design A (2N, f + n) (x rows, then y rows; the free
    parameters first), the residual r (2N,) and the penalty's scale per parameter of delta."""

    free: list[str]
    A: np.ndarray
    r: np.ndarray
    scale: np.ndarray


class _Setup:
    """What a kinematic fit of readings `d` holds fixed: its free parameters and how a map
    is made of them."""

    def __init__(
        self,
        d: Readings,
        jacobian: ErrorJacobian,
        lever: Lever,
        camera: str,
        origin: Sequence[float] | np.ndarray | None,
        yaw: bool,
        camera_tilt: CameraTilt,
    ) -> None:
        if d.K is None:
            raise LocalMapError("a kinematic map needs the readings' error Jacobian")
        self.d, self.jacobian, self.lever, self.camera = d, jacobian, lever, camera
        self.origin = np.mean(d.p, axis=0) if origin is None else np.asarray(origin, dtype=float)
        self.known_tilt = (
            (float(camera_tilt[0]), float(camera_tilt[1]))
            if isinstance(camera_tilt, tuple)
            else None
        )
        ct = fits_camera_tilt(d, 0, camera_tilt) and bool((np.abs(d.depth) > 0).any())
        self.free = _layout(lever, yaw, ct)
        self.K = np.vstack([d.K[:, 0, :], d.K[:, 1, :]])  # (2N, n), x rows then y rows
        self.scale = jacobian.scale
        if len(self.free) + 1 > 2 * len(d):
            raise LocalMapError(
                f"a kinematic map has {len(self.free)} free parameters; {len(d)} readings "
                "are too few"
            )

    def make(self, x: np.ndarray, delta: np.ndarray, dof: float = 0.0) -> LocalMap:
        return _map(
            self.free,
            x,
            delta,
            self.lever,
            self.camera,
            self.origin,
            self.known_tilt,
            self.jacobian.robot_name,
            self.d.z0,
            dof,
        )

    def linearized(self, x: np.ndarray, delta: np.ndarray) -> Problem:
        f = len(self.free)
        res = residuals(self.make(x, delta), self.d, self.camera)
        A = np.zeros((len(self.K), f + self.K.shape[1]))
        for j in range(f):
            xs = x.copy()
            xs[j] += FD_STEP
            moved = res - residuals(self.make(xs, delta), self.d, self.camera)
            A[:, j] = np.concatenate([moved[:, 0], moved[:, 1]]) / FD_STEP
        A[:, f:] = self.K
        cond = np.linalg.cond(A[:, :f])
        if not cond < MAX_CONDITION:
            raise LocalMapError(
                f"the readings do not determine a kinematic map's board terms (condition "
                f"{cond:.3g}): look at more features, or from more yaws"
            )
        return Problem(self.free, A, np.concatenate([res[:, 0], res[:, 1]]), self.scale)


def solve_step(p: Problem, ridge: float, rows: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """The step of (1) on the rows `rows` (readings, each with its x and y row) from the
    current delta (the penalty is on delta + step)."""
    f, n = len(p.free), p.A.shape[1] - len(p.free)
    N = len(p.r) // 2
    idx = np.concatenate([rows, rows + N])
    weight = math.sqrt(ridge * len(rows)) * p.scale
    M = np.vstack([p.A[idx], np.hstack([np.zeros((n, f)), np.diag(weight)])])
    rhs = np.concatenate([p.r[idx], -weight * delta])
    # full column rank (the penalty's rows under delta, the free block's condition checked):
    # QR, which cannot fail to converge as the SVD of lstsq can on such a matrix
    Q, R = np.linalg.qr(M)
    step: np.ndarray = np.linalg.solve(R, Q.T @ rhs)
    return step


def fit_kinematic(
    d: Readings,
    jacobian: ErrorJacobian,
    ridge: float,
    lever: Lever = True,
    camera: str = "camera",
    origin: Sequence[float] | np.ndarray | None = None,
    yaw: bool = False,
    camera_tilt: CameraTilt = None,
) -> KinematicFit:
    """Minimize (1) (module docstring) over readings `d` (with their `K`); `origin` [m] the
    board turn's centre (default: the readings' mean flange position)."""
    s = _Setup(d, jacobian, lever, camera, origin, yaw, camera_tilt)
    f = len(s.free)
    x, delta = np.zeros(f), np.zeros(s.K.shape[1])
    rows = np.arange(len(d))
    for _ in range(GN_ITERATIONS):
        p = s.linearized(x, delta)
        step = solve_step(p, ridge, rows, delta)
        x, delta = x + step[:f], delta + step[f:]
    gram = p.A.T @ p.A
    pen = np.zeros(f + len(delta))
    pen[f:] = ridge * len(d) * p.scale**2
    dof = float(np.trace(np.linalg.solve(gram + np.diag(pen), gram)))
    return KinematicFit(s.make(x, delta, dof), ridge, dof)


@dataclass(frozen=True)
class RidgeScore:
    """The held-out score of one penalty: RMS [m], mean squared miss and its standard error
    over the folds [m^2]."""

    ridge: float
    rms: float
    mse: float
    se: float


def ridge_scores(
    d: Readings,
    jacobian: ErrorJacobian,
    names: Sequence[str],
    lever: Lever = True,
    yaw: bool = False,
    camera_tilt: CameraTilt = None,
    ridges: Sequence[float] = RIDGES,
) -> list[RidgeScore]:
    """Leave each of `names` out (all its readings) and score its misses, per penalty.
    The folds solve (1) linearized once on all the readings (the free parameters' turns are
    below a degree: the linearization's error is below a micrometre over a board)."""
    s = _Setup(d, jacobian, lever, "camera", None, yaw, camera_tilt)
    p = s.linearized(np.zeros(len(s.free)), np.zeros(s.K.shape[1]))
    N = len(d)
    feature = np.array(d.feature)
    out = []
    for ridge in ridges:
        fold_mse: list[float] = []
        all_sq: list[float] = []
        for name in names:
            held = feature == name
            step = solve_step(p, ridge, np.flatnonzero(~held), np.zeros(s.K.shape[1]))
            idx = np.flatnonzero(held)
            miss = p.r[np.concatenate([idx, idx + N])] - p.A[np.concatenate([idx, idx + N])] @ step
            sq = miss[: len(idx)] ** 2 + miss[len(idx) :] ** 2
            fold_mse.append(float(np.mean(sq)))
            all_sq.extend(sq)
        mse = float(np.mean(all_sq))
        out.append(
            RidgeScore(ridge, math.sqrt(mse), mse, float(np.std(fold_mse) / math.sqrt(len(names))))
        )
    return out


def choose_ridge(scores: Sequence[RidgeScore]) -> RidgeScore:
    """The largest penalty within one standard error of the best (module docstring)."""
    best = min(scores, key=lambda s: s.mse)
    return max((s for s in scores if s.mse <= best.mse + best.se), key=lambda s: s.ridge)


__all__ = [
    "RIDGES",
    "KinematicFit",
    "Problem",
    "RidgeScore",
    "choose_ridge",
    "fit_kinematic",
    "ridge_scores",
    "solve_step",
]

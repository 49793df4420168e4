"""Choosing a local map by the data: the model among `local_fit.CANDIDATES`, then the
degree of its lean term (eq. 6 of `robline.compensation.model`).

The model (`select`): leave-one-feature-out, every reading of a feature (all its yaws,
repeats and depths) held out together; the score of a candidate is the RMS of the held-out
misses |r_k - model_k| [m]. The chosen candidate is the simplest whose mean squared
held-out miss is within one standard error (over the folds) of the best one (the
one-standard-error rule: a richer model must beat a simpler one by more than the scatter
of the estimate). A candidate is not scored unless every fold keeps `REDUNDANCY` more
equations than parameters and a design with a condition number below `MAX_CONDITION`.
Raised features are never held out (each determines the tilt where it stands; the
candidates are scored on the board's own features), and every candidate is scored with the
richest tilt and lean the readings determine (`local_fit.tilt_degree`, `lean_degree`).

The lean (`lean_scores`): defocused looks at three or more features that span the region
determine an affine lean (`local_fit.lean_degree`), but an affine lean from a few dots is
noisy where it is used, at a held part's lever 16 mm from the camera's, twice the
defocus. So the chosen model is refitted with a constant and with an affine lean, leaving
one defocused feature out at a time, scored on that feature's defocused readings only (the
focused ones do not see the lean), and the degree is picked by the same rule: the affine
lean must beat the constant by more than the scatter. Without a choice (fewer features)
the lean has the degree `lean_degree` gives.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from robline.calibration.local_map.fit import (
    CANDIDATES,
    RAISED,
    REDUNDANCY,
    CameraTilt,
    Lever,
    Readings,
    fit,
    fits_camera_tilt,
    lean_degree,
    misses,
    parameters,
    tilt_degree,
)
from robline.calibration.local_map.kinematic import choose_ridge, fit_kinematic, ridge_scores
from robline.compensation.model import LocalMap
from robline.errors import LocalMapError
from robline.robot.error_jacobian import ErrorJacobian

LEAN_NAMES = ("constant", "affine")  #: the lean's degrees 0, 1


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
    ridge: float | None = None  #: a kinematic map's chosen penalty


def _folds(
    d: Readings,
    model: str,
    lever: Lever,
    yaw: bool,
    tilt: int,
    lean: int,
    names: Sequence[str],
    scored: np.ndarray,
    camera_tilt: CameraTilt = None,
) -> Score:
    """Leave each of `names` out (all its readings), fit the rest, and score the misses of
    its readings that `scored` (N,) keeps; every fold's map has the origin of the whole set
    (so the folds differ only by the data left out)."""
    k = parameters(model, lever, tilt, yaw, lean, fits_camera_tilt(d, lean, camera_tilt))
    origin = np.mean(d.coords(CANDIDATES[model][0]), axis=0)
    fold_mse: list[float] = []
    all_sq: list[float] = []
    for f in names:
        out = np.array([g == f for g in d.feature])
        if 2 * int((~out).sum()) < k + REDUNDANCY:
            return Score(
                model, k, None, None, None, f"too few readings without {f!r} for {k} parameters"
            )
        try:
            lm = fit(
                d.subset(~out),
                model,
                lever,
                origin=origin,
                tilt=tilt,
                yaw=yaw,
                lean=lean,
                camera_tilt=camera_tilt,
            )
        except LocalMapError as exc:
            return Score(model, k, None, None, None, str(exc))
        sq = misses(lm, d.subset(out & scored), "camera") ** 2
        fold_mse.append(float(np.mean(sq)))
        all_sq.extend(sq)
    mse = float(np.mean(all_sq))
    return Score(model, k, math.sqrt(mse), mse, float(np.std(fold_mse) / math.sqrt(len(fold_mse))))


def score(
    d: Readings,
    model: str,
    lever: Lever = True,
    yaw: bool = False,
    camera_tilt: CameraTilt = None,
    jacobian: ErrorJacobian | None = None,
) -> Score:
    """Leave one feature out, for one candidate (module docstring; a kinematic map needs
    the robot's `jacobian`, and the readings made with it)."""
    coordinates = CANDIDATES[model][0]
    if coordinates == "kinematic" and (jacobian is None or d.K is None):
        why = "no robot error Jacobian given"
        return Score(model, parameters(model, lever, yaw=yaw), None, None, None, why)
    if coordinates not in ("xy", "kinematic") and d.q is None:
        why = "no joints given with the readings"
        return Score(model, parameters(model, lever, yaw=yaw), None, None, None, why)
    nz, nl = tilt_degree(d, coordinates), lean_degree(d, coordinates)
    raised = set(d.raised())
    names = [f for f in dict.fromkeys(d.feature) if f not in raised]
    if len(names) < 3:
        return Score(
            model,
            parameters(model, lever, nz, yaw, nl),
            None,
            None,
            None,
            f"{len(names)} features: at least 3 needed",
        )
    if coordinates == "kinematic":
        assert jacobian is not None
        return _kinematic_score(d, names, lever, yaw, camera_tilt, jacobian)
    return _folds(d, model, lever, yaw, nz, nl, names, np.ones(len(d), dtype=bool), camera_tilt)


def _kinematic_score(
    d: Readings,
    names: Sequence[str],
    lever: Lever,
    yaw: bool,
    camera_tilt: CameraTilt,
    jacobian: ErrorJacobian,
) -> Score:
    """The kinematic candidate's score at its chosen penalty (`kinematic.choose_ridge`),
    leaving out each of `names` in turn."""
    k = parameters("kinematic", lever, yaw=yaw)
    try:
        pick = choose_ridge(ridge_scores(d, jacobian, names, lever, yaw, camera_tilt))
        full = fit_kinematic(d, jacobian, pick.ridge, lever, yaw=yaw, camera_tilt=camera_tilt)
    except LocalMapError as exc:
        return Score("kinematic", k, None, None, None, str(exc))
    return Score("kinematic", round(full.dof), pick.rms, pick.mse, pick.se, ridge=pick.ridge)


def lean_scores(
    d: Readings,
    model: str,
    lever: Lever = True,
    yaw: bool = False,
    camera_tilt: CameraTilt = None,
) -> list[tuple[int, Score]]:
    """(degree, score) of a constant and an affine lean for `model` (module docstring);
    empty when the readings allow one degree only."""
    coordinates = CANDIDATES[model][0]
    if coordinates == "kinematic" or lean_degree(d, coordinates) < 1:
        return []  # a kinematic map's lean is its twist's
    nz = tilt_degree(d, coordinates)
    scored = np.abs(d.depth) > RAISED
    return [
        (
            n,
            replace(
                _folds(d, model, lever, yaw, nz, n, d.defocused(), scored, camera_tilt),
                model=f"lean {LEAN_NAMES[n]}",
            ),
        )
        for n in range(len(LEAN_NAMES))
    ]


def one_se(scores: Sequence[Score]) -> Score:
    """The simplest scored candidate within one standard error of the best (module
    docstring); `scores` must hold one with an mse."""
    ok = [s for s in scores if s.mse is not None]
    best = min(ok, key=lambda s: s.mse or 0.0)
    bar = (best.mse or 0.0) + (best.se or 0.0)
    return min((s for s in ok if (s.mse or 0.0) <= bar), key=lambda s: s.parameters)


@dataclass(frozen=True)
class Selection:
    """The chosen map (fitted on every reading given), its score and every candidate's,
    and the lean's scores by degree (empty: no choice)."""

    map: LocalMap
    chosen: Score
    scores: list[Score]
    lean: list[tuple[int, Score]] = field(default_factory=list)


def select(
    d: Readings,
    candidates: Sequence[str] | None = None,
    lever: Lever = True,
    camera: str = "camera",
    yaw: bool = False,
    camera_tilt: CameraTilt = None,
    jacobian: ErrorJacobian | None = None,
) -> Selection:
    """Score the candidates, pick by the one-standard-error rule, choose the lean's
    degree for the pick, fit it on all (`yaw`: with the camera's yaw; `camera_tilt` the
    camera's own tilt: `fit.fit`; `jacobian` the robot's, for the kinematic candidate)."""
    names = list(CANDIDATES) if candidates is None else list(candidates)
    for n in names:
        if n not in CANDIDATES:
            raise LocalMapError(f"unknown local map model {n!r}; models: {', '.join(CANDIDATES)}")
    scores = [score(d, n, lever, yaw, camera_tilt, jacobian) for n in names]
    if all(s.mse is None for s in scores):
        why = "; ".join(f"{s.model}: {s.why}" for s in scores)
        raise LocalMapError(
            f"no local map model can be scored from {len(d)} readings of "
            f"{len(set(d.feature))} features ({why})"
        )
    chosen = one_se(scores)
    lean = lean_scores(d, chosen.model, lever, yaw, camera_tilt)
    degree = None
    if any(s.mse is not None for _, s in lean):
        pick = one_se([s for _, s in lean])
        degree = next(n for n, s in lean if s is pick)
    if chosen.ridge is not None:
        assert jacobian is not None
        lm = fit_kinematic(
            d, jacobian, chosen.ridge, lever, camera, yaw=yaw, camera_tilt=camera_tilt
        ).map
    else:
        lm = fit(d, chosen.model, lever, camera, yaw=yaw, lean=degree, camera_tilt=camera_tilt)
    return Selection(
        lm,
        chosen,
        scores,
        lean,
    )


__all__ = ["LEAN_NAMES", "Score", "Selection", "lean_scores", "one_se", "score", "select"]

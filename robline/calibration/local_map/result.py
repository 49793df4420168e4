"""The local map stage's solution: the readings as eq. (3) data, model selection on the
features not held out, the held-out score, the gates and the correction (`plan` plans, `stage`
measures; the model is `robline.compensation.model`). Units [m], [rad].

Gates (the stage's `max_std`, `max_change`, `max_residual` options, mm and deg):
- `max_std.xy`: the population standard deviation of the chosen model's misses over the
  repeated looks at one (feature, yaw), pooled, per axis (the model's, so that looks at
  offsets in the image, where the robot's error and the camera's yaw differ, compare):
  the robot's repeatability and the camera's noise (about 0.009 mm on the virtual SCARA);
  far above it, the robot or the camera slips;
- `max_change.xy` / `.theta`: the largest correction the map predicts over the looks (a
  gross error: a wrong feature, a board far from where the database has it);
- `max_residual`: the held-out RMS miss (of the held-out features if any, else the chosen
  model's leave-one-feature-out score): a map that does not predict its own features.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from robline.calibration.base import Correction
from robline.calibration.gates import TO_DEG, TO_MM, check_gates
from robline.calibration.local_map.fit import Readings, misses, residuals
from robline.calibration.local_map.joint import LOOKS, fit_joint, looks_json, readings_of
from robline.calibration.local_map.plan import MapSetup
from robline.calibration.local_map.select import select
from robline.calibration.results import StageResult
from robline.compensation.model import LocalMap
from robline.errors import CalibrationError, LocalMapError
from robline.robot.error_jacobian import ErrorJacobian


@dataclass(frozen=True)
class MapReading:
    """One look: the feature, the camera's yaw [rad] and sweep, the joints the controller
    reported [rad | m], where the dot was wanted in the image (`offset`, v [m]), how far a
    look was moved to bring a dot cut by the border into view (`shift` [m]), how far the
    camera was raised over the dot (`depth` [m], 0: in focus) and the dot seen in v [m]."""

    feature: str
    turn: float
    repeat: int
    q: np.ndarray
    offset: tuple[float, float]
    shift: tuple[float, float]
    depth: float
    v: tuple[float, float]


@dataclass(frozen=True)
class MissStats:
    """RMS, mean, worst and population standard deviation of misses [m], and their count."""

    rms: float
    mean: float
    worst: float
    std: float
    n: int


@dataclass(frozen=True)
class ModelScore:
    """A candidate model's leave-one-feature-out score (`select.Score`): RMS [m], mean
    squared miss and its standard error [m²] (None: not scored, `why`)."""

    model: str
    parameters: int
    loo_rms: float | None
    loo_mse: float | None
    loo_se: float | None
    why: str


@dataclass(frozen=True)
class ChosenModel:
    """The model kept: its name, leave-one-out RMS [m] and standard error [m²]."""

    model: str
    loo_rms: float | None
    loo_se: float | None


@dataclass(frozen=True)
class LeanScore:
    """A lean degree's leave-one-out score over the defocused looks [m], [m²]."""

    degree: int
    loo_rms: float | None
    loo_se: float | None
    why: str


@dataclass(frozen=True)
class TiltSummary:
    """The quill's tilt term (eq. 4): its degree (0 constant, 1 affine), the map plane's
    height [m], the raised features it came from, |tilt| over the looks [m/m]."""

    degree: int
    height: float
    raised: list[str]
    mean: float
    min: float
    max: float


@dataclass(frozen=True)
class LeanSummary:
    """The flange's lean term (eq. 6): its degree, the camera's lever [m], the features of
    the defocused looks, each degree's score, |lean| over the looks [m/m]."""

    degree: int
    lever: float
    features: list[str]
    scores: list[LeanScore]
    mean: float
    min: float
    max: float


@dataclass(frozen=True)
class SkippedLook:
    """A (feature, yaw [rad]) the arm cannot reach, and why."""

    feature: str
    turn: float
    why: str


@dataclass(frozen=True, kw_only=True)
class LocalMapResult(StageResult):
    """A local_map run: the region and camera, the model chosen and every candidate's
    score, the camera's lever and yaw correction in the region (`tcf`, [m, m, rad]), the
    misses of the fit and of the held-out features [m], each feature's RMS miss [m], the
    repeats' scatter (x, y) [m], the largest correction (in the plane [m], in yaw [rad]),
    the looks' settings, the looks skipped and every reading, the gates passed, and the
    tilt and lean terms (None: none fitted)."""

    stage: ClassVar[str] = "local_map"

    units: str = "m, rad"
    region: str
    camera: str
    model: str
    parameters: int
    scores: list[ModelScore]
    lever: bool
    #: the region whose map fitted the camera's lever this map shares (None: its own, or a
    #: record from before the lever was shared)
    lever_from: str | None = None
    #: this region's board's turn relative to `lever_from`'s [rad] (minus its map's constant
    #: of dtheta; None: the lever not shared)
    turn: float | None = None
    tcf: dict[str, list[float]]
    chosen: ChosenModel
    fit: MissStats | None
    held_out: MissStats | None
    residual: float
    per_feature_rms: dict[str, float]
    repeat_std: list[float] | None
    change: list[float]
    features: list[str]
    holdout: list[str]
    turns: list[float]
    repeats: int
    offset: float
    skipped: list[SkippedLook]
    readings: list[MapReading]
    gates: list[str]
    tilt: TiltSummary | None
    lean: LeanSummary | None
    defocus: float
    #: the camera's optical axis tilt from the flange's Z (x, y in e) [rad], fitted with the
    #: lean from the defocused looks at several yaws (None: not fitted)
    camera_tilt: list[float] | None = None
    #: a kinematic map: the robot's parameters, how many the ridge keeps effective and its
    #: penalty (None: a polynomial map, or a record from before kinematic maps)
    kinematic: KinematicSummary | None = None


@dataclass(frozen=True)
class KinematicSummary:
    """A kinematic map (eq. 7 of `robline.compensation.model`): the robot's parameter count,
    the fit's effective one, its penalty, and the region whose looks it was fitted with
    (`robline.calibration.local_map.joint`; None: its own only)."""

    parameters: int
    dof: float
    ridge: float
    joint_with: str | None


def _stats(x: np.ndarray) -> MissStats | None:
    """RMS, mean, worst and population standard deviation of misses [m] (None: none)."""
    if len(x) == 0:
        return None
    return MissStats(
        float(np.sqrt(np.mean(x**2))), float(np.mean(x)), float(np.max(x)), float(np.std(x)), len(x)
    )


def _repeat_std(
    s: MapSetup, d: Readings, readings: list[MapReading], lm: LocalMap
) -> list[float] | None:
    """Pooled population std (x, y) [m] of `lm`'s misses over repeated looks (None: 1
    sweep)."""
    if s.repeats < 2:
        return None
    groups: dict[tuple[str, float, float], list[int]] = {}
    for i, rd in enumerate(readings):
        groups.setdefault((rd.feature, rd.turn, rd.depth), []).append(i)
    res = residuals(lm, d, s.camera)
    dev = [res[idx] - res[idx].mean(axis=0) for idx in groups.values() if len(idx) > 1]
    if not dev:
        return None
    all_dev = np.vstack(dev)
    return [
        float(np.sqrt(np.mean(all_dev[:, 0] ** 2))),
        float(np.sqrt(np.mean(all_dev[:, 1] ** 2))),
    ]


def _slope_range(values: np.ndarray) -> tuple[float, float, float]:
    """Mean, smallest and largest |slope| over the readings [m/m] (the tilt, eq. 4 of
    `robline.compensation.model`, or the lean, eq. 6)."""
    t = np.hypot(*values.T)
    return float(np.mean(t)), float(np.min(t)), float(np.max(t))


def _turn(lm: LocalMap, first: LocalMap | None = None) -> float:
    """The board's turn [rad] about the base Z relative to the board whose map fitted the
    camera's lever (the lever shared): minus the map's constant of dtheta, the flange's turn
    that would show the camera the board so turned (a kinematic map, fitted with the
    first's looks, holds each board's turn t, eq. 7 of `robline.compensation.model`: the
    difference of the two)."""
    if not (lm.theta_constant and lm.dtheta):
        return 0.0
    return -(float(lm.dtheta[0]) - (float(first.dtheta[0]) if first is not None else 0.0))


def map_correction(
    s: MapSetup,
    readings: list[MapReading],
    flange: list[np.ndarray],
    motion_time: float,
    compute_time: float,
    jacobian: ErrorJacobian | None = None,
) -> Correction:
    """Fit, select, score, gate; the correction carrying the region's new model.
    `flange[k]` is the nominal T_m_e [m] at `readings[k]`'s joints."""
    d = Readings.of(
        flange,
        [rd.v for rd in readings],
        [s.p_m[rd.feature] for rd in readings],
        s.T_e_v,
        [rd.feature for rd in readings],
        [rd.q for rd in readings],
        depth=[rd.depth for rd in readings],
        jacobian=jacobian,
    )
    held = np.array([rd.feature in s.holdout for rd in readings])
    fit_d = d.subset(~held)
    try:
        sel = select(fit_d, s.candidates, s.lever, s.camera, s.fits_yaw, s.camera_tilt, jacobian)
    except LocalMapError as exc:
        raise CalibrationError(f"local_map: {exc}; the database is unchanged") from exc
    lm = sel.map
    first: LocalMap | None = None  # the first region's map refitted with this one's
    if lm.kinematic and jacobian is not None and s.lever_model is not None:
        assert sel.chosen.ridge is not None and isinstance(s.lever, tuple)
        try:
            first, lm = fit_joint(
                readings_of(s.lever_model[LOOKS], jacobian.fk, jacobian),
                fit_d,
                jacobian,
                sel.chosen.ridge,
                (float(s.lever[0]), float(s.lever[1])),
                s.camera,
                (s.lever_model["origin"], lm.origin),
                s.fits_yaw,
                s.camera_tilt if isinstance(s.camera_tilt, tuple) else None,
            )
        except (LocalMapError, KeyError, TypeError, ValueError) as exc:
            raise CalibrationError(
                f"local_map: the joint fit with {s.lever_from!r}'s map failed ({exc}); "
                "the database is unchanged"
            ) from exc
    e_fit = misses(lm, fit_d, s.camera)
    e_held = misses(lm, d.subset(held), s.camera) if held.any() else np.zeros(0)
    per_feature = {}
    for f in s.features:
        mask = np.array([g == f for g in d.feature])
        per_feature[f] = float(np.sqrt(np.mean(misses(lm, d.subset(mask), s.camera) ** 2)))
    held_stats = _stats(e_held)
    residual = held_stats.rms if held_stats is not None else float(sel.chosen.rms or 0.0)
    s_map = d.coords(lm.coordinates)
    tilt = (
        None
        if lm.tilt_degree < 0
        else TiltSummary(lm.tilt_degree, lm.height, d.raised(), *_slope_range(lm.tilt(s_map)))
    )
    lean = (
        None
        if lm.lean_degree < 0
        else LeanSummary(
            lm.lean_degree,
            lm.lever,
            d.defocused(),
            [LeanScore(n, sc.rms, sc.se, sc.why) for n, sc in sel.lean],
            *_slope_range(lm.lean(s_map)),
        )
    )
    if lm.kinematic:  # at the seen points: eq. (7) there, and its turn
        seen = d.r - residuals(lm, d, s.camera)
        assert jacobian is not None and d.q is not None
        turn = [lm.dtheta[0] + float((jacobian.twists(q) @ lm.kinematic)[5]) for q in d.q]
        change = (float(np.max(np.hypot(seen[:, 0], seen[:, 1]))), float(np.max(np.abs(turn))))
    else:
        delta = lm.delta(d.coords(lm.coordinates))
        change = (
            float(np.max(np.hypot(delta[:, 0], delta[:, 1]))),
            float(np.max(np.abs(delta[:, 2]))),
        )
    std = _repeat_std(s, d, readings, lm)
    try:
        passed = check_gates("local_map", s.gates, std, change, residual)
    except CalibrationError as exc:
        pool = s.holdout or [f for f in s.features if f not in s.holdout]
        worst = max(pool, key=lambda f: per_feature[f])
        raise CalibrationError(
            f"{exc}; the largest miss is at feature {worst!r}: "
            f"{per_feature[worst] * TO_MM:.4f} mm RMS"
        ) from exc
    conf = s.configuration
    model = lm.to_json()
    model.update(
        {
            "region": s.region,
            "tool": s.camera,
            "configuration": {
                k: v
                for k, v in (
                    ("shoulder", conf.shoulder),
                    ("elbow", conf.elbow),
                    ("wrist", conf.wrist),
                )
                if v is not None
            },
            "domain": {
                c: {
                    "min": [float(v) for v in d.coords(c).min(axis=0)],
                    "max": [float(v) for v in d.coords(c).max(axis=0)],
                }
                for c in ("xy", "joints")
            },
            "features": list(s.features),
            "holdout": list(s.holdout),
            "residual": residual,
            "lever_from": s.lever_from,
        }
    )
    models = {s.region: model}
    if lm.kinematic:
        fit_looks = [rd for rd in readings if rd.feature not in s.holdout]
        model[LOOKS] = looks_json(
            [rd.q for rd in fit_looks],
            [rd.v for rd in fit_looks],
            [rd.feature for rd in fit_looks],
            [rd.depth for rd in fit_looks],
            s.p_m,
            s.T_e_v,
            fit_d.z0,
        )
    if first is not None and s.lever_from is not None and s.lever_model is not None:
        models[s.lever_from] = {**s.lever_model, **first.to_json(), "joint_with": s.region}
    scores = [
        ModelScore(sc.model, sc.parameters, sc.rms, sc.mse, sc.se, sc.why) for sc in sel.scores
    ]
    held_txt = (
        f"held-out {len(s.holdout)} features {residual * TO_MM:.4f} mm RMS"
        if held.any()
        else f"leave-one-out {residual * TO_MM:.4f} mm RMS"
    )
    reason = (
        f"local map of {s.region!r} ({lm.model}, {len(readings)} looks at "
        f"{len(s.features)} features, {len(s.turns)} yaws): {held_txt}; largest "
        f"correction {change[0] * TO_MM:.4f} mm, {change[1] * TO_DEG:.4f} deg"
        + (
            f"; {len(lm.kinematic)} kinematic parameters of the robot, {lm.dof:.1f} effective "
            f"(ridge {sel.chosen.ridge:.1e}): their twist carries the tilt and the lean"
            if lm.kinematic
            else f"; quill tilt {tilt.mean * 1e3:.3f} mrad ({len(tilt.raised)} raised features)"
            if tilt is not None
            else "; no tilt term (no raised features)"
        )
        + (f"; lean {lean.mean * 1e3:.3f} mrad" if lean is not None else "")
        + (
            f"; camera yaw {lm.tcf[s.camera][2] * TO_DEG:+.4f} deg"
            if len(lm.tcf.get(s.camera, ())) > 2
            else ""
        )
        + (
            f"; fitted with {s.lever_from}'s looks (one robot: its kinematic parameters "
            f"shared, {s.lever_from}'s map refitted with them)"
            if first is not None
            else ""
        )
        + (
            f"; the camera's lever shared from {s.lever_from}: this board turned "
            f"{_turn(lm, first) * TO_DEG:+.4f} deg relative to it"
            if s.lever_from is not None
            else ""
        )
    )
    result = LocalMapResult(
        region=s.region,
        camera=s.camera,
        model=lm.model,
        parameters=lm.parameters,
        scores=scores,
        lever=s.lever is not False,
        lever_from=s.lever_from,
        turn=_turn(lm, first) if s.lever_from is not None else None,
        tcf={k: list(v) for k, v in lm.tcf.items()},
        chosen=ChosenModel(sel.chosen.model, sel.chosen.rms, sel.chosen.se),
        fit=_stats(e_fit),
        held_out=held_stats,
        residual=residual,
        per_feature_rms=per_feature,
        repeat_std=std,
        change=list(change),
        features=list(s.features),
        holdout=list(s.holdout),
        turns=list(s.turns),
        repeats=s.repeats,
        offset=s.offset,
        skipped=[SkippedLook(f, t, w) for f, t, w in s.skipped],
        readings=list(readings),
        gates=passed,
        motion_time=motion_time,
        compute_time=compute_time,
        tilt=tilt,
        lean=lean,
        defocus=s.defocus,
        camera_tilt=list(lm.camera_tilt) if lm.camera_tilt else None,
        kinematic=KinematicSummary(
            len(lm.kinematic),
            lm.dof,
            float(sel.chosen.ridge or 0.0),
            s.lever_from if first is not None else None,
        )
        if lm.kinematic
        else None,
    )
    return Correction("local_map", {}, reason, result, models)


__all__ = [
    "ChosenModel",
    "KinematicSummary",
    "LeanScore",
    "LeanSummary",
    "LocalMapResult",
    "MapReading",
    "MissStats",
    "ModelScore",
    "SkippedLook",
    "TiltSummary",
    "map_correction",
]

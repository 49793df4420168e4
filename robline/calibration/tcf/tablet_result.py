"""The tablet TCF stage's plan record, its readings and its result: the closed form per
repeat and probe turn, the point fit per turn, their mean, the gates, the located tablet
zero, the correction (`tablet_stage` plans and measures). Units [m], [rad]."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from robline.calibration.base import Correction
from robline.calibration.gates import check_gates
from robline.calibration.options import Gates
from robline.calibration.results import StageResult
from robline.calibration.tcf.closed_form import column_stats, tool_tcf
from robline.calibration.tcf.tablet_fit import fit_tool_on_point


@dataclass(frozen=True)
class TabletConfig:
    """A planned configuration: role ('1', '2', '3', 'extra'), repeat (-1: extra), joints."""

    role: str
    repeat: int
    q: np.ndarray


@dataclass(frozen=True)
class FaceTouch:
    """A guarded move of the stylus onto the tablet's face at D's origin: the joints above
    [rad | m], the stylus's start and end poses [m] (a clearance above, an overtravel below
    the face as the database has it), and the flange height at which the database's stylus
    would be on the face (`h0`, along D's Z) [m]."""

    q_top: np.ndarray
    T_top: np.ndarray
    T_bottom: np.ndarray
    h0: float


@dataclass(frozen=True)
class TabletSetup:
    """Everything the run needs, planned before the first motion."""

    tool: str
    probe: str
    tablet: str
    T_e_tool: np.ndarray
    T_tool_probe: np.ndarray
    z_sign: int
    method: str
    gates: Gates
    repeats: int
    move: float
    angle: float
    extra: int
    spread: float
    turn: bool
    hover: float
    speed: float
    q_approach: np.ndarray
    q_retract: np.ndarray
    configs: list[TabletConfig]
    #: the guarded move that finds the face's height first (None: the tool's z is known)
    face_touch: FaceTouch | None = None
    #: how far the face was found above where the database puts it, along D's Z [m]
    face_shift: float = 0.0


@dataclass(frozen=True)
class TabletSample:
    """One stylus reading: the configuration's role and repeat, the probe turn it was
    taken at (`half` 0 or 1), the joints [rad | m], the reading in D [m], the nominal
    flange pose `T_m_e` [m]."""

    role: str
    repeat: int
    half: int
    q: np.ndarray
    reading: tuple[float, float]
    T_m_e: np.ndarray


@dataclass(frozen=True)
class TabletClosedForm:
    """The paper's Table II: each repeat's closed form (eqs. 12-23) of the tool's (x, y)
    [m] (the probe turns averaged), per turn, and their mean and population std."""

    samples: list[list[float]]
    per_turn: list[list[list[float]]]
    mean: list[float]
    std: list[float]


@dataclass(frozen=True)
class TabletFit:
    """The point fits per probe turn and their mean: x, y [m] with standard
    uncertainties, the worst RMS residual [m], the readings used, each turn's (x, y,
    std x, std y, residual) [m] and its tablet direction psi [rad]."""

    x: float
    y: float
    std: list[float]
    residual_rms: float
    n: int
    per_turn: list[list[float]]
    psi: list[float]


@dataclass(frozen=True)
class TabletSettings:
    """The options the run used [m], [rad], speed a fraction of the joint limits."""

    repeats: int
    move: float
    angle: float
    extra: int
    spread: float
    turn_probe: bool
    hover: float
    speed: float
    #: the face found this far above where the database puts it by a touch-off first [m]
    #: (None: no touch-off, the tool's z was calibrated)
    face_shift: float | None = None


@dataclass(frozen=True, kw_only=True)
class TabletTcfResult(StageResult):
    """A tablet_tcf run: old and new (x, y) of the tool's TCF [m] and the change [m], the
    closed forms, the fits, the tablet as the robot sees it (`tablet_zero`, T_m_D [m]),
    the probe's misalignment on its interface (None: not turned) [m], every reading, the
    settings and the gates passed."""

    stage: ClassVar[str] = "tablet_tcf"

    units: str = "m, rad"
    tool: str
    frame: str
    probe: str
    tablet: str
    method: str
    z: float
    z_sign: int
    old: list[float]
    new: list[float]
    change: list[float]
    closed_form: TabletClosedForm
    lsq: TabletFit
    tablet_zero: np.ndarray
    misalignment: list[float] | None
    readings: list[TabletSample]
    settings: TabletSettings
    gates: list[str]


def tablet_correction(
    setup: TabletSetup, readings: list[TabletSample], motion_time: float, compute_time: float
) -> Correction:
    """Solve the readings (closed form per repeat and probe turn, least squares per turn,
    the mean over the turns), gate, and build the correction."""
    z = float((setup.T_e_tool @ setup.T_tool_probe)[2, 3])
    n_half = 2 if setup.turn else 1
    rows = np.zeros((n_half, setup.repeats, 2))
    fits = []
    for h in range(n_half):
        mine = [d for d in readings if d.half == h]
        for r in range(setup.repeats):
            trio = {d.role: d for d in mine if d.repeat == r}
            t = tool_tcf(
                [trio[k].T_m_e for k in "123"],
                [trio[k].reading for k in "123"],
                z,
                z_sign=setup.z_sign,
            )
            rows[h, r] = (t.x, t.y)
        pairs = []
        for r in range(setup.repeats):
            a, b = (next(d for d in mine if d.repeat == r and d.role == k) for k in "12")
            pairs.append((a.T_m_e, b.T_m_e, a.reading, b.reading))
        at_point = [d for d in mine if d.role != "2"]
        fits.append(
            fit_tool_on_point(
                [d.T_m_e for d in at_point],
                [d.reading for d in at_point],
                z,
                None,
                pairs,
                z_sign=setup.z_sign,
            )
        )
    per_repeat = rows.mean(axis=0)  # a Table II row: the stylus axis of each repeat
    stats = column_stats(per_repeat)
    fit_xy = np.mean([(f.x, f.y) for f in fits], axis=0)
    fit_std = np.sqrt(np.sum([(f.std_x**2, f.std_y**2) for f in fits], axis=0)) / n_half
    residual = max(f.residual_rms for f in fits)
    probe_xy = (setup.T_e_tool[:3, :3] @ setup.T_tool_probe[:3, 3])[:2]  # nominal stylus offset
    stylus_xy = fit_xy if setup.method == "lsq" else np.asarray(stats.mean)
    x, y = (float(v) for v in stylus_xy - probe_xy)
    old = (float(setup.T_e_tool[0, 3]), float(setup.T_e_tool[1, 3]))
    change = (math.hypot(x - old[0], y - old[1]), math.nan)
    std = [float(s) for s in stats.std] if setup.repeats > 1 else None
    passed = check_gates("tablet_tcf", setup.gates, std, change, residual, fit_std)
    T_new = setup.T_e_tool.copy()
    T_new[:2, 3] = (x, y)
    # the tablet as the robot sees it: the fits' mean axes; its origin (where the tablet
    # reads 0, 0) where the calibrated tool puts it at configuration 1's orientation, both
    # probe turns (the misalignment cancels); a task sends the tool there
    T_m_D = fits[0].T_m_D.copy()
    if n_half > 1:
        a = T_m_D[:3, 0] + fits[1].T_m_D[:3, 0]
        n = T_m_D[:3, 2]
        a = a - (a @ n) * n
        T_m_D[:3, 0] = a / np.linalg.norm(a)
        T_m_D[:3, 1] = np.cross(n, T_m_D[:3, 0])
    T_e_probe = T_new @ setup.T_tool_probe
    seen = [
        (d.T_m_e @ T_e_probe)[:3, 3] - T_m_D[:3, :2] @ np.asarray(d.reading)
        for d in readings
        if d.role == "1"
    ]
    T_m_D[:3, 3] = np.mean(seen, axis=0)
    misalignment = (
        ((fits[0].x - fits[1].x) / 2, (fits[0].y - fits[1].y) / 2) if setup.turn else None
    )
    reason = (
        f"TCF of {setup.tool!r} on the tablet ({setup.method}, {len(readings)} readings, "
        f"{setup.repeats} repeats{', probe turned 180 deg' if setup.turn else ''}): x "
        f"{x * 1e3:.4f} y {y * 1e3:.4f} mm; moved {change[0] * 1e3:.4f} mm"
    )
    result = TabletTcfResult(
        tool=setup.tool,
        frame=setup.tool,
        probe=setup.probe,
        tablet=setup.tablet,
        method=setup.method,
        z=z,
        z_sign=setup.z_sign,
        old=list(old),
        new=[x, y],
        change=[change[0]],
        closed_form=TabletClosedForm(
            samples=(per_repeat - probe_xy).tolist(),
            per_turn=(rows - probe_xy).tolist(),
            mean=[float(v) for v in np.asarray(stats.mean) - probe_xy],
            std=[float(v) for v in stats.std],
        ),
        lsq=TabletFit(
            x=x if setup.method == "lsq" else float(fit_xy[0] - probe_xy[0]),
            y=y if setup.method == "lsq" else float(fit_xy[1] - probe_xy[1]),
            std=[float(v) for v in fit_std],
            residual_rms=residual,
            n=sum(f.n_configurations for f in fits),
            per_turn=[[f.x, f.y, f.std_x, f.std_y, f.residual_rms] for f in fits],
            psi=[f.psi for f in fits],
        ),
        tablet_zero=T_m_D,
        misalignment=None if misalignment is None else list(misalignment),
        readings=list(readings),
        settings=TabletSettings(
            repeats=setup.repeats,
            move=setup.move,
            angle=setup.angle,
            extra=setup.extra,
            spread=setup.spread,
            turn_probe=setup.turn,
            hover=setup.hover,
            speed=setup.speed,
            face_shift=None if setup.face_touch is None else setup.face_shift,
        ),
        gates=passed,
        motion_time=motion_time,
        compute_time=compute_time,
    )
    return Correction("tablet_tcf", {setup.tool: T_new}, reason, result)


__all__ = [
    "FaceTouch",
    "TabletClosedForm",
    "TabletConfig",
    "TabletFit",
    "TabletSample",
    "TabletSettings",
    "TabletSetup",
    "TabletTcfResult",
    "tablet_correction",
]

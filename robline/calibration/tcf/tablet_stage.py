"""`tablet_tcf`: calibrate an axisymmetric tool's TCF (x, y) with a digitizing tablet and a
stylus probe on the tool (paper eqs. 12-23, docs/calibration.md, tablet_tcf).

The tool frame is taken parallel to the flange (the paper); only the origin's x, y are
measured (z is the `tcf_z` stage's). The stylus is a probe tool mounted on the tool
(`mounted_on`), its nominal offset from the tool's TCF in the database. The stage plans
from the live database: configuration 1 with the stylus `hover` above the tablet frame
D's origin, 2 = 1 moved by `move` along the flange X, 3 = turned by `angle` about the
vertical through the stylus; `extra` further turns spread over `spread` with the stylus at
varied points, for the fit only. Every configuration is reachable and keeps the stylus over
the active area (the tablet fixture's footprint less `edge_margin`) before any motion.

With `turn_probe` (default on) the whole set runs twice, the probe turned 180° on its
interface in between (a real cell asks the operator): the two stylus TCFs straddle the
tool axis by the interface misalignment, and their mean is the axis (the paper's advice).
Each repeat is solved in closed form (`tcf_math.tool_tcf`; a row of the paper's Table II
is the mean of the two probe turns), each half by least squares over the readings at the
tablet point (configurations 1, 3 and the extras, which only turn about it), the tablet's
direction from the moves 1 -> 2 (`robline.calibration.tcf.tablet_fit`: a tablet's distortion
changes over a 20 mm move by more than the fit's noise).
The sign between D's normal and the flange Z comes from the database. `tablet_zero` in
the correction's data is where the calibrated robot sees the point the tablet reads as
(0, 0), at the stylus's plane (`hover` above the face), with D's axes as fitted: a pose to
send the tool to, located at configuration 1's orientation. It is not the frame D itself
(the tablet's own distortion shifts its zero). Units [m], [rad].
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from robline.calibration.base import CalibrationStage, Correction, StageContext
from robline.calibration.gates import RobotScale
from robline.calibration.moves import (
    APPROACH,
    TOUCH_SPEED,
    Mover,
    check_chain,
    check_turn,
    count_chain,
    count_touch,
    extra_turns,
    flange_height,
    guarded_touch,
    solve,
    touch_span,
    turn_about,
)
from robline.calibration.options import Gates, StageOptions
from robline.calibration.tcf.closed_form import MAX_TILT, MIN_MOVE, MIN_ROTATION, check_triple
from robline.calibration.tcf.tablet_result import (
    FaceTouch,
    TabletConfig,
    TabletSample,
    TabletSetup,
    tablet_correction,
)
from robline.errors import CalibrationError, TabletError
from robline.geometry import se3
from robline.plan.targets import lift, tcf_on_target
from robline.tolerances import PROBE_AXIS_TOL, TABLET_AREA_TOL

OPTIONS = (
    "tool",
    "probe",
    "tablet",
    "repeats",
    "move",
    "angle",
    "extra",
    "spread",
    "turn_probe",
    "hover",
    "touch",
    "edge_margin",
    "method",
    "speed",
    "max_std",
    "max_fit_std",
    "max_change",
    "max_residual",
)
#: Table II's scatter is 0.035 mm; the change and residual gates as for the camera
DEFAULT_GATES = Gates(
    std_xy=0.05e-3, std_theta=math.pi, change_xy=2.0e-3, change_theta=math.pi, residual=1.0e-3
)
DEFAULT_MOVE = 20e-3
DEFAULT_ANGLE = math.radians(90.0)
DEFAULT_EXTRA = 20  #: per probe turn: 2 x (30 + 20) readings
#: the stage's moves are turns about the stylus point and 20 mm steps: at 80 % of the joint
#: limits both probe turns take about 40 s of motion (the paper: under a minute)
DEFAULT_SPEED = 0.8
DEFAULT_HOVER = 2e-3  #: the stylus centre above the face (a tablet reads a few mm up) [m]
DEFAULT_EDGE = 10e-3  #: the stylus kept this far inside the fixture's footprint [m]
#: the fit needs this many readings at the tablet point per probe turn (x, y, t1, t2)
MIN_POINT_READINGS = 3


def _names(opts: StageOptions, context: StageContext) -> tuple[str, str, str]:
    tools = context.robot.tools
    probes = {n: t.params.get("mounted_on") for n, t in tools.items() if t.kind == "probe"}
    hosts = sorted({h for h in probes.values() if h})
    tool = opts.name("tool", hosts[0] if len(hosts) == 1 else None)
    if tool is None:
        raise CalibrationError(
            f"tablet_tcf: name the tool with `tool:` (tools carrying a probe: "
            f"{', '.join(hosts) or 'none'})"
        )
    if tool not in tools:
        raise CalibrationError(
            f"tablet_tcf: the cell has no tool {tool!r} (tools carrying a "
            f"probe: {', '.join(hosts) or 'none'})"
        )
    mine = [n for n, h in probes.items() if h == tool]
    probe = opts.name("probe", mine[0] if len(mine) == 1 else None)
    if probe is None or probe not in mine:
        raise CalibrationError(
            f"tablet_tcf: {tool!r} carries no stylus probe"
            + (f" {probe!r}" if probe else "")
            + " (probes mounted on it: "
            f"{', '.join(mine) or 'none'}; a probe tool has `mounted_on`)"
        )
    frames = context.db.frames()
    devices = [n for n, f in frames.items() if f.attrs.get("device") == "tablet"]
    tablet = opts.name("tablet", devices[0] if len(devices) == 1 else None)
    if tablet is None or tablet not in devices:
        raise CalibrationError(
            f"tablet_tcf: name the tablet frame with `tablet:` (frames with "
            f"`device: tablet`: {', '.join(devices) or 'none'})"
        )
    return tool, probe, tablet


def _area(context: StageContext, tablet: str, edge: float) -> tuple[np.ndarray, float, float]:
    """The active area: `T_D_fixture` and the half sizes (x, y) of the usable footprint [m]."""
    db = context.db
    fixture = db.frame(tablet).parent or ""
    shape = db.frames()[fixture].attrs.get("shape") if fixture in db.frames() else None
    if not isinstance(shape, dict) or "box" not in shape:
        raise CalibrationError(
            f"tablet_tcf: the tablet frame {tablet!r} must hang on a fixture "
            f"with a box shape (its footprint is the active area)"
        )
    sx, sy = (float(v) / 2 - edge for v in shape["box"][:2])
    if min(sx, sy) <= 0:
        raise CalibrationError(f"tablet_tcf: an edge margin of {edge * 1e3:g} mm leaves no area")
    return se3.inv(db.resolve(fixture, tablet)), sx, sy


def z_calibrated(context: StageContext, tool: str) -> bool:
    """Whether a tcf_z run wrote `tool`'s z (so the robot's height error at the cell's
    calibration site is in it, and the stylus can hover at `hover` without a touch-off)."""
    return any((rev.data or {}).get("stage") == "tcf_z" for rev in context.db.history(tool))


def _face_touch(context: StageContext, probe: str, T_m_D: np.ndarray, q: np.ndarray) -> FaceTouch:
    """The guarded move of the stylus onto the face at D's origin (`CLEARANCE` above to
    `OVERTRAVEL` below, scaled by the robot's accuracy), planned from `q`."""
    robot = context.robot
    T_top, T_bottom = touch_span(robot, tcf_on_target(T_m_D))
    q_top = solve(robot, T_top, probe, q, "the touch-off above the tablet")
    solve(robot, T_bottom, probe, q_top, "the touch-off on the tablet")
    h0 = flange_height(robot.robot.fk(q_top)[:3, :3], robot.T_e_tcf(probe), T_m_D[:3, 2])
    return FaceTouch(q_top, T_top, T_bottom, h0)


def plan_tablet(
    options: Mapping[str, Any], context: StageContext, face_shift: float | None = None
) -> TabletSetup:
    """Check the options and plan every configuration (no motion). `face_shift` [m]: the
    face found by the touch-off this far above the database's (None: not yet touched; with
    `touch` the touch-off is planned first)."""
    opts = StageOptions("tablet_tcf", options, OPTIONS)
    tool, probe, tablet = _names(opts, context)
    robot = context.robot
    T_e_tool = robot.T_e_tcf(tool)
    if T_e_tool[2, 2] < math.cos(MAX_TILT) and -T_e_tool[2, 2] < math.cos(MAX_TILT):
        raise CalibrationError(
            f"tablet_tcf: the TCF Z of {tool!r} must be parallel to the "
            f"flange Z (an axisymmetric tool, the paper's assumption)"
        )
    T_tool_probe = se3.inv(T_e_tool) @ robot.T_e_tcf(probe)
    if np.hypot(*T_tool_probe[:2, 3]) > PROBE_AXIS_TOL:
        raise CalibrationError(
            f"tablet_tcf: the probe {probe!r} is "
            f"{np.hypot(*T_tool_probe[:2, 3]) * 1e3:.3f} mm off the axis of "
            f"{tool!r} in the database; the 180° turn averages out only a "
            "probe on the tool's axis"
        )
    move = opts.quantity("move", DEFAULT_MOVE, "length", MIN_MOVE, 0.1)
    angle = opts.quantity("angle", DEFAULT_ANGLE, "angle", -math.pi, math.pi)
    check_turn("tablet_tcf", angle, MIN_ROTATION)
    repeats = opts.integer("repeats", 10, 1, 1000)
    extra = opts.integer("extra", DEFAULT_EXTRA, 0, 1000)
    if 2 * repeats + extra < MIN_POINT_READINGS:
        raise CalibrationError(
            f"tablet_tcf: {repeats} repeat(s) and {extra} extra "
            f"configuration(s) give {2 * repeats + extra} readings at the "
            f"tablet point; the fit needs {MIN_POINT_READINGS}: raise `extra`"
        )
    spread = opts.quantity("spread", abs(angle), "angle", 0.0, 2 * math.pi)
    turn = opts.boolean("turn_probe", True)
    hover = opts.quantity("hover", DEFAULT_HOVER, "length", 0.0, 0.02)
    touch_opt = opts.raw.get("touch", "auto")
    if touch_opt not in ("auto", True, False):
        raise CalibrationError(
            f"tablet_tcf: option 'touch' must be auto, true or false, found {touch_opt!r}"
        )
    touch = not z_calibrated(context, tool) if touch_opt == "auto" else bool(touch_opt)
    edge = opts.quantity("edge_margin", DEFAULT_EDGE, "length", 0.0, 0.1)
    method = opts.choice("method", "lsq", ("lsq", "closed_form"))
    speed = opts.percent("speed", DEFAULT_SPEED)
    gates = opts.gates(RobotScale.of(context.robot).gates(DEFAULT_GATES))
    T_D_fix, ax, ay = _area(context, tablet, edge)

    T_m_D = robot.T_m_frame(tablet)
    face = None
    if touch and face_shift is None:
        face = _face_touch(context, probe, T_m_D, context.q)
    T_m_face = T_m_D @ se3.trans(0.0, 0.0, face_shift or 0.0)  # the face as found
    T_c = lift(tcf_on_target(T_m_face), hover)  # the stylus over D's origin, Z into the face
    q_approach = solve(
        robot,
        lift(T_c, APPROACH),
        probe,
        context.q if face is None else face.q_top,
        "the approach above the tablet",
    )
    q1 = solve(robot, T_c, probe, q_approach, "configuration 1")
    T_e_probe = robot.T_e_tcf(probe)
    q2 = solve(
        robot,
        robot.robot.fk(q1) @ se3.trans(move, 0.0, 0.0) @ T_e_probe,
        probe,
        q1,
        "configuration 2",
    )
    q3 = solve(robot, turn_about(T_c, angle) @ T_c, probe, q1, "configuration 3")
    check_triple([robot.robot.fk(q) for q in (q1, q2, q3)], MIN_MOVE, MIN_ROTATION)
    configs = []
    for r in range(repeats):
        configs += [TabletConfig("1", r, q1), TabletConfig("2", r, q2), TabletConfig("3", r, q3)]
    q_prev = q3
    for k, (a, _, _) in enumerate(extra_turns(extra, spread, angle)):
        q_prev = solve(
            robot, turn_about(T_c, a) @ T_c, probe, q_prev, f"extra configuration {k + 1}"
        )
        configs.append(TabletConfig("extra", -1, q_prev))
    T_D_m = se3.inv(T_m_D)
    for c in configs:
        p = T_D_fix @ T_D_m @ (robot.robot.fk(c.q) @ T_e_probe)[:, 3]
        over = max(abs(p[0]) - ax, abs(p[1]) - ay)
        if over > TABLET_AREA_TOL:
            raise CalibrationError(
                f"tablet_tcf: at configuration {c.role} the stylus would be "
                f"{over * 1e3:.3f} mm beyond the active area (edge margin "
                f"{edge * 1e3:g} mm): shorten `move`"
            )
    z_sign = 1 if float(T_m_D[:3, 2] @ robot.robot.fk(q1)[:3, 2]) > 0 else -1
    q_retract = solve(
        robot,
        lift(robot.fk_tcf(configs[-1].q, probe), APPROACH),
        probe,
        configs[-1].q,
        "the retract above the tablet",
    )
    return TabletSetup(
        tool,
        probe,
        tablet,
        T_e_tool,
        T_tool_probe,
        z_sign,
        method,
        gates,
        repeats,
        move,
        angle,
        extra,
        spread,
        turn,
        hover,
        speed,
        q_approach,
        q_retract,
        configs,
        face,
        face_shift or 0.0,
    )


def _check_moves(context: StageContext, setup: TabletSetup, q0: np.ndarray | None = None) -> None:
    """Collision-check every planned move from `q0` (default `context.q`); the touch-off
    line is meant to touch and is not."""
    face = (
        []
        if setup.face_touch is None
        else [(setup.face_touch.q_top, "the touch-off above the tablet")]
    )
    check_chain(
        context,
        face
        + [(setup.q_approach, "the approach above the tablet")]
        + [(c.q, f"configuration {c.role}") for c in setup.configs]
        + [(setup.q_retract, "the retract above the tablet")],
        setup.speed,
        q0,
    )


def _find_face(
    setup: TabletSetup, options: Mapping[str, Any], context: StageContext, mover: Mover
) -> TabletSetup:
    """Touch the face with the stylus, then plan the configurations above the face as
    found (checked from the touch-off's start)."""
    face = setup.face_touch
    assert face is not None
    mover.go(face.q_top, "the touch-off above the tablet")
    q = guarded_touch(
        mover,
        setup.probe,
        face.T_top,
        face.T_bottom,
        TOUCH_SPEED,
        "tablet_tcf: the touch-off on the tablet",
        "raise the robot's `pose_accuracy` in the cell file, or run tcf_z first",
    )
    T_m_D = context.robot.T_m_frame(setup.tablet)
    h = float(T_m_D[:3, 2] @ (context.robot.robot.fk(q)[:3, 3] - T_m_D[:3, 3]))
    mover.go(face.q_top, "the touch-off above the tablet")
    found = plan_tablet(options, replace(context, q=face.q_top), h - face.h0)
    _check_moves(context, found, face.q_top)
    return replace(found, face_touch=face)


class TabletTcfStage(CalibrationStage):
    """The tablet TCF stage (module docstring)."""

    name = "tablet_tcf"

    def check(self, options: Mapping[str, Any], context: StageContext) -> np.ndarray:
        setup = plan_tablet(options, context)
        _check_moves(context, setup)
        if setup.face_touch is not None:
            f = setup.face_touch
            count_touch(
                context, setup.probe, f.T_top, f.T_bottom, f.q_top, TOUCH_SPEED, setup.speed
            )
        if setup.turn:  # the configurations again with the probe turned half a turn
            chain = [(setup.q_approach, "the approach above the tablet")]
            chain += [(c.q, f"configuration {c.role}") for c in setup.configs]
            chain += [(setup.q_retract, "the retract above the tablet")]
            count_chain(context, chain, setup.speed, setup.q_retract, 1)
        return setup.q_retract

    def run(self, options: Mapping[str, Any], context: StageContext) -> Correction:
        ctrl = context.running("tablet_tcf")
        t_start = time.perf_counter()
        setup = plan_tablet(options, context)  # planned once, checked before any motion
        _check_moves(context, setup)
        robot = context.robot
        tablet = context.tablet("tablet_tcf", setup.tablet)
        if tablet.probe != setup.probe or tablet.frame != setup.tablet:
            raise CalibrationError(
                f"tablet_tcf: the tablet reads the probe {tablet.probe!r} in "
                f"{tablet.frame!r}, not {setup.probe!r} in {setup.tablet!r}"
            )
        if setup.hover > tablet.reading_height:
            raise CalibrationError(
                f"tablet_tcf: a hover of {setup.hover * 1e3:g} mm is above the "
                f"tablet's reading height {tablet.reading_height * 1e3:g} mm "
                f"(by {(setup.hover - tablet.reading_height) * 1e3:g} mm): "
                "lower `hover`; nothing moved"
            )
        mover = Mover(robot, ctrl, setup.speed, context.check_path, context.progress)
        if setup.face_touch is not None:
            setup = _find_face(setup, options, context, mover)
        readings: list[TabletSample] = []
        halves = (0.0, math.pi) if setup.turn else (0.0,)
        try:
            for half, turn in enumerate(halves):
                if abs(tablet.probe_angle - turn) > 1e-9:
                    tablet.turn_probe(turn)
                mover.go(setup.q_approach, "the approach above the tablet")
                for c in setup.configs:
                    mover.go(c.q, f"configuration {c.role}")
                    r = tablet.read()
                    q = ctrl.joints()
                    readings.append(
                        TabletSample(c.role, c.repeat, half, q, (r.x, r.y), robot.robot.fk(q))
                    )
                mover.go(setup.q_retract, "the retract above the tablet")
            if setup.turn:
                tablet.turn_probe(0.0)
        except TabletError as exc:
            raise CalibrationError(f"tablet_tcf: {exc}; nothing was changed") from exc
        return tablet_correction(setup, readings, mover.motion_time, time.perf_counter() - t_start)


__all__ = ["TabletTcfStage", "plan_tablet"]

"""`tcf_z`: the TCF Z distances by touch-off and focus (the paper's steps 1-5 for Z_cam).

1. Z_vac: the touch tool (a vacuum gripper) comes down slowly on a surface beside the
   calibration dot (`at`, `offset`) in a guarded move (`Controller.touch`) until its contact
   switch trips, `repeats` times. At each trip the flange height above the surface (nominal
   FK, the surface from the database) along the surface normal is Z_LJF1, and the tool's
   TCF z is what puts the TCF on the surface there. It is relative to the robot as it
   stands at the site: a height error of the robot there is absorbed, as in the paper's
   later board touch-offs. `z_vac` given (a caliper measurement, mm) is written as it is;
   the touch-off then only gives Z_LJF1 for the camera (none at all with `camera: none`).
2. Z_cam: the camera over the dot scans heights over `focus_range` by `focus_step`,
   centred (by whole steps) where the touch-offs put the object plane: a robot that stands
   3 mm low at the touch point stands about as low over the dot 15 mm away. The
   height of best focus (`robline.calibration.tcf.focus`: the symmetry centre of the blur
   curve) is Z_LJF2, and Z_cam = Z_vac + Z_LJF2 - Z_LJF1 (the paper's step 5).

The correction changes the z of both TCFs (x, y and the rotation kept). Gates: the
touches' population standard deviation (`max_std_z`), the change of each z from the
database (`max_change_z`), the focus curve's mismatch against its mirror image
(`max_focus_mismatch`, px²). Units [m].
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
    SPEED_SCALE,
    TOUCH_SPEED,
    Mover,
    check_chain,
    count_touch,
    flange_height,
    guarded_touch,
    solve,
    touch_depths,
)
from robline.calibration.options import StageOptions
from robline.calibration.tcf.camera_stage import previous_dot
from robline.calibration.tcf.focus import blur_measure
from robline.calibration.tcf.z_result import ZSetup, z_correction
from robline.errors import CalibrationError, DotAtBorderError, RoblineError
from robline.geometry import se3
from robline.plan.targets import lift, tcf_on_target
from robline.sensors.camera import CameraModel
from robline.trajectory.line import plan_line_move

OPTIONS = (
    "tool",
    "camera",
    "at",
    "offset",
    "repeats",
    "z_vac",
    "clearance",
    "overtravel",
    "touch_speed",
    "focus_range",
    "focus_step",
    "speed",
    "max_std_z",
    "max_change_z",
    "max_focus_mismatch",
)
DEFAULT_OFFSET = (15e-3, 0.0)  #: the touch point beside the dot, in the dot frame [m]
FOCUS_RANGE = 6e-3  #: the focus scan covers +- this about the nominal object plane [m]
FOCUS_STEP = 0.5e-3  #: [m]
DEFAULT_REPEATS = 5  #: touch-offs
#: gate: the touch-offs' population standard deviation [m] (scaled by the repeatability)
MAX_STD_Z = 0.02e-3
#: gate: a TCF z's change (a robot's height error is absorbed) [m] (scaled by the accuracy)
MAX_CHANGE_Z = 3e-3
MAX_FOCUS_MISMATCH = 5.0  #: gate: the focus curve against its mirror image, RMS [px²]


def _tools(opts: StageOptions, context: StageContext) -> tuple[str, str | None]:
    tools = context.robot.tools
    vac = [n for n, t in tools.items() if t.kind == "vacuum"]
    tool = opts.name("tool", vac[0] if len(vac) == 1 else None)
    if tool is None:
        raise CalibrationError(
            f"tcf_z: name the touch tool with `tool:` (vacuum tools: {', '.join(vac) or 'none'})"
        )
    if tool not in tools or tools[tool].kind not in ("vacuum", "probe"):
        what = f"a {tools[tool].kind}" if tool in tools else "not a tool of the cell"
        raise CalibrationError(
            f"tcf_z: {tool!r} is {what}: it cannot touch off (vacuum tools: "
            f"{', '.join(vac) or 'none'})"
        )
    cams = [n for n, t in tools.items() if t.kind == "camera"]
    cam = opts.raw.get("camera", cams[0] if len(cams) == 1 else None)
    if cam in (None, False, "none"):
        return tool, None
    if cam not in cams:
        raise CalibrationError(
            f"tcf_z: {cam!r} is not a camera of the cell (cameras: "
            f"{', '.join(cams) or 'none'}; `camera: none` skips Z_cam)"
        )
    return tool, str(cam)


def plan_z(options: Mapping[str, Any], context: StageContext) -> ZSetup:
    """Check the options and plan the touch-offs and the focus scan (no motion)."""
    opts = StageOptions("tcf_z", options, OPTIONS)
    tool, cam = _tools(opts, context)
    frames = context.db.frames()
    at = opts.name("at", "cal_dot" if "cal_dot" in frames else None)
    if at is None or at not in frames:
        raise CalibrationError("tcf_z: name the frame on the surface to touch with `at:`")
    off = opts.raw.get("offset", [v * 1e3 for v in DEFAULT_OFFSET])
    if not isinstance(off, (list, tuple)) or len(off) != 2:
        raise CalibrationError(f"tcf_z: option 'offset' must be [x, y] in mm, found {off!r}")
    off = [
        StageOptions("tcf_z: offset", {"v": v}, ("v",)).quantity("v", 0.0, "length", -0.5, 0.5)
        for v in off
    ]
    repeats = opts.integer("repeats", DEFAULT_REPEATS, 1, 100)
    z_vac = opts.quantity("z_vac", math.nan, "length", 1e-3, 1.0) if "z_vac" in opts.raw else None
    scale = RobotScale.of(context.robot)  # the search and the gates scale with the robot
    clearance0, overtravel0 = touch_depths(context.robot)
    clearance = opts.quantity("clearance", clearance0, "length", 0.5e-3, 0.05)
    overtravel = opts.quantity("overtravel", overtravel0, "length", 0.1e-3, 0.05)
    touch_speed = opts.quantity("touch_speed", TOUCH_SPEED, "length", 0.1e-3, 0.05)
    focus_range = opts.quantity("focus_range", FOCUS_RANGE, "length", 1e-3, 0.05)
    focus_step = opts.quantity("focus_step", FOCUS_STEP, "length", 0.05e-3, 5e-3)
    if focus_range / focus_step < 4:
        raise CalibrationError(
            f"tcf_z: a focus range of {focus_range * 1e3:g} mm in steps of "
            f"{focus_step * 1e3:g} mm gives too few heights (at least 4 "
            "each side)"
        )
    speed = opts.percent("speed", SPEED_SCALE)
    gates = (
        opts.quantity("max_std_z", MAX_STD_Z * scale.repeatability, "length", 0.0, 0.01),
        opts.quantity("max_change_z", MAX_CHANGE_Z * scale.accuracy, "length", 0.0, 0.05),
        opts.number("max_focus_mismatch", MAX_FOCUS_MISMATCH, 0.0, 1e3),
    )
    robot = context.robot
    T_m_at = robot.T_m_frame(at)
    T_m_touch = T_m_at @ se3.trans(off[0], off[1], 0.0)
    T_on = tcf_on_target(T_m_touch)
    T_top, T_bottom = lift(T_on, clearance), lift(T_on, -overtravel)
    focus_q: list[np.ndarray] = []
    dzs: list[float] = []
    q_top = context.q
    touch = z_vac is None or cam is not None  # Z_LJF1 is needed for Z_vac or for Z_cam
    if touch:
        q_top = solve(robot, T_top, tool, context.q, "the touch-off start")
        try:  # the guarded line itself, reachable and without a branch flip
            plan_line_move(
                robot.solver,
                T_top,
                T_bottom,
                robot.T_e_tcf(tool),
                q_top,
                robot.robot.limits,
                touch_speed,
            )
        except RoblineError as exc:
            raise CalibrationError(f"tcf_z: the touch-off line cannot be planned: {exc}") from exc
    T_c = None
    if cam is not None:
        T_dot = T_m_at.copy()
        dot = previous_dot(context, cam, at)
        if dot is not None:
            T_dot[:2, 3] = dot
        T_c = tcf_on_target(T_dot)
        n = round(focus_range / focus_step)
        dzs = [k * focus_step for k in range(-n, n + 1)]
        focus_q = _focus_joints(robot, cam, T_c, dzs, q_top)
    q_retract = context.q if not touch else _retract(robot, focus_q, q_top, cam or tool, tool)
    return ZSetup(
        tool,
        cam,
        at,
        T_m_touch[:3, 3].copy(),
        T_m_touch[:3, 2].copy(),
        repeats,
        z_vac,
        touch,
        speed,
        touch_speed,
        gates,
        T_top,
        T_bottom,
        q_top,
        focus_q,
        dzs,
        q_retract,
        T_c,
    )


def _focus_joints(
    robot: Any, cam: str, T_c: np.ndarray, dzs: list[float], q: np.ndarray
) -> list[np.ndarray]:
    """The joints of the focus scan: the camera's TCF `dz` [m] above `T_c` for each `dz`,
    from the approach above the dot, each seeded by the last."""
    q = solve(robot, lift(T_c, APPROACH), cam, q, "the camera above the dot")
    out = []
    for dz in dzs:
        q = solve(robot, lift(T_c, dz), cam, q, f"the focus height {dz * 1e3:+.2f} mm")
        out.append(q)
    return out


def _retract(
    robot: Any, focus_q: list[np.ndarray], q_top: np.ndarray, cam: str, tool: str
) -> np.ndarray:
    """`APPROACH` above where the stage ends: the last focus height, else the touch-off."""
    q_end, end_tool = (focus_q[-1], cam) if focus_q else (q_top, tool)
    return solve(
        robot, lift(robot.fk_tcf(q_end, end_tool), APPROACH), end_tool, q_end, "the retract"
    )


def centred_scan(s: ZSetup, context: StageContext, heights: list[float]) -> ZSetup:
    """The focus scan moved by whole steps to where the touch-offs put the object plane:
    the flange found the surface `mean(heights)` above it where the database's TCF z puts
    it at a height h0, so the robot stands that much off in height there, and the camera's
    best focus is that much off too (the robot's height error at the dot, 15 mm from the
    touch point). Unchanged without a camera, touches, or a shift of a step."""
    if s.camera is None or s.T_focus is None or not heights or len(s.focus_dz) < 2:
        return s
    robot = context.robot
    h0 = flange_height(robot.robot.fk(s.q_top)[:3, :3], robot.T_e_tcf(s.tool), s.normal)
    step = s.focus_dz[1] - s.focus_dz[0]
    k = round((float(np.mean(heights)) - h0) / step)
    if k == 0:
        return s
    dzs = [dz + k * step for dz in s.focus_dz]
    focus_q = _focus_joints(robot, s.camera, s.T_focus, dzs, s.q_top)
    q_retract = _retract(robot, focus_q, s.q_top, s.camera, s.tool)
    out = replace(s, focus_dz=dzs, focus_q=focus_q, q_retract=q_retract)
    check_chain(
        context,
        [*((q, "a focus height") for q in focus_q), (q_retract, "the retract")],
        s.speed,
        s.q_top,
    )
    return out


class TcfZStage(CalibrationStage):
    """The TCF Z stage (module docstring)."""

    name = "tcf_z"

    def check(self, options: Mapping[str, Any], context: StageContext) -> np.ndarray:
        s = plan_z(options, context)
        _check_moves(context, s)
        if s.touch:  # the touch-offs, each tripping at the nominal surface
            count_touch(
                context, s.tool, s.T_top, s.T_bottom, s.q_top, s.touch_speed, s.speed, s.repeats
            )
        return s.q_retract

    def run(self, options: Mapping[str, Any], context: StageContext) -> Correction:
        ctrl = context.running("tcf_z")
        t_start = time.perf_counter()
        s = plan_z(options, context)
        _check_moves(context, s)
        robot = context.robot
        cam = None if s.camera is None else context.camera("tcf_z", s.camera, "; nothing moved")
        mover = Mover(robot, ctrl, s.speed, context.check_path, context.progress)
        heights = _touch_offs(s, robot, ctrl, mover) if s.touch else []
        s = centred_scan(s, context, heights)
        curve: list[float] = []
        capture = 0.0
        recentred = False
        i = 0
        while i < len(s.focus_q):  # planned only with a camera
            assert cam is not None
            mover.go(s.focus_q[i], "a focus height")
            t0 = time.perf_counter()
            image = cam.capture()
            capture += time.perf_counter() - t0
            try:
                curve.append(blur_measure(image))
            except CalibrationError as exc:
                cut = exc.__cause__
                if recentred or not isinstance(cut, DotAtBorderError):
                    raise
                # the robot a few mm off (straight after db init on a six-axis arm): the
                # scan again, over the dot's rough centre (its blur does not depend on where
                # in the image it is)
                s = _recentred(s, context, cut, ctrl.joints())
                recentred, curve, i = True, [], 0
                continue
            i += 1
        if s.touch:
            mover.go(s.q_retract, "the retract")
        return z_correction(
            s, context, heights, curve, mover.motion_time, time.perf_counter() - t_start - capture
        )


def _recentred(s: ZSetup, context: StageContext, cut: DotAtBorderError, q: np.ndarray) -> ZSetup:
    """The focus scan moved across, in the camera's axes, to where an image cut the dot
    (its rough centre), planned and checked from the joints `q` the robot is at."""
    assert s.camera is not None and s.T_focus is not None
    robot = context.robot
    model = CameraModel.from_tool(robot.tools[s.camera].params)
    x, y = model.pixel_to_vision(*cut.centre_px)
    T_focus = s.T_focus @ se3.trans(float(x), float(y), 0.0)
    focus_q = _focus_joints(robot, s.camera, T_focus, s.focus_dz, q)
    q_retract = _retract(robot, focus_q, s.q_top, s.camera, s.tool)
    check_chain(
        context,
        [*((qf, "a focus height") for qf in focus_q), (q_retract, "the retract")],
        s.speed,
        q,
    )
    return replace(s, focus_q=focus_q, q_retract=q_retract, T_focus=T_focus)


def _check_moves(context: StageContext, s: ZSetup) -> None:
    """Collision-check the joint moves; the guarded lines are meant to touch and are not."""
    chain = [(s.q_top, "the touch-off start")] if s.touch else []
    chain += [(q, "a focus height") for q in s.focus_q]
    if chain:
        check_chain(context, [*chain, (s.q_retract, "the retract")], s.speed)


def _touch_offs(s: ZSetup, robot: Any, ctrl: Any, mover: Mover) -> list[float]:
    """`repeats` guarded moves onto the surface: the flange height at each trip [m]."""
    heights = []
    mover.go(s.q_top, "the touch-off start")
    for k in range(s.repeats):
        q = guarded_touch(
            mover,
            s.tool,
            s.T_top,
            s.T_bottom,
            s.touch_speed,
            f"tcf_z: touch-off {k + 1}",
            "raise `overtravel`",
        )
        heights.append(float(s.normal @ (robot.robot.fk(q)[:3, 3] - s.p_surface)))
        mover.go(s.q_top, "the touch-off start")
    return heights


__all__ = ["TcfZStage", "plan_z"]

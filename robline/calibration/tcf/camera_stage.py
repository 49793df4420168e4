"""`camera_tcf`: calibrate a camera's TCF (x, y, theta) against a fixed dot (paper eqs. 5-11).

The stage plans from the live database (the camera's TCF as it has it, the dot's frame):

- locate: the camera's TCF over the dot (object plane on the dot; where the last run
  located it, if the TCF is still that run's: then the dot is centred); its image tells
  where the robot sees it, and every later configuration is planned around that point
  (so a nominal robot error of millimetres still leaves the dot well inside the view);
- per repeat, the paper's three configurations: 1 with the dot half the move to one side
  of the image centre, 2 = 1 moved by `move` along the flange X (the dot crosses the
  image), 3 = turned by `angle` about the vertical through the dot, the dot at the image
  centre (the flange turns about its own Z; the centre leaves the most room for the
  robot's error to change with the turn);
- `extra` further configurations (default 45) turned about the dot by angles spread
  from 0 to `spread` (default: `angle`, so between configurations 1 and 3), the dot at
  varied image positions, for the least-squares fit only. A wider spread conditions
  x, y better, but on an uncompensated robot the arm's error changes as it turns about
  the dot, and a TCF fitted over many turns fits none of them: kept within the paper's
  set-up, the fitted TCF and dot agree with the robot at the orientations calibrated.

Before any motion: every configuration is reachable, the set-up is not degenerate
(move, turn; `tcf_math.check_triple`) and the dot is predicted inside the view with
`view_margin` to spare. Each repeat is solved in closed form (`tcf_math.camera_tcf`);
all configurations of all repeats together by least squares (`tcf_lsq.fit_camera_tcf`,
with uncertainties). `method` picks what is written (default `lsq`; `pose`: the whole
pose from a dot pattern in tilted views on a six-axis arm, `pose_plan`); the gates
(`robline.calibration.gates`) accept or reject it. z is not measured here (the
`tcf_z` stage's job): the database's z is kept. The dot is located (`dot_m` in the
correction's data) where the written TCF puts it at configuration 1's orientation; a later
run starts there, and a task that wants the camera over the dot commands it there. On a
robot with kinematic errors the fit's own dot is a compromise over every turn and no
orientation sees it there. Units [m], [rad].
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from robline.calibration.base import CalibrationStage, Correction, StageContext
from robline.calibration.gates import RobotScale
from robline.calibration.moves import (
    APPROACH,
    SPEED_SCALE,
    Mover,
    check_chain,
    check_turn,
    extra_turns,
    solve,
    turn_about,
)
from robline.calibration.options import Gates, StageOptions
from robline.calibration.tcf.camera_result import (
    CameraReading,
    CameraSetup,
    Config,
    camera_correction,
)
from robline.calibration.tcf.closed_form import MAX_TILT, MIN_MOVE, MIN_ROTATION, check_triple
from robline.calibration.tcf.pose_stage import check_pose, run_pose
from robline.errors import CalibrationError, CameraError, DotAtBorderError
from robline.geometry import se3
from robline.plan.targets import lift, tcf_on_target
from robline.sensors.camera import CameraModel, find_dot
from robline.tolerances import DIRECTION_TINY, VIEW_TOL

OPTIONS = (
    "tool",
    "dot",
    "repeats",
    "move",
    "angle",
    "extra",
    "spread",
    "method",
    "speed",
    "view_margin",
    "max_std",
    "max_fit_std",
    "max_change",
    "max_residual",
)
#: the repeats' scatter well above Table I's; a change a robot's own error can explain (the
#: TCF absorbs the robot's local error, a wrist zero offset shows in theta); a residual
#: (RMS) that only a gross fault gives (a wrong dot, a camera that slipped): on an
#: uncompensated robot the residual is the change of its error over the set-up, 0.01-0.8
#: mm on the virtual SCARA (20 seeds), about 0.009 mm (the noise) on an accurate one
DEFAULT_GATES = Gates(
    std_xy=0.02e-3,
    std_theta=math.radians(0.2),
    change_xy=2.0e-3,
    change_theta=math.radians(2.0),
    residual=1.0e-3,
)
DEFAULT_ANGLE = math.radians(120.0)
DEFAULT_VIEW_MARGIN = 1.5e-3  #: clearance of the predicted dot centre from the border [m]
DEFAULT_REPEATS = 10
MAX_MOVE = 20e-3
DEFAULT_MOVE = 8e-3  #: the move 1 -> 2 when the view allows it [m]
DEFAULT_EXTRA = 45  #: extra configurations for the fit: with 10 repeats, 76 in all
#: the extras put the dot within this fraction of the usable view (room for the robot's
#: error to change as the arm turns about the dot)
EXTRA_FILL = 0.6


def _camera(opts: StageOptions, context: StageContext) -> str:
    tools = context.robot.tools
    cams = [n for n, t in tools.items() if t.kind == "camera"]
    tool = opts.name("tool", cams[0] if len(cams) == 1 else None)
    if tool is None:
        raise CalibrationError(
            f"camera_tcf: name the camera with `tool:` (cameras: {', '.join(cams) or 'none'})"
        )
    if tool not in tools or tools[tool].kind != "camera":
        raise CalibrationError(
            f"camera_tcf: {tool!r} is not a camera tool of the cell "
            f"(cameras: {', '.join(cams) or 'none'})"
        )
    return tool


def _dot(opts: StageOptions, context: StageContext) -> str:
    frames = context.db.frames()
    default = "cal_dot" if "cal_dot" in frames else None
    dot = opts.name("dot", default)
    if dot is None:
        raise CalibrationError(
            "camera_tcf: name the calibration dot with `dot:` (a frame of kind feature)"
        )
    if dot not in frames:
        raise CalibrationError(f"camera_tcf: the cell has no frame {dot!r}")
    if frames[dot].kind != "feature":
        raise CalibrationError(
            f"camera_tcf: {dot!r} is a {frames[dot].kind}, not a feature "
            "(the dot the camera looks at)"
        )
    return dot


def _halves(model: CameraModel, margin: float) -> tuple[float, float]:
    """Half the view the dot centre may use, along X_v and Y_v [m]."""
    sx, sy = model.pixel_size_xy
    w, h = model.image_size
    return (w - 1) / 2 * sx - margin, (h - 1) / 2 * sy - margin


def previous_dot(context: StageContext, tool: str, dot: str) -> tuple[float, float] | None:
    """Where the last accepted camera_tcf run of `tool` on `dot` located the dot in m
    (x, y) [m], if the camera's TCF x, y, theta are still the ones it wrote (a later
    tcf_z run changes only z); else None."""
    for rev in reversed(context.db.history(tool)):
        data = rev.data or {}
        if data.get("stage") == "tcf_z":
            continue
        if data.get("stage") != "camera_tcf" or data.get("dot") != dot:
            return None  # a later manual or other change: start from the database's dot
        dot_m = data.get("dot_m")
        return None if dot_m is None else (float(dot_m[0]), float(dot_m[1]))
    return None


def plan_camera(
    options: Mapping[str, Any], context: StageContext, dot_xy: tuple[float, float] | None = None
) -> CameraSetup:
    """Check the options and plan every configuration (no motion). `dot_xy` [m]: where
    the robot has seen the dot in m (x, y), replacing the database's x, y."""
    opts = StageOptions("camera_tcf", options, OPTIONS)
    tool, dot = _camera(opts, context), _dot(opts, context)
    robot = context.robot
    T_e_v = robot.T_e_tcf(tool)
    zz = float(T_e_v[2, 2])
    if abs(zz) < math.cos(MAX_TILT):
        raise CalibrationError(
            f"camera_tcf: the TCF Z of {tool!r} is "
            f"{math.degrees(math.acos(min(1.0, abs(zz)))):.3f}° "
            f"from the flange Z; the method needs them parallel (at most "
            f"{math.degrees(MAX_TILT):.2f}°)"
        )
    z_sign = 1 if zz > 0 else -1
    model = CameraModel.from_tool(robot.tools[tool].params)
    margin = opts.quantity("view_margin", DEFAULT_VIEW_MARGIN, "length", 0.0, 0.05)
    hx, hy = _halves(model, margin)
    if hx <= 0 or hy <= 0:
        raise CalibrationError(
            f"camera_tcf: a view margin of {margin * 1e3:.2f} mm leaves no "
            f"room in the {model.field_of_view[0] * 1e3:.1f} x "
            f"{model.field_of_view[1] * 1e3:.1f} mm view"
        )
    R_e_v = T_e_v[:3, :3]
    w = -R_e_v[0, :2]  # the dot's image motion per unit flange move along X_e, in v
    w = w / max(np.linalg.norm(w), DIRECTION_TINY)
    fit = 2.0 * min(hx / max(abs(w[0]), DIRECTION_TINY), hy / max(abs(w[1]), DIRECTION_TINY))
    move = opts.quantity("move", min(fit, DEFAULT_MOVE), "length", MIN_MOVE, MAX_MOVE)
    if move > fit + VIEW_TOL:
        raise CalibrationError(
            f"camera_tcf: a move of {move * 1e3:.3f} mm takes the dot out "
            f"of the view (at most {fit * 1e3:.3f} mm with a view margin of "
            f"{margin * 1e3:.2f} mm): shorten `move`"
        )
    angle = opts.quantity("angle", DEFAULT_ANGLE, "angle", -math.pi, math.pi)
    check_turn("camera_tcf", angle, MIN_ROTATION)
    repeats = opts.integer("repeats", DEFAULT_REPEATS, 1, 1000)
    extra = opts.integer("extra", DEFAULT_EXTRA, 0, 1000)
    spread = opts.quantity("spread", abs(angle), "angle", 0.0, 2 * math.pi)
    method = opts.choice("method", "lsq", ("lsq", "closed_form"))
    speed = opts.percent("speed", SPEED_SCALE)
    gates = opts.gates(RobotScale.of(context.robot).gates(DEFAULT_GATES))

    T_m_dot = robot.T_m_frame(dot)
    if dot_xy is None:
        dot_xy = previous_dot(context, tool, dot)
    if dot_xy is not None:
        T_m_dot = T_m_dot.copy()
        T_m_dot[:2, 3] = dot_xy
    T_c = tcf_on_target(T_m_dot)  # the TCF on the dot, dot at the image centre
    shift = np.array([w[0], w[1], 0.0]) * move / 2
    T1 = T_c @ se3.trans(*shift)
    q_approach = solve(robot, lift(T_c, APPROACH), tool, context.q, "the approach above the dot")
    q_loc = solve(robot, T_c, tool, q_approach, "the camera over the dot")
    q1 = solve(robot, T1, tool, q_loc, "configuration 1")
    T_m_e1 = robot.robot.fk(q1)
    q2 = solve(robot, T_m_e1 @ se3.trans(move, 0.0, 0.0) @ T_e_v, tool, q1, "configuration 2")
    q3 = solve(robot, turn_about(T_c, angle) @ T_c, tool, q1, "configuration 3")
    T = [robot.robot.fk(q) for q in (q1, q2, q3)]
    check_triple(T, MIN_MOVE, MIN_ROTATION)
    configs = [Config("locate", -1, q_loc, (0.0, 0.0))]
    for r in range(repeats):
        configs += [
            Config("1", r, q1, (0.0, 0.0)),
            Config("2", r, q2, (0.0, 0.0)),
            Config("3", r, q3, (0.0, 0.0)),
        ]
    q_prev = q3
    for k, (a, radius, phi) in enumerate(extra_turns(extra, spread, angle)):
        s = EXTRA_FILL * radius * np.array([hx * math.cos(phi), hy * math.sin(phi), 0.0])
        q_prev = solve(
            robot,
            turn_about(T_c, a) @ T_c @ se3.trans(*s),
            tool,
            q_prev,
            f"extra configuration {k + 1}",
        )
        configs.append(Config("extra", -1, q_prev, (0.0, 0.0)))
    p_dot = T_m_dot[:, 3]
    out = []
    for c in configs:
        v = se3.inv(robot.robot.fk(c.q) @ T_e_v) @ p_dot
        if abs(v[0]) > hx + VIEW_TOL or abs(v[1]) > hy + VIEW_TOL:
            over = max(abs(v[0]) - hx, abs(v[1]) - hy)
            raise CalibrationError(
                f"camera_tcf: at configuration {c.role} the dot would be "
                f"{over * 1e3:.3f} mm beyond the view (margin "
                f"{margin * 1e3:.2f} mm): shorten `move` or lower "
                "`view_margin`"
            )
        out.append(Config(c.role, c.repeat, c.q, (float(v[0]), float(v[1]))))
    q_retract = solve(
        robot,
        lift(robot.fk_tcf(out[-1].q, tool), APPROACH),
        tool,
        out[-1].q,
        "the retract above the dot",
    )
    return CameraSetup(
        tool,
        dot,
        T_e_v,
        z_sign,
        model,
        method,
        gates,
        repeats,
        move,
        angle,
        extra,
        spread,
        speed,
        margin,
        q_approach,
        q_retract,
        out,
    )


class CameraTcfStage(CalibrationStage):
    """The camera TCF stage (module docstring)."""

    name = "camera_tcf"

    def check(self, options: Mapping[str, Any], context: StageContext) -> np.ndarray:
        if options.get("method") == "pose":  # the whole pose (pose_plan)
            return check_pose(options, context)
        setup = plan_camera(options, context)
        _check_moves(context, setup)
        return setup.q_retract

    def run(self, options: Mapping[str, Any], context: StageContext) -> Correction:
        if options.get("method") == "pose":
            return run_pose(options, context)
        ctrl = context.running("camera_tcf")
        t_start = time.perf_counter()
        setup = plan_camera(options, context)
        _check_moves(context, setup)
        robot = context.robot
        camera = context.camera("camera_tcf", setup.tool)
        total = len(setup.configs) + 2
        mover = Mover(robot, ctrl, setup.speed, context.check_path, context.progress, total)
        capture_time = [0.0]

        def look(role: str) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
            t0 = time.perf_counter()
            image = camera.capture()
            capture_time[0] += time.perf_counter() - t0
            try:
                m = find_dot(image)
            except CameraError as exc:
                raise CalibrationError(
                    f"camera_tcf: configuration {role}: {exc}; nothing was changed"
                ) from exc
            q = ctrl.joints()
            v = setup.model.pixel_to_vision(m.x_px, m.y_px)
            return q, robot.robot.fk(q), (float(v[0]), float(v[1]))

        first = setup
        mover.go(setup.q_approach, "the approach above the dot")
        mover.go(setup.configs[0].q, "the camera over the dot")
        try:
            q0, T0, v0 = look("locate")
        except CalibrationError as exc:
            cut = exc.__cause__
            if not isinstance(cut, DotAtBorderError):
                raise
            # the robot a few mm off (straight after db init on a six-axis arm): over the
            # dot's rough centre, and locate it again
            x, y = setup.model.pixel_to_vision(*cut.centre_px)
            q_cut = ctrl.joints()
            p = robot.robot.fk(q_cut) @ setup.T_e_v @ np.array([x, y, 0.0, 1.0])
            over = StageContext(context.db, robot, ctrl, q_cut, context.check_path)
            again = plan_camera(options, over, (float(p[0]), float(p[1])))
            check_chain(over, [(again.configs[0].q, "the camera over the dot")], setup.speed)
            mover.go(again.configs[0].q, "the camera over the dot (re-centred)")
            q0, T0, v0 = look("locate")
        p = T0 @ setup.T_e_v @ np.array([v0[0], v0[1], 0.0, 1.0])
        located = StageContext(context.db, robot, ctrl, q0, context.check_path)
        try:
            setup = plan_camera(options, located, (float(p[0]), float(p[1])))
            _check_moves(located, setup, skip=1)
        except CalibrationError as exc:
            mover.go(first.q_approach, "the approach above the dot")  # back up, then refuse
            raise CalibrationError(
                f"{exc} (after locating the dot {np.hypot(*v0) * 1e3:.3f} "
                "mm off the image centre); nothing was changed"
            ) from exc
        readings = [CameraReading("locate", -1, q0, v0, T0)]
        for c in setup.configs[1:]:
            mover.go(c.q, f"configuration {c.role}")
            q, T, v = look(c.role)
            readings.append(CameraReading(c.role, c.repeat, q, v, T))
        mover.go(setup.q_retract, "the retract above the dot")
        return camera_correction(
            setup, readings, mover.motion_time, time.perf_counter() - t_start - capture_time[0]
        )


def _check_moves(context: StageContext, setup: CameraSetup, skip: int = 0) -> None:
    """Collision-check the whole plan from `context.q` (without the approach and the
    first `skip` configurations: where the robot already is)."""
    chain = [] if skip else [(setup.q_approach, "the approach above the dot")]
    chain += [(c.q, f"configuration {c.role}") for c in setup.configs[skip:]]
    check_chain(context, [*chain, (setup.q_retract, "the retract above the dot")], setup.speed)


__all__ = ["CameraTcfStage", "plan_camera", "previous_dot"]

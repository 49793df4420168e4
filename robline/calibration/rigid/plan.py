"""The rigid-body stage's plan: the frame, its features and every configuration, checked
before any motion (the stage: `robline.calibration.rigid.stage`). Units [m], [rad]."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

import numpy as np

from robline.calibration.base import StageContext
from robline.calibration.gates import RobotScale
from robline.calibration.moves import (
    APPROACH,
    SPEED_SCALE,
    TOUCH_SPEED,
    lifted_route,
    solve,
    touch_span,
)
from robline.calibration.options import StageOptions
from robline.calibration.rigid.solve import K_SIGMA, MAX_ROTATION, RigidMeasurement, observability
from robline.errors import CalibrationError
from robline.geometry import se3
from robline.plan.targets import lift, tcf_on_target
from robline.robot.cell_robot import CellRobot

OPTIONS = (
    "frame",
    "features",
    "camera",
    "touch",
    "mode",
    "looks",
    "sigma",
    "k_sigma",
    "max_rotation",
    "max_shift",
    "clearance",
    "overtravel",
    "touch_speed",
    "speed",
)
LOOKS = 8  #: images of each feature, each after a fresh arrival (averaged): a part's yaw
#: from two fiducials 8 mm apart has a std of about 0.04 deg with 5 (0.055 with 3), its
#: position 0.0026 mm per axis with 5 and 0.0021 with 8 (the cylinder's tolerance is 0.0381)
LOOK_LIFT = 5e-3  #: the camera backs off this far between looks [m]
#: default measurement uncertainty on an uncompensated robot [m], and the largest shift of
#: F' accepted by default [m], for the reference robot: both scale with the robot's
#: accuracy (`RobotScale`: its local error across a board is what an unmapped look misses by)
SIGMA = 0.1e-3
MAX_SHIFT = 5e-3


@dataclass(frozen=True)
class TouchOff:
    """A guarded move onto a feature: the touch tool, the joints above it [rad | m], and
    its TCF's start and end poses, `CLEARANCE` above and `OVERTRAVEL` below the feature
    as the database has it (both scaled by the robot's accuracy, `RobotScale`) [m]; `via`
    the joints passed on the way from the camera over the feature (two lifted by
    `APPROACH` when the direct move would collide: the touch tool skims a tall part beside
    the feature; none otherwise)."""

    tool: str
    q_top: np.ndarray
    T_top: np.ndarray
    T_bottom: np.ndarray
    via: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True)
class Feature:
    """A measurement feature: its name, T_m_M [m], the camera's joints over it and, with a
    touch tool (mode 3d), its guarded move; `via` the joints passed on the way there (two
    lifted by `APPROACH` when the direct move would collide: a board's dots lie 160 mm
    apart, past tall parts; none otherwise)."""

    name: str
    T_m_M: np.ndarray
    q_camera: np.ndarray
    touch: TouchOff | None
    via: tuple[np.ndarray, ...] = ()


def _solve_with(
    robot: CellRobot, tool: str, T: np.ndarray, seed: np.ndarray, what: str
) -> np.ndarray:
    return solve(robot, T, tool, seed, what)


def touch_off(
    robot: CellRobot,
    tool: str,
    T_m_M: np.ndarray,
    q: np.ndarray,
    name: str,
    via: tuple[np.ndarray, ...] = (),
) -> TouchOff:
    """The guarded move of `tool` onto the feature at `T_m_M`, planned from joints `q`,
    passing `via` on the way."""
    T_top, T_bottom = touch_span(robot, tcf_on_target(T_m_M))
    q_top = solve(robot, T_top, tool, q, f"the touch-off above {name!r}")
    solve(robot, T_bottom, tool, q_top, f"the touch-off on {name!r}")
    return TouchOff(tool, q_top, T_top, T_bottom, via)


@dataclass(frozen=True)
class RigidSetup:
    """Everything the run needs, planned before the first motion: the frame F, the camera,
    the touch tool (None: camera only), the mode, the features, the solve's settings
    [m], [rad], the looks per feature, the speeds, the joints of the retract."""

    frame: str
    camera: str
    touch: str | None
    mode: str
    features: list[Feature]
    sigma: float
    k_sigma: float
    max_rotation: float
    max_shift: float
    looks: int
    touch_speed: float
    speed: float
    q_retract: np.ndarray


def _choose(opts: StageOptions, context: StageContext) -> tuple[str, list[str], str, str | None]:
    frames = context.db.frames()
    frame = opts.name("frame", None)
    if frame is None or frame not in frames:
        refs = [n for n, f in frames.items() if f.kind == "reference"]
        raise CalibrationError(
            f"rigid_body: name the frame to correct with `frame:` (references: {', '.join(refs)})"
        )
    feats = opts.raw.get("features")
    if feats is None:
        feats = [n for n, f in frames.items() if f.kind == "feature" and f.parent == frame]
    if not isinstance(feats, list) or not all(isinstance(f, str) for f in feats):
        raise CalibrationError(
            f"rigid_body: option 'features' must be a list of frame names, found {feats!r}"
        )
    for f in feats:
        if f not in frames or frames[f].kind != "feature":
            raise CalibrationError(f"rigid_body: {f!r} is not a feature frame of the cell")
    tools = context.robot.tools
    cams = [n for n, t in tools.items() if t.kind == "camera"]
    cam = opts.name("camera", cams[0] if len(cams) == 1 else None)
    if cam is None or cam not in cams:
        raise CalibrationError(
            f"rigid_body: name the camera with `camera:` (cameras: {', '.join(cams) or 'none'})"
        )
    vac = [n for n, t in tools.items() if t.kind == "vacuum"]
    touch = opts.raw.get("touch", vac[0] if len(vac) == 1 else None)
    if touch in (None, False, "none"):
        touch = None
    elif touch not in tools or tools[touch].kind not in ("vacuum", "probe"):
        raise CalibrationError(
            f"rigid_body: {touch!r} cannot touch off (vacuum tools: "
            f"{', '.join(vac) or 'none'}; `touch: none` for camera only)"
        )
    return frame, list(feats), cam, touch


def plan_rigid(options: Mapping[str, Any], context: StageContext) -> RigidSetup:
    """Check the options, plan every configuration and check observability (no motion)."""
    opts = StageOptions("rigid_body", options, OPTIONS)
    frame, names, cam, touch = _choose(opts, context)
    mode = opts.choice("mode", "3d" if touch else "2d", ("3d", "2d"))
    if mode == "3d" and touch is None:
        raise CalibrationError("rigid_body: mode 3d needs a touch tool for Δz (`touch:`)")
    acc = RobotScale.of(context.robot).accuracy
    sigma = opts.quantity("sigma", SIGMA * acc, "length", 1e-7, 1e-3)
    k_sigma = opts.number("k_sigma", K_SIGMA, 1.0, 100.0)
    max_rotation = opts.quantity("max_rotation", MAX_ROTATION, "angle", 0.0, math.radians(15))
    max_shift = opts.quantity("max_shift", MAX_SHIFT * acc, "length", 0.0, 0.05)
    looks = opts.integer("looks", LOOKS, 1, 50)
    touch_speed = opts.quantity("touch_speed", TOUCH_SPEED, "length", 0.1e-3, 0.05)
    speed = opts.percent("speed", SPEED_SCALE)
    robot = context.robot
    T_m_F = robot.T_m_frame(frame)
    planned = [
        RigidMeasurement.of(
            n, se3.inv(T_m_F) @ robot.T_m_frame(n), 0.0, 0.0, 0.0 if mode == "3d" else None
        )
        for n in names
    ]
    obs = observability(planned, planar=mode == "2d")
    if not obs.determined:
        raise CalibrationError(
            f"rigid_body: features {', '.join(names) or '(none)'} of "
            f"{frame!r} in mode {mode} do not determine its "
            f"{'pose' if mode == '3d' else 'planar pose'}: undetermined "
            f"{', '.join(obs.undetermined)}"
        )
    q = context.q
    features = []

    def lift_ik(T: np.ndarray, seed: np.ndarray, what: str) -> np.ndarray:
        return solve(robot, T, cam, seed, what)

    for n in names:
        T_m_M = robot.T_m_frame(n)
        T_cam = tcf_on_target(T_m_M)
        q_from, T_from = q, robot.fk_tcf(q, cam)
        q = solve(robot, lift(T_cam, APPROACH), cam, q, f"the camera above {n!r}")
        q_cam = solve(robot, T_cam, cam, q, f"the camera over {n!r}")
        via = lifted_route(
            context, q_from, T_from, q_cam, T_cam, lift_ik, speed, f"the camera over {n!r}"
        )
        guarded = None
        if touch is not None and mode == "3d":
            guarded = touch_off(robot, touch, T_m_M, q_cam, n)
            guarded = replace(
                guarded,
                via=lifted_route(
                    context,
                    q_cam,
                    T_cam,
                    guarded.q_top,
                    guarded.T_top,
                    lift_ik,
                    speed,
                    f"the touch-off above {n!r}",
                    partial(_solve_with, robot, touch),
                ),
            )
        features.append(Feature(n, T_m_M, q_cam, guarded, via))
        q = q_cam if guarded is None else guarded.q_top
    last_tool = touch if touch is not None and mode == "3d" else cam
    q_retract = solve(
        robot, lift(robot.fk_tcf(q, last_tool), APPROACH), last_tool, q, "the retract"
    )
    return RigidSetup(
        frame,
        cam,
        touch,
        mode,
        features,
        sigma,
        k_sigma,
        max_rotation,
        max_shift,
        looks,
        touch_speed,
        speed,
        q_retract,
    )


def moves_of(s: RigidSetup) -> list[tuple[np.ndarray, str]]:
    """The planned joint moves in order, (joints, what), for a collision check."""
    out: list[tuple[np.ndarray, str]] = []
    for f in s.features:
        out.extend((q, f"a lift on the way to the camera over {f.name!r}") for q in f.via)
        out.append((f.q_camera, f"the camera over {f.name!r}"))
        if f.touch is not None:
            out.extend(
                (q, f"a lift on the way to the touch-off above {f.name!r}") for q in f.touch.via
            )
            out.append((f.touch.q_top, f"the touch-off above {f.name!r}"))
    return [*out, (s.q_retract, "the retract")]


__all__ = [
    "LOOK_LIFT",
    "OPTIONS",
    "Feature",
    "RigidSetup",
    "moves_of",
    "plan_rigid",
]

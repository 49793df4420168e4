"""`local_map`: map the robot's local inaccuracy over a region with the camera and store a
local error model for it (the paper's local calibration, its refs. 6-8).

The looks are planned before the first motion (`robline.calibration.local_map.plan`, whose
docstring says which and why); this module runs them. Each look is re-centred on where
the first sweep saw its dot, routed around what it would hit, and its dot taken nearest
where it is expected; a dot cut by the image's border is looked at again from over its
rough centre. `robline.calibration.local_map.result` fits, selects, gates and returns the
correction. Units [m], [rad].
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from robline.calibration.base import CalibrationStage, Correction, StageContext
from robline.calibration.local_map.looks import Look, ik, offset_look, route
from robline.calibration.local_map.plan import STAGE, MapSetup, plan_map
from robline.calibration.local_map.result import MapReading, map_correction
from robline.calibration.moves import APPROACH, Mover
from robline.errors import (
    CalibrationError,
    CameraError,
    DotAtBorderError,
    DotNotFoundError,
    RoblineError,
)
from robline.geometry import se3
from robline.plan.targets import lift
from robline.sensors.camera import DotMeasurement, find_dot_nearest


def _go(mover: Mover, via: tuple[np.ndarray, ...], q: np.ndarray, what: str) -> None:
    """The lifts on the way (`map_looks.route`), then the look at `q`."""
    for v in via:
        mover.go(v, f"a lift on the way to {what}")
    mover.go(q, what)


def _moved(
    context: StageContext,
    mover: Mover,
    s: MapSetup,
    k: Look,
    prev: tuple[np.ndarray, np.ndarray],
    look: tuple[np.ndarray, np.ndarray],
    shift: tuple[float, float],
    what: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Move a look (its joints and the camera's TCF, `look`) by `shift` [m] in the camera's
    own axes, routed from the look before (`prev`) as every look is; the new (joints, TCF)."""
    T_look = look[1] @ se3.trans(shift[0], shift[1], 0.0)
    q_look = ik(context.robot, T_look, s.camera, look[0], s.configuration, what)[0]
    via = route(context, *prev, k, q_look, T_look, s.camera, s.configuration, s.speed)
    _go(mover, via, q_look, what)
    return q_look, T_look


def _dot(camera: Any, s: MapSetup, offset: tuple[float, float]) -> DotMeasurement:
    """The dot nearest where a look wants it (`offset` [m] in the vision frame); one
    farther than the search radius is not it (CameraError; DotAtBorderError: cut by the
    image's border, with its rough centre)."""
    want = s.model.vision_to_pixel(*offset)
    m = find_dot_nearest(camera.capture(), want)
    off = math.hypot(m.x_px - want[0], m.y_px - want[1])
    if off > s.search_px:
        raise CameraError(
            f"the nearest dot is {off:.0f} px from where it was expected, "
            f"beyond the search radius of {s.search_px} px"
        )
    return m


class LocalMapStage(CalibrationStage):
    """The local map stage (module docstring)."""

    name = STAGE

    def check(self, options: Mapping[str, Any], context: StageContext) -> np.ndarray:
        return plan_map(options, context).q_retract  # planning checks every move

    def run(self, options: Mapping[str, Any], context: StageContext) -> Correction:
        ctrl = context.running(STAGE)
        t_start = time.perf_counter()
        s = plan_map(options, context)  # every move checked before the first one
        robot = context.robot
        camera = context.camera(STAGE, s.camera)
        mover = Mover(robot, ctrl, s.speed, context.check_path, context.progress, len(s.looks) + 2)
        mover.go(s.q_approach, f"the approach above {s.looks[0].feature!r}")
        readings: list[MapReading] = []
        flange: list[np.ndarray] = []  # the nominal T_m_e at each reading [m]
        first: dict[tuple[str, float], tuple[float, float]] = {}  # the first sweep's dot
        seen_m: np.ndarray | None = None  # the last first look's dot off its centre, in m [m]
        q_prev, T_prev = s.q_approach, lift(s.looks[0].T_m_v, APPROACH)
        for k in s.looks:
            what = f"the camera over {k.feature!r} at {math.degrees(k.turn):g} deg"
            q_look, T_look, offset, via = k.q, k.T_m_v, k.offset, k.via
            seen0 = first.get((k.feature, k.turn))
            if k.depth > 0.0 and seen0 is not None:  # raised over the look before: where it was
                offset = seen0
            elif k.offset != (0.0, 0.0) and seen0 is not None:  # over where the dot was seen
                T_seen = k.T_m_v @ se3.trans(seen0[0] + k.offset[0], seen0[1] + k.offset[1], 0.0)
                try:
                    q_look, offset = offset_look(
                        robot, T_seen, k.offset, s.camera, k.q, s.configuration
                    )
                    T_look = T_seen @ se3.trans(-offset[0], -offset[1], 0.0)
                    via = route(
                        context,
                        q_prev,
                        T_prev,
                        k,
                        q_look,
                        T_look,
                        s.camera,
                        s.configuration,
                        s.speed,
                    )
                except RoblineError as exc:
                    mover.go(s.q_retract, "the retract")
                    raise CalibrationError(
                        f"{STAGE}: {what} (re-centred on the dot): {exc}; nothing was changed"
                    ) from exc
            _go(mover, via, q_look, what)
            q_prev, T_prev = q_look, T_look
            shift = (0.0, 0.0)  # [m] how far a look was moved to bring a cut dot into view
            try:
                moved = ""  # why the look is moved and the dot measured again ("": it is not)
                try:
                    m = _dot(camera, s, offset)
                except DotAtBorderError as exc:  # the robot that far off: over the dot, again
                    rough = s.model.pixel_to_vision(*exc.centre_px)
                    if (
                        math.hypot(rough[0] - offset[0], rough[1] - offset[1])
                        > s.search_px * s.model.pixel_size_xy[0]
                    ):
                        raise  # not the dot wanted
                    shift, offset = (float(rough[0]), float(rough[1])), (0.0, 0.0)
                    moved = "moved over the dot cut by the image's border"
                except DotNotFoundError:
                    if seen_m is None:
                        raise
                    # the robot farther off than the view is wide (an unmapped six-axis arm,
                    # 5-6 mm): where the last look saw its dot off the centre, turned into
                    # this look's axes (the robot's error changes slowly over a board)
                    d = T_look[:3, :3].T @ seen_m
                    shift = (float(d[0]), float(d[1]))
                    moved = "moved where the last look saw its dot"
                if moved:
                    q_look, T_look = _moved(
                        context,
                        mover,
                        s,
                        k,
                        (q_prev, T_prev),
                        (q_look, T_look),
                        shift,
                        f"{what}, {moved}",
                    )
                    q_prev, T_prev = q_look, T_look
                    m = _dot(camera, s, offset)
            except RoblineError as exc:
                mover.go(s.q_retract, "the retract")
                raise CalibrationError(
                    f"{STAGE}: feature {k.feature!r} (yaw "
                    f"{math.degrees(k.turn):g} deg, sweep {k.repeat + 1}): "
                    f"{exc}; nothing was changed"
                ) from exc
            q = ctrl.joints()
            v = s.model.pixel_to_vision(m.x_px, m.y_px)
            if k.repeat == 0 and k.depth == 0.0:  # a first look, where the database has it
                seen_m = T_look[:3, :3] @ np.array(
                    [float(v[0]) + shift[0] - offset[0], float(v[1]) + shift[1] - offset[1], 0.0]
                )
            # where the first sweep saw the dot, from the look as planned (re-centring's base)
            first.setdefault((k.feature, k.turn), (float(v[0]) + shift[0], float(v[1]) + shift[1]))
            readings.append(
                MapReading(
                    k.feature,
                    k.turn,
                    k.repeat,
                    q,
                    offset,
                    shift,
                    k.depth,
                    (float(v[0]), float(v[1])),
                )
            )
            flange.append(robot.robot.fk(q))
        mover.go(s.q_retract, "the retract")
        return map_correction(
            s,
            readings,
            flange,
            mover.motion_time,
            time.perf_counter() - t_start,
            robot.error_jacobian,
        )


__all__ = ["LocalMapStage"]

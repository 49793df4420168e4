"""`camera_tcf` with `method: pose`: the run (the plan: `pose_plan`; the fit and the
correction: `pose_result`).

Each image shows several of the pattern's dots. They are told apart by the pattern itself:
the shift of the predicted dots (the database's camera and pattern, the reported flange)
that puts the most of them on a blob within `MATCH_RADIUS` of one is the robot's error at that
view, and each dot is then the blob nearest its shifted prediction (`match_dots`). A shift
that another, a whole dot spacing away, explains as well (too few dots in view) is refused.
A dot not matched (out of view, cut by the image's edge) is not read; it is measured
within half the spacing of its neighbours, with its blur (`focus.blur_measure`) in the
same window. Units [m], [rad].
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from robline.calibration.base import Correction, StageContext
from robline.calibration.moves import Mover, check_chain
from robline.calibration.tcf.focus import blur_measure, symmetry_centre
from robline.calibration.tcf.pose_plan import (
    FOCUS_SPAN,
    FOCUS_STEPS,
    STAGE,
    PoseSetup,
    plan_pose,
    predict,
)
from robline.calibration.tcf.pose_result import PoseReading, pose_correction
from robline.calibration.tcf.z_result import FOCUS_GRID
from robline.errors import CalibrationError, CameraError, MultipleDotsError
from robline.sensors.camera import CameraModel, find_dot, find_dot_near

#: a blob within this of a dot's shifted prediction is that dot [m]
MATCH_RADIUS = 0.5e-3
#: the largest window around a dot (half-size) [px]; less if its neighbours are nearer
MAX_WINDOW_PX = 40


def blobs(image: np.ndarray) -> np.ndarray:
    """The rough centres of the image's dots (K, 2) [px] (none: (0, 2))."""
    try:
        return np.array([find_dot(image).xy_px])
    except MultipleDotsError as exc:
        return np.array(exc.centres_px, dtype=float).reshape(-1, 2)
    except CameraError:
        return np.zeros((0, 2))


def match_dots(found: np.ndarray, predicted: np.ndarray, tol: float) -> list[int]:
    """For each predicted dot (M, 2), the index of its blob in `found` (K, 2), or -1 (same
    unit as `tol`). The shift matching the most dots wins; CalibrationError if another
    shift, farther than `tol` from it, matches as many (the pattern in view is too small to
    tell where it lies) or if none matches two dots."""
    if len(found) == 0:
        return [-1] * len(predicted)
    shifts = (found[:, None, :] - predicted[None, :, :]).reshape(-1, 2)

    def count(s: np.ndarray) -> int:
        d = np.linalg.norm(predicted[:, None, :] + s - found[None, :, :], axis=2)
        return int(np.sum(d.min(axis=1) <= tol))

    counts = np.array([count(s) for s in shifts])
    best = int(np.argmax(counts))
    rivals = np.linalg.norm(shifts - shifts[best], axis=1) > tol
    if counts[best] < min(2, len(predicted)) or np.any(counts[rivals] == counts[best]):
        raise CalibrationError(
            f"{STAGE} (pose): {len(found)} dots in view do not tell where the pattern lies "
            f"({counts[best]} match its prediction, as well at another shift)"
        )
    near = np.abs(shifts - shifts[best]).max(axis=1) <= tol
    s = shifts[near].mean(axis=0) if near.any() else shifts[best]
    d = np.linalg.norm(predicted[:, None, :] + s - found[None, :, :], axis=2)
    out = [int(np.argmin(row)) if row.min() <= tol else -1 for row in d]
    taken = [i for i in out if i >= 0]
    if len(taken) != len(set(taken)):
        raise CalibrationError(f"{STAGE} (pose): two pattern dots matched one blob")
    return out


def read_view(
    image: np.ndarray, model: CameraModel, predicted_v: np.ndarray
) -> tuple[list[int], list[list[float]], list[float]]:
    """The dots one image reads: their indices, readings (X, Y) in v [m] and blur measures
    [px²]."""
    px = np.array([model.vision_to_pixel(x, y) for x, y in predicted_v])
    found = blobs(image)
    match = match_dots(found, px, MATCH_RADIUS / model.pixel_size)
    gaps = np.linalg.norm(px[:, None] - px[None, :], axis=2) + np.eye(len(px)) * 1e9
    half = int(min(MAX_WINDOW_PX, gaps.min() / 2))
    read, v, blur = [], [], []
    for j, b in enumerate(match):
        if b < 0:
            continue
        try:
            dot = find_dot_near(image, (float(found[b][0]), float(found[b][1])), half)
            x0, y0 = (round(c) for c in dot.xy_px)
            window = image[max(0, y0 - half) : y0 + half + 1, max(0, x0 - half) : x0 + half + 1]
            sharp = blur_measure(window)
        except (CameraError, CalibrationError):
            continue  # cut by the image's edge or by its window: not read
        read.append(j)
        v.append([float(c) for c in model.pixel_to_vision(*dot.xy_px)])
        blur.append(sharp)
    if not read:
        raise CalibrationError(f"{STAGE} (pose): no dot of the pattern read in the image")
    return read, v, blur


def _chain(setup: PoseSetup, start: str = "approach") -> list[tuple[np.ndarray, str]]:
    """The moves of the run from `start` ("approach", "scan": the focus looks, "views")."""
    chain = []
    if start == "approach":
        chain += [
            (setup.q_approach, "the approach above the pattern"),
            (setup.locate.q, "the look straight down at the pattern"),
        ]
    if start in ("approach", "scan"):
        chain += [(w.q, f"focus look {i + 1}") for i, w in enumerate(setup.scan)]
    chain += [(w.q, f"view {i + 1}") for i, w in enumerate(setup.views)]
    return [*chain, (setup.q_retract, "the retract above the pattern")]


def check_pose(options: Mapping[str, Any], context: StageContext) -> np.ndarray:
    """Plan and collision-check the whole run (no motion); the joints it ends at."""
    setup = plan_pose(options, context)
    check_chain(context, _chain(setup), setup.speed)
    return setup.q_retract


def run_pose(options: Mapping[str, Any], context: StageContext) -> Correction:
    """Locate the pattern, take every view, fit (module docstring)."""
    ctrl = context.running(STAGE)
    t_start = time.perf_counter()
    setup = plan_pose(options, context)
    check_chain(context, _chain(setup), setup.speed)
    robot = context.robot
    camera = context.camera(STAGE, setup.tool)
    total = 2 + len(setup.scan) + len(setup.views) + 1
    mover = Mover(robot, ctrl, setup.speed, context.check_path, context.progress, total)
    capture = [0.0]

    def look(what: str) -> PoseReading:
        t0 = time.perf_counter()
        image = camera.capture()
        capture[0] += time.perf_counter() - t0
        q = ctrl.joints()
        T = robot.robot.fk(q)
        try:
            read, v, blur = read_view(image, setup.model, predict(T, setup.T_e_v, setup.dots_m))
        except CalibrationError as exc:
            raise CalibrationError(f"{exc} (at {what}); nothing was changed") from exc
        return PoseReading(q, T, read, v, blur)

    mover.go(setup.q_approach, "the approach above the pattern")
    mover.go(setup.locate.q, "the look straight down at the pattern")
    first = look("the look straight down")
    # where the robot sees the pattern: the views planned around it
    shift_v = np.mean(
        np.asarray(first.v) - predict(first.T_m_e, setup.T_e_v, setup.dots_m)[first.read], axis=0
    )
    R_m_v = (first.T_m_e @ setup.T_e_v)[:3, :3]
    at = StageContext(context.db, robot, ctrl, first.q, context.check_path)
    across = R_m_v @ np.array([shift_v[0], shift_v[1], 0.0])
    located = plan_pose(options, at, across)
    check_chain(at, _chain(located, "scan"), setup.speed)
    heights, sharp = [], []
    for i, (w, h) in enumerate(
        zip(located.scan, np.linspace(-FOCUS_SPAN, FOCUS_SPAN, FOCUS_STEPS))
    ):
        mover.go(w.q, f"focus look {i + 1}")
        try:
            sharp.append(float(np.mean(look(f"focus look {i + 1}").blur)))
            heights.append(float(h))
        except CalibrationError:
            continue  # the pattern too far out of focus to be seen
    try:
        h, _ = symmetry_centre(heights, sharp, FOCUS_GRID)
    except CalibrationError as exc:
        raise CalibrationError(
            f"{exc} (the focus looks over the pattern); nothing was changed"
        ) from exc
    # the pattern lies h farther along the view than planned: the views centred there
    at = StageContext(context.db, robot, ctrl, ctrl.joints(), context.check_path)
    located = plan_pose(options, at, across + h * R_m_v[:, 2])
    check_chain(at, _chain(located, "views"), setup.speed)
    readings = []
    for i, w in enumerate(located.views):
        mover.go(w.q, f"view {i + 1}")
        readings.append(look(f"view {i + 1}"))
    mover.go(located.q_retract, "the retract above the pattern")
    return pose_correction(
        located,
        readings,
        robot.repeatability,
        mover.motion_time,
        time.perf_counter() - t_start - capture[0],
    )


__all__ = ["blobs", "check_pose", "match_dots", "read_view", "run_pose"]

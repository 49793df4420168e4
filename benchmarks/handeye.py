"""Hand-eye benchmark: robline's camera TCF against OpenCV's `calibrateHandEye` (issue 4).

    .venv/bin/python benchmarks/handeye.py [--seeds 20] [--poses 12 30] [--jobs 2] [--quick]
        [--robots SCARA UR5] [--tilted]

The same simulated robot, robot noise, true camera and number N of robot poses for every
method; each method gets its own images, made by its own camera model from the TRUE
flange pose, and the robot's REPORTED flange pose. Errors are against the true camera
TCF; median and worst over the seeds.

The set-up:

- Robots: the SCARA of `cells/scara_assembly.yaml` and the UR5 of `cells/ur5_assembly.yaml`,
  nominal kinematics as the truth (no kinematic errors: this compares the calibration
  methods, not the robots). Every pose is solved by robline's IK and reported as the
  nominal FK of the joints; the robot really is at that pose perturbed as
  `robline.sim.cell.VirtualCell._noisy` perturbs it: `[exp(w) R, p + d]`, d ~ N(0, sp² I),
  w ~ N(0, sr² I) in the base axes, sp = repeatability / 3 per axis with a repeatability
  of 0.025 mm for both robots (the UR5 cell states 0.03 mm), sr = sp / 0.3 m.
- The camera: the cell's camera tool, its TCF v on the object plane with Z along the view
  (`robline.sensors.camera`). The true TCF is the nominal one times a deviation drawn as
  the virtual cell draws a tool's: x, y within +-0.3 mm, z within +-0.2 mm, a turn about
  Z within +-0.3 deg (uniform). Its Z stays parallel to the flange Z (robline's paper method
  assumes that), unless `--tilted`: then it is also tilted about its own X and Y, each
  within +-0.3 deg (a camera mounted askew, as the cells' truth has it), which the paper
  method cannot see and counts in its tilt and p100.
- robline: orthographic images of a 0.5 mm-radius dot (the cell's `cal_dot`) rendered by
  `robline.sim.camera.render_dot` (300 x 240 px, 0.05 mm/px, blur 0.8 px, noise 2 grey
  levels, true pixel size = nominal), measured by `robline.sensors.camera.find_dot` and
  the nominal `CameraModel`. Poses: N/3 repeats of the paper's triple (docs/calibration.md, camera_tcf):
  1 with the dot half the move to one side of the image centre, 2 = 1 moved by 8 mm
  along the flange X, 3 = 1 turned by +-90 deg (alternating) about the flange Z through
  the dot; the repeats' configurations 1 are turned 360/(N/3) deg apart. Flange Z
  vertical (down) on both robots. Solved by `tcf_lsq.fit_camera_tcf` over all N and by
  `tcf_math.camera_tcf` per triple, averaged (the paper's way). Its z is GIVEN, the true
  one: in robline it comes from a touch-off, not from these images.
- robline pose (the UR5; issue 15): the whole camera pose by
  `robline.calibration.tcf.pose_fit` from N views of a pattern of 4 x 3 dots 2.5 mm apart
  on the plate (the cal dot at a corner; the plate turned 2 deg), tilted as OpenCV's views,
  the pattern's centroid up to 0.8 mm across and 5 mm along the view, each dot rendered
  with the blur of its own depth as the virtual cell's camera renders it (sharp within the
  cells' 2 mm depth of field, then 1 px more sigma per mm); a dot out of view, or cut by
  the image's edge, is not read. The readings weighted by their covariance per view (the
  robot's repeatability, its shift and its turn over each dot's lever from the flange,
  shared by a view's dots; 0.02 px of centroid noise each). Its origin along the view,
  which no reading shows, from the same N images: every dot's blur measure against its
  depth as the fit puts it is even about the object plane (`symmetry_centre`, as
  `tcf_z`'s focus). Every component estimated.
- OpenCV: a pinhole camera with its optical centre 100 mm behind the object plane on the
  view axis (camera frame c = v moved back by 100 mm), focal length 2000 px (0.05 mm/px
  at the object plane), principal point at the image centre, no distortion, the same
  image size, blur and noise; OpenCV is given these TRUE intrinsics (it would have to
  calibrate them otherwise: that favours the peer). A chessboard of 7 x 6 squares of 1 mm
  (6 x 5 inner corners: 7 x 6 mm, what stays inside the 15 x 12 mm view, with a margin,
  at any turn) on the plate, centred on the dot, rendered with area anti-aliasing
  (`handeye_board`); corners by `findChessboardCorners` + `cornerSubPix`, target-to-camera
  by `solvePnP` (iterative), then `calibrateHandEye` with each of TSAI, PARK, HORAUD,
  ANDREFF, DANIILIDIS (gripper2base = the reported flange pose; lengths in mm, DANIILIDIS
  in m: see `OPENCV_UNITS`). The estimated TCF is cam2gripper moved 100 mm along its Z.
  The board is symmetric: which corner OpenCV lists first is settled against where the
  reported pose predicts the corners (`handeye_board.find_corners`; it moves none).
  Poses, each with the object-plane point up to 0.5 mm across and 5 mm along the view
  from the board centre: on the SCARA the only motions it has, turns about the one
  vertical axis (spread over 360 deg) and translations: the hand-eye problem is
  degenerate there. On the UR5 its best case: views tilted by 20, 25, 30 deg about
  horizontal axes in spread directions, turned about the view axis by spread angles.

Errors (estimate minus truth, in the flange frame e): x, y, z [mm]; theta [deg], the turn
about Z (of the estimated X axis seen in the true XY plane); tilt [deg], the angle between
the estimated and true Z axes; p100 [mm], the 3-D position error of the point 100 mm along
the TCF's own X axis (where a theta error shows at a tool's reach). robline's paper method
("lsq", "closed form") has a tilt of 0 by its model and its z given, so its p100 is its x,
y and theta error alone (and the true tilt, with `--tilted`). A method that
raises, or gives a non-finite answer, counts as failed for that seed.

Seeds (numpy Generators only): `SeedSequence((seed, robot))` draws the true camera, shared
by all methods and both N; `SeedSequence((seed, robot, N))` spawns each side's robot-noise
and pixel-noise streams. `--quick` is 4 seeds, N = 12.

It is a benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass, field
from importlib import metadata
from multiprocessing import Pool
from pathlib import Path
from typing import Callable, Sequence

import cv2
import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from handeye_board import Chessboard, Pinhole, find_corners, render_board  # noqa: E402

from robline.calibration.tcf.closed_form import camera_tcf, wrap  # noqa: E402
from robline.calibration.tcf.focus import blur_measure, symmetry_centre  # noqa: E402
from robline.calibration.tcf.lsq import fit_camera_tcf  # noqa: E402
from robline.calibration.tcf.pose_fit import ReadingNoise, fit_camera_pose  # noqa: E402
from robline.calibration.tcf.pose_stage import blobs  # noqa: E402
from robline.calibration.tcf.z_result import FOCUS_GRID  # noqa: E402
from robline.cell.loader import load_cell  # noqa: E402
from robline.errors import CameraError, DotNotFoundError, RoblineError  # noqa: E402
from robline.geometry import DEG, MM, inv, pose, rot_x, rot_y, rot_z, trans  # noqa: E402
from robline.robot.ik import IKSolver, make_solver  # noqa: E402
from robline.robot.model import RobotModel, load_robot  # noqa: E402
from robline.sensors.camera import CameraModel, find_dot, find_dot_near  # noqa: E402
from robline.sim.camera import blurred_coverage, render_dot  # noqa: E402
from robline.sim.camera_sensor import camera_model  # noqa: E402
from robline.sim.schema import NOISE_ARM  # noqa: E402
from robline.sim.world import tree_poses  # noqa: E402

CELLS = {"SCARA": ROOT / "cells" / "scara_assembly.yaml", "UR5": ROOT / "cells" / "ur5_assembly.yaml"}
REPEATABILITY = 0.025 * MM  #: +-band = 3 sigma per axis, both robots
DEV_XY, DEV_Z, DEV_ANGLE = 0.3 * MM, 0.2 * MM, 0.3 * DEG  #: the true TCF's deviation, +-max
DEV_TILT = 0.3 * DEG  #: and its tilts about its own X and Y, +-max (`--tilted`)
TILTED = False  #: set by --tilted (fork: the workers see it)
#: the virtual camera's defocus (the cells' simulation.camera): in focus within the depth of
#: field, then this much more blur per mm (the pose views reach 5 mm along the view)
DEPTH_OF_FIELD, DEFOCUS_PX_PER_MM = 2.0 * MM, 1.0
#: robline's pose views (six-axis arms): the dot up to this far across the view from the
#: object-plane point (for the turn) and along it (for the tilts and the focus) [m]
POSE_ACROSS, POSE_ALONG = 0.8 * MM, 5.0 * MM
#: robline's dot pattern on the plate for the whole pose: a 4 x 3 grid of dots 2.5 mm apart
#: (the cal dot at a corner; 7.5 x 5 mm, inside the 15 x 12 mm view at most turns and
#: offsets: a dot out of view, or cut by its edge, is not read), the plate turned 2 deg [m];
#: the views are centred on the pattern's centroid
PATTERN = np.array([[i * 2.5, j * 2.5, 0.0] for j in range(3) for i in range(4)]) * MM
PATTERN_TURN = 2.0 * DEG
#: the window around each pattern dot where it is found and its blur measured (half-size:
#: half the dots' spacing) [px]
WINDOW_PX = 25
#: a dot centroid's own noise for the pose fit's weights [px] (measured here: 0.007 px RMS;
#: taken 3x larger, as a stage would without measuring it)
CENTROID_PX = 0.02
#: the robot's orientation repeatability for the pose fit's weights [rad]: its position
#: repeatability over a lever of `NOISE_ARM` (as robline's stages take it, and the truth's)
ROTATION = REPEATABILITY / 3.0 / NOISE_ARM
# image formation (the cells' simulation.camera defaults)
BLUR_PX, NOISE_GREY, DARK, LIGHT = 0.8, 2.0, 40.0, 200.0
DOT_RADIUS = 0.5 * MM
# robline's design: the paper's triples (the camera_tcf stage's move; its default turn is now
# 120° with 45 extra turns, here N/3 triples of a 90° turn, spread about the dot)
MOVE = 8 * MM  #: configuration 1 -> 2 along the flange X
TURN = 90 * DEG  #: configuration 1 -> 3 about the flange Z, alternating sign
# OpenCV's camera and target
STANDOFF = 100 * MM  #: optical centre behind the object plane
BOARD = Chessboard((7, 6), 1.0 * MM)
#: the peer's views: the object-plane point off the board centre, across and along the view
VIEW_SHIFT_XY, VIEW_SHIFT_Z = 0.5 * MM, 5.0 * MM
UR5_TILTS = (20 * DEG, 25 * DEG, 30 * DEG)
OPENCV_METHODS = {"TSAI": cv2.CALIB_HAND_EYE_TSAI, "PARK": cv2.CALIB_HAND_EYE_PARK,
                  "HORAUD": cv2.CALIB_HAND_EYE_HORAUD, "ANDREFF": cv2.CALIB_HAND_EYE_ANDREFF,
                  "DANIILIDIS": cv2.CALIB_HAND_EYE_DANIILIDIS}
#: the length unit each method is fed in [m]: TSAI, PARK, HORAUD do not care; ANDREFF's
#: one linear solve weighs rotation against translation rows and is far better in mm
#: (in metres its z is off by ~7 mm on the UR5), DANIILIDIS somewhat better in metres
OPENCV_UNITS = {"TSAI": MM, "PARK": MM, "HORAUD": MM, "ANDREFF": MM, "DANIILIDIS": 1.0}
POINT_V = np.array([100 * MM, 0.0, 0.0, 1.0])  #: the p100 point, in the TCF frame v
METHODS = ("robline pose", "robline lsq", "robline closed form",
           *(f"OpenCV {m}" for m in OPENCV_METHODS))
COLUMNS = ("x", "y", "z", "theta", "tilt", "p100")
#: R2 low-discrepancy sequence (Roberts): well-spread directions without a pattern
_R2 = (1 / 1.32471795724474602596, 1 / 1.32471795724474602596 ** 2)


# --------------------------------------------------------------------------- set-up


@dataclass
class Setup:
    """One robot's cell: the model and IK, the nominal camera TCF, the dot, the cameras."""

    name: str
    robot: RobotModel
    solver: IKSolver
    T_e_v: np.ndarray  # nominal camera TCF
    dot_m: np.ndarray  # the dot (and the board's centre) in m, (x, y, z) [m]
    model: CameraModel  # robline's camera (orthographic, the cell file's)
    pinhole: Pinhole  # OpenCV's camera
    q_home: np.ndarray


def load_setup(name: str) -> Setup:
    """The robot `name` of `CELLS` with its cell's nominal camera, dot and cameras."""
    spec = load_cell(CELLS[name])
    robot = load_robot(spec.robot, spec.base_dir)
    poses = tree_poses(spec)
    T_m_dot = inv(poses["base"]) @ poses["cal_dot"]
    model = camera_model(spec.tools["camera"])
    w, h = model.image_size
    cx, cy = model.centre_px
    pinhole = Pinhole(STANDOFF / model.pixel_size, cx, cy, (w, h))
    return Setup(name, robot, make_solver(robot), poses["camera"], T_m_dot[:3, 3], model,
                 pinhole, (robot.lower + robot.upper) / 2)


def true_camera(setup: Setup, rng: np.random.Generator) -> np.ndarray:
    """The true `T_e_v`: the nominal times (dx, dy, dz, turn about Z), uniform within +-max,
    then (with `TILTED`) tilted about its own X and Y, each uniform within +-`DEV_TILT` (a
    camera mounted askew, as the cells' `tools.tilt_max`), drawn after the others so the
    untilted truth of a seed stays what it was."""
    u = rng.uniform(-1.0, 1.0, size=4)
    T = setup.T_e_v @ pose(rot_z(u[3] * DEV_ANGLE), (u[0] * DEV_XY, u[1] * DEV_XY,
                                                     u[2] * DEV_Z))
    tilt = rng.uniform(-1.0, 1.0, size=2) * DEV_TILT
    if TILTED:
        T = T @ pose(rot_x(tilt[0]) @ rot_y(tilt[1]), (0.0, 0.0, 0.0))
    return T


def noisy(T: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Where the robot really is when it reports `T` (as `VirtualCell._noisy`)."""
    sigma_p = REPEATABILITY / 3.0
    sigma_r = sigma_p / NOISE_ARM
    d = rng.standard_normal(6)
    return pose(pin.exp3(d[3:] * sigma_r) @ T[:3, :3], T[:3, 3] + d[:3] * sigma_p)


def reach(setup: Setup, commanded: Sequence[np.ndarray]) -> list[np.ndarray]:
    """The reported flange poses: robline's IK of each commanded pose (each seeded by the
    last), then the nominal FK of the joints. Raises if a pose is out of reach."""
    q = setup.q_home
    out = []
    for T in commanded:
        q = setup.solver.solve(T, q).q
        out.append(setup.robot.fk(q))
    return out


def down(yaw: float) -> np.ndarray:
    """A rotation with Z down, turned by `yaw` about the vertical."""
    return rot_z(yaw) @ rot_x(math.pi)


def flange_for(T_m_v: np.ndarray, T_e_v: np.ndarray) -> np.ndarray:
    """The flange pose that puts the camera TCF (nominal `T_e_v`) at `T_m_v`."""
    return T_m_v @ inv(T_e_v)


def turn_about(point: np.ndarray, angle: float) -> np.ndarray:
    """The motion turning by `angle` about the vertical through `point` (pre-multiply)."""
    return trans(*point) @ pose(rot_z(angle), (0, 0, 0)) @ trans(*-point)


# --------------------------------------------------------------------------- designs


def robline_design(s: Setup, n: int) -> list[np.ndarray]:
    """N/3 paper triples (see the module docstring): commanded flange poses."""
    out = []
    R_e_v = s.T_e_v[:3, :3]
    k_max = n // 3
    for k in range(k_max):
        R = down(2 * math.pi * k / k_max)
        x_e = R[:, 0]
        # configuration 1: the dot half the move ahead of the TCF along the flange X
        T1 = flange_for(pose(R @ R_e_v, s.dot_m - x_e * MOVE / 2), s.T_e_v)
        T2 = T1 @ trans(MOVE, 0.0, 0.0)
        T3 = turn_about(s.dot_m, TURN if k % 2 == 0 else -TURN) @ T1
        out += [T1, T2, T3]
    return out


def _view_offset(i: int) -> np.ndarray:
    """Pose i's object-plane point off the board centre, in the camera's own axes: across
    within `VIEW_SHIFT_XY`, along the view within `VIEW_SHIFT_Z` (R2-spread) [m]."""
    a, b = (0.5 + i * _R2[0]) % 1.0, (0.5 + i * _R2[1]) % 1.0
    r = VIEW_SHIFT_XY * math.sqrt(b)
    return np.array([r * math.cos(2 * math.pi * a), r * math.sin(2 * math.pi * a),
                     VIEW_SHIFT_Z * (2 * ((a + b) % 1.0) - 1)])


def scara_opencv_design(s: Setup, n: int) -> list[np.ndarray]:
    """Turns about the vertical spread over 360 deg, with translations across and along
    the axis: the only motions a SCARA has. Commanded flange poses."""
    out = []
    for i in range(n):
        R = down(2 * math.pi * i / n) @ s.T_e_v[:3, :3]  # the camera TCF's orientation in m
        out.append(flange_for(pose(R, s.dot_m + R @ _view_offset(i)), s.T_e_v))
    return out


def _ur5_view(i: int) -> tuple[np.ndarray, float, float]:
    """View i's camera orientation in m, tilted 20-30 deg about a horizontal axis in a
    spread direction and turned about the view by a spread angle, with its two R2
    coordinates (a, b) in [0, 1)."""
    a, b = (0.25 + i * _R2[0]) % 1.0, (0.75 + i * _R2[1]) % 1.0
    phi = 2 * math.pi * a
    tilt = pin.exp3(np.array([math.cos(phi), math.sin(phi), 0.0]) * UR5_TILTS[i % 3])
    return tilt @ down(2 * math.pi * b), a, b


def ur5_opencv_design(s: Setup, n: int) -> list[np.ndarray]:
    """Views of the board tilted 20-30 deg about horizontal axes in spread directions,
    turned about the view axis by spread angles (`_ur5_view`), with translations across and
    along the view. Commanded flange poses."""
    out = []
    for i in range(n):
        R = _ur5_view(i)[0]  # the camera TCF's orientation in m
        out.append(flange_for(pose(R, s.dot_m + R @ _view_offset(i)), s.T_e_v))
    return out


def ur5_pose_design(s: Setup, n: int, centre: np.ndarray) -> list[np.ndarray]:
    """robline's views for the whole pose: OpenCV's orientations (`_ur5_view`), the point
    `centre` up to `POSE_ACROSS` across the view and `POSE_ALONG` along it (R2-spread).
    Commanded flange poses."""
    out = []
    for i in range(n):
        R, a, b = _ur5_view(i)
        r = POSE_ACROSS * math.sqrt((0.5 + i * _R2[1]) % 1.0)
        off = np.array([r * math.cos(2 * math.pi * b), r * math.sin(2 * math.pi * b),
                        POSE_ALONG * (2 * ((a + b) % 1.0) - 1)])
        out.append(flange_for(pose(R, centre - R @ off), s.T_e_v))
    return out


# --------------------------------------------------------------------------- methods


@dataclass
class Sensing:
    """What one method's images gave: centroid or corner errors against the truth [px]
    (for the diagnostics) and how many images gave nothing."""

    errors_px: list[np.ndarray] = field(default_factory=list)
    lost: int = 0


def run_robline(s: Setup, T_e_v_true: np.ndarray, n: int, rng_robot: np.random.Generator,
                rng_image: np.random.Generator, sensing: Sensing) -> dict[str, np.ndarray | None]:
    """robline's estimates of `T_e_v`: least squares over all poses, closed form averaged."""
    reported = reach(s, robline_design(s, n))
    r_px = DOT_RADIUS / s.model.pixel_size
    dots_v = []
    for T in reported:
        p_v = inv(noisy(T, rng_robot) @ T_e_v_true) @ np.append(s.dot_m, 1.0)
        true_px = s.model.vision_to_pixel(p_v[0], p_v[1])
        img = render_dot(true_px, r_px, s.model.image_size, rng=rng_image,
                         blur_sigma_px=BLUR_PX, background=DARK, foreground=LIGHT,
                         noise_sigma=NOISE_GREY)
        dot = find_dot(img)
        sensing.errors_px.append(np.subtract(dot.xy_px, true_px)[None, :])
        dots_v.append(s.model.measure(dot))
    z = float(T_e_v_true[2, 3])  # given: touch-off's job in robline
    out: dict[str, np.ndarray | None] = {}
    out["robline lsq"] = _guard(lambda: fit_camera_tcf(reported, dots_v, z).pose())

    def closed_form() -> np.ndarray:
        sols = [camera_tcf(reported[i:i + 3], dots_v[i:i + 3], z) for i in range(0, n, 3)]
        x = statistics.fmean(c.x for c in sols)
        y = statistics.fmean(c.y for c in sols)
        th = sols[0].theta + statistics.fmean(wrap(c.theta - sols[0].theta) for c in sols)
        return pose(rot_z(th), (x, y, z))

    out["robline closed form"] = _guard(closed_form)
    return out


def _render_at_depths(s: Setup, px: Sequence[tuple[float, float]], depth: Sequence[float],
                      rng: np.random.Generator) -> np.ndarray:
    """An image of dots at `px` [px], each blurred for its own `depth` along the view [m] as
    the virtual cell's camera blurs it (`robline.sim.camera_sensor`: sharp within the depth of
    field, then `DEFOCUS_PX_PER_MM` more sigma per mm), the pixel noise added once."""
    w, h = s.model.image_size
    r_px = DOT_RADIUS / s.model.pixel_size
    cov = np.zeros((h, w))
    for (x, y), z in zip(px, depth):
        sigma = BLUR_PX + DEFOCUS_PX_PER_MM * max(0.0, abs(z) - DEPTH_OF_FIELD) / MM
        cov = np.maximum(cov, blurred_coverage((h, w), (x, y), r_px, r_px, sigma))
    img = DARK + (LIGHT - DARK) * cov + rng.normal(0.0, NOISE_GREY, size=cov.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def run_robline_pose(s: Setup, T_e_v_true: np.ndarray, n: int, rng_robot: np.random.Generator,
                     rng_image: np.random.Generator, sensing: Sensing) -> dict[str, np.ndarray | None]:
    """robline's whole camera pose (`robline.calibration.tcf.pose_fit`) from N tilted views
    of the dot pattern, each dot rendered with the blur of its own depth along the view; the
    camera's origin along the view (which no reading shows) from the same N images: every
    dot's blur measure against its depth as the fit puts it is even about the object plane
    (`symmetry_centre`, as `tcf_z`'s focus scan)."""
    T_m_p = pose(rot_z(PATTERN_TURN), s.dot_m)  # the plate as it lies (a dot at its origin)
    dots_m = [T_m_p[:3, :3] @ P + s.dot_m for P in PATTERN]
    reported = reach(s, ur5_pose_design(s, n, s.dot_m + T_m_p[:3, :3] @ PATTERN.mean(axis=0)))
    dots_v, blur = [], []
    for T in reported:
        T_v_m = inv(noisy(T, rng_robot) @ T_e_v_true)
        p_v = [T_v_m @ np.append(d, 1.0) for d in dots_m]
        true_px = [s.model.vision_to_pixel(p[0], p[1]) for p in p_v]
        img = _render_at_depths(s, true_px, [p[2] for p in p_v], rng_image)
        # each dot where the database and the reported pose put it (the plate untouched)
        nominal = inv(T @ s.T_e_v)
        found = blobs(img)
        view, sharp = [], []
        for d, px in zip(dots_m, true_px):
            q = nominal @ np.append(d, 1.0)
            guess = np.array(s.model.vision_to_pixel(q[0], q[1]))
            gap = np.linalg.norm(found - guess, axis=1)
            try:  # the blob nearest where it should be, if near enough to be it
                if gap.size == 0 or gap.min() > WINDOW_PX:
                    raise DotNotFoundError("out of view")
                dot = find_dot_near(img, tuple(found[int(np.argmin(gap))]), WINDOW_PX)
            except CameraError:  # out of view, or cut by the image's edge: not read
                view.append((math.nan, math.nan))
                sharp.append(math.nan)
                sensing.lost += 1
                continue
            sensing.errors_px.append(np.subtract(dot.xy_px, px)[None, :])
            view.append(s.model.measure(dot))
            x0, y0 = (round(v) for v in dot.xy_px)  # its blur, in a window of its own
            sharp.append(blur_measure(img[max(0, y0 - WINDOW_PX):y0 + WINDOW_PX + 1,
                                          max(0, x0 - WINDOW_PX):x0 + WINDOW_PX + 1]))
        dots_v.append(view)
        blur.append(sharp)

    def solve() -> np.ndarray:
        own = CENTROID_PX * s.model.pixel_size
        fit = fit_camera_pose(reported, dots_v, s.T_e_v, trans(*s.dot_m), PATTERN,
                              noise=ReadingNoise(REPEATABILITY / 3.0, own, ROTATION))
        T = fit.T_e_v
        pts = [fit.T_m_pattern @ np.append(P, 1.0) for P in PATTERN]
        depth = np.array([[(inv(Tk @ T) @ p)[2] for p in pts] for Tk in reported]).ravel()
        sharp = np.asarray(blur).ravel()
        seen = np.isfinite(sharp)
        order = np.argsort(depth[seen])
        centre, _ = symmetry_centre(depth[seen][order], sharp[seen][order], FOCUS_GRID)
        out = T.copy()  # the object plane is where the dots are sharpest: centre along Z_v
        out[:3, 3] = T[:3, 3] + centre * T[:3, 2]
        return out

    return {"robline pose": _guard(solve) if s.name != "SCARA" else None}


def run_opencv(s: Setup, T_e_v_true: np.ndarray, n: int, rng_robot: np.random.Generator,
               rng_image: np.random.Generator, sensing: Sensing) -> dict[str, np.ndarray | None]:
    """OpenCV's estimates of `T_e_v`, one per hand-eye method."""
    design = scara_opencv_design if s.name == "SCARA" else ur5_opencv_design
    reported = reach(s, design(s, n))
    back = trans(0.0, 0.0, -STANDOFF)  # v -> c: the optical centre behind the object plane
    T_e_c_true, T_e_c_nom = T_e_v_true @ back, s.T_e_v @ back
    T_m_b = pose(np.eye(3), s.dot_m - BOARD.centre)  # board on the plate, centred on the dot
    obj = BOARD.corners()
    K = s.pinhole.K
    R_g2b, t_g2b, R_t2c, t_t2c = [], [], [], []
    for T in reported:
        T_c_b = inv(noisy(T, rng_robot) @ T_e_c_true) @ T_m_b
        img = render_board(s.pinhole, BOARD, T_c_b, rng=rng_image, blur_sigma_px=BLUR_PX,
                           dark=DARK, light=LIGHT, noise_sigma=NOISE_GREY)
        predicted = s.pinhole.project(inv(T @ T_e_c_nom) @ T_m_b, obj)
        corners = find_corners(img, BOARD, predicted)
        if corners is None:
            sensing.lost += 1
            continue
        sensing.errors_px.append(corners - s.pinhole.project(T_c_b, obj))
        ok, rvec, tvec = cv2.solvePnP(obj, corners, K, None, flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            sensing.lost += 1
            continue
        R_g2b.append(T[:3, :3])
        t_g2b.append(T[:3, 3:4])
        R_t2c.append(cv2.Rodrigues(rvec)[0])
        t_t2c.append(tvec.reshape(3, 1))
    out: dict[str, np.ndarray | None] = {}
    for name, flag in OPENCV_METHODS.items():
        def solve(flag: int = flag, unit: float = OPENCV_UNITS[name]) -> np.ndarray:
            R, t = cv2.calibrateHandEye(R_g2b, [v / unit for v in t_g2b], R_t2c,
                                        [v / unit for v in t_t2c], method=flag)
            return pose(np.asarray(R), np.asarray(t).ravel() * unit) @ inv(back)
        out[f"OpenCV {name}"] = _guard(solve) if len(R_g2b) >= 3 else None
    return out


def _guard(solve: Callable[[], np.ndarray]) -> np.ndarray | None:
    """The estimate, or None when the method fails (an error, or a non-finite answer)."""
    try:
        T = solve()
    except (RoblineError, cv2.error, np.linalg.LinAlgError):
        return None
    return T if np.all(np.isfinite(T)) else None


def errors(T_est: np.ndarray, T_true: np.ndarray) -> dict[str, float]:
    """|estimate - truth| per column: x, y, z [mm], theta, tilt [deg], p100 [mm]."""
    d = T_est[:3, 3] - T_true[:3, 3]
    R = T_true[:3, :3].T @ T_est[:3, :3]
    tilt = math.acos(max(-1.0, min(1.0, float(T_est[:3, 2] @ T_true[:3, 2]))))
    p100 = float(np.linalg.norm((T_est - T_true) @ POINT_V))
    return {"x": abs(d[0]) / MM, "y": abs(d[1]) / MM, "z": abs(d[2]) / MM,
            "theta": abs(math.atan2(R[1, 0], R[0, 0])) / DEG, "tilt": tilt / DEG,
            "p100": p100 / MM}


# --------------------------------------------------------------------------- one run


@dataclass
class Result:
    """One (robot, N, seed): each method's errors (None: failed) and the sensing stats."""

    robot: str
    n: int
    seed: int
    errors: dict[str, dict[str, float] | None]
    dots: Sensing
    boards: Sensing
    pattern: Sensing
    seconds: float


_SETUPS: dict[str, Setup] = {}


def run_one(job: tuple[str, int, int]) -> Result:
    robot, n, seed = job
    t0 = time.perf_counter()
    if robot not in _SETUPS:
        _SETUPS[robot] = load_setup(robot)
    s = _SETUPS[robot]
    key = (seed, list(CELLS).index(robot))
    T_true = true_camera(s, np.random.default_rng(np.random.SeedSequence(key)))
    streams = [np.random.default_rng(c) for c in np.random.SeedSequence((*key, n)).spawn(6)]
    dots, boards, pattern = Sensing(), Sensing(), Sensing()
    est = run_robline(s, T_true, n, streams[0], streams[1], dots)
    est |= run_opencv(s, T_true, n, streams[2], streams[3], boards)
    try:  # a view whose dots cannot be told apart fails the method for this seed
        est |= run_robline_pose(s, T_true, n, streams[4], streams[5], pattern)
    except RoblineError:
        est["robline pose"] = None
    errs = {m: (None if est.get(m) is None else errors(est[m], T_true)) for m in METHODS}
    return Result(robot, n, seed, errs, dots, boards, pattern, time.perf_counter() - t0)


# --------------------------------------------------------------------------- report


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    vers = ", ".join(f"{d} {metadata.version(d)}" for d in ("numpy", "opencv-python-headless", "pin"))
    return (f"machine: {cpu} ({os.cpu_count()} CPUs), {platform.platform()}\n"
            f"python {platform.python_version()}, {vers} (cv2 {cv2.__version__})")


def fmt(v: float) -> str:
    if not math.isfinite(v):
        return "nan"
    return f"{v:.4f}" if v < 10 else f"{v:.4g}" if v < 1e5 else f"{v:.1e}"


def table(results: list[Result]) -> list[str]:
    head = ["robot", "N", "method", "ok"] + [f"{c} {u}" for c, u in zip(
        COLUMNS, ("mm", "mm", "mm", "deg", "deg", "mm"))]
    rows: list[list[str]] = []
    for robot in CELLS:
        for n in sorted({r.n for r in results if r.robot == robot}):
            rs = [r for r in results if r.robot == robot and r.n == n]
            for m in METHODS:
                good = [r.errors[m] for r in rs if r.errors[m] is not None]
                row = [robot, str(n), m, f"{len(good)}/{len(rs)}"]
                for c in COLUMNS:
                    if m in ("robline lsq", "robline closed form") and c in ("z", "tilt"):
                        row.append("given" if c == "z" else "0 (model)")
                    elif good:
                        vals = [e[c] for e in good]
                        row.append(f"{fmt(statistics.median(vals))} / {fmt(max(vals))}")
                    else:
                        row.append("-")
                rows.append(row)
            rows.append([])
    w = [max(len(h), *(len(r[i]) for r in rows if r)) for i, h in enumerate(head)]
    right = set(range(3, len(head)))

    def line(cells: list[str]) -> str:
        return "  ".join(c.rjust(w[i]) if i in right else c.ljust(w[i])
                         for i, c in enumerate(cells)).rstrip()

    out = [line(head), line(["-" * x for x in w])]
    out += [line(r) if r else "" for r in rows[:-1]]
    return out


def sensing_lines(results: list[Result]) -> list[str]:
    out = []
    for robot in CELLS:
        rs = [r for r in results if r.robot == robot]
        if not rs:
            continue
        dots = np.concatenate([e for r in rs for e in r.dots.errors_px])
        corners = [e for r in rs for e in r.boards.errors_px]
        cor = np.concatenate(corners) if corners else np.full((1, 2), np.nan)
        lost = sum(r.boards.lost for r in rs)
        n_img = sum(r.n for r in rs)
        out.append(f"{robot}: dot centroid error RMS {np.sqrt(np.mean(dots ** 2)):.4f} px "
                   f"({len(dots)} images); chessboard corner error RMS "
                   f"{np.sqrt(np.nanmean(cor ** 2)):.4f} px ({len(corners)} images, "
                   f"{lost} of {n_img} without a board found)")
        read = [e for r in rs for e in r.pattern.errors_px]
        if read:
            pat = np.concatenate(read)
            unread = sum(r.pattern.lost for r in rs)
            out.append(f"{robot}: pattern dot centroid error RMS "
                       f"{np.sqrt(np.mean(pat ** 2)):.4f} px ({len(pat)} dots read, "
                       f"{unread} of {len(pat) + unread} out of view or cut by its edge)")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0..M-1 (default 20)")
    ap.add_argument("--poses", type=int, nargs="+", default=[12, 30],
                    help="numbers N of robot poses, multiples of 3 (default 12 30)")
    ap.add_argument("--robots", nargs="+", choices=list(CELLS), default=list(CELLS))
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                    help="worker processes (default 2)")
    ap.add_argument("--quick", action="store_true", help="4 seeds, N = 12 only")
    ap.add_argument("--tilted", action="store_true",
                    help="the true camera also tilted (each of X, Y within +-0.3 deg)")
    args = ap.parse_args(argv)
    global TILTED
    TILTED = args.tilted
    if args.quick:
        args.seeds, args.poses = 4, [12]
    if any(n < 3 or n % 3 for n in args.poses):
        ap.error("--poses: each N must be a multiple of 3, at least 3")
    t0 = time.perf_counter()
    jobs = [(robot, n, seed) for robot in args.robots for n in args.poses
            for seed in range(args.seeds)]
    if args.jobs > 1:
        with Pool(args.jobs) as pool:
            results = list(pool.imap_unordered(run_one, jobs))
    else:
        results = [run_one(j) for j in jobs]
    results.sort(key=lambda r: (r.robot, r.n, r.seed))
    wall = time.perf_counter() - t0
    print(machine())
    print(f"{args.seeds} seeds x N = {' and '.join(map(str, args.poses))} poses per robot; "
          f"robot noise sigma {REPEATABILITY / 3 / MM * 1e3:.2f} um per axis, "
          f"{REPEATABILITY / 3 / NOISE_ARM * 1e6:.1f} urad per axis; true camera TCF off by "
          f"+-{DEV_XY / MM:g} mm, +-{DEV_Z / MM:g} mm in z, +-{DEV_ANGLE / DEG:g} deg"
          + (f", tilted +-{DEV_TILT / DEG:g} deg about X and Y" if TILTED else ", not tilted"))
    print("errors |estimate - truth|: median / worst over the seeds; p100: the point 100 mm "
          "along the TCF's X; ok: seeds with an answer\n")
    print("\n".join(table(results)))
    print()
    print("\n".join(sensing_lines(results)))
    cpu = sum(r.seconds for r in results)
    print(f"\nwall time {wall:.1f} s with {args.jobs} worker(s) ({cpu:.1f} s of work)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

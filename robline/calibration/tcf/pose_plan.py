"""`camera_tcf` with `method: pose`: the plan. The camera's TCF as a whole pose (x, y, z and
three angles) from a dot pattern seen in tilted views (a six-axis arm; the fit:
`robline.calibration.tcf.pose_fit`, the run: `pose_stage`).

The stage plans from the live database (the camera's TCF as it has it, the pattern's dots):

- the pattern: the `feature` frames whose parent is the frame `pattern` (default
  `cal_grid`), in name order; their positions in it are the pattern's geometry, which the
  fit takes as exact (a plate printed to microns), while the pattern's pose is fitted;
- locate: the camera straight down over the pattern's centre; its image tells where the
  robot sees the pattern, and every view is planned around that point (so a robot off by
  millimetres keeps the pattern in view);
- focus: `FOCUS_STEPS` looks straight down, the camera moved along its view through
  +-`FOCUS_SPAN`; where the pattern's dots are sharpest is the object plane, and the views
  are centred on it (a robot's error along the view is millimetres before calibration);
- `views` (default 30) views, the first that the arm reaches without a collision of a
  spread set of candidates (`CANDIDATES` per view, one tried after the other): each
  tilted by `tilt` - 5, `tilt`, `tilt` + 5 deg (default
  25) about a horizontal axis in a spread direction, turned about the view axis by a
  spread angle (in yaw order), the pattern's centre up to `across` (default 0.8 mm) off
  the image centre and up to `depth` (default 5 mm) along the view either side of the
  object plane: the views' turns about two axes give the tilts and the yaw, the depths give
  the focus curve along the view.

Before any motion every view is reached and every dot predicted inside the image with
`MARGIN` to spare; the moves are collision-checked. A robot with fewer than six joints
cannot tilt its camera: refused, naming what it can observe (x, y, theta by the paper's
method; z by `tcf_z`'s focus). Units [m], [rad].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from robline.calibration.base import StageContext
from robline.calibration.gates import RobotScale
from robline.calibration.moves import APPROACH, SPEED_SCALE, check_chain, solve
from robline.calibration.options import Gates, StageOptions
from robline.errors import CalibrationError
from robline.geometry import se3
from robline.plan.targets import lift, tcf_on_target
from robline.sensors.camera import CameraModel

STAGE = "camera_tcf"
OPTIONS = (
    "tool",
    "method",
    "pattern",
    "views",
    "tilt",
    "depth",
    "across",
    "speed",
    "max_std",
    "max_change",
    "max_residual",
)
DEFAULT_PATTERN = "cal_grid"
DEFAULT_VIEWS = 30
DEFAULT_TILT = math.radians(25.0)  #: the views' middle tilt; they take it -5, 0, +5 deg
TILT_STEP = math.radians(5.0)
DEFAULT_DEPTH = 5e-3  #: the views reach this far along the view either side [m]
DEFAULT_ACROSS = 0.8e-3  #: and the pattern's centre this far off the image centre [m]
#: the focus looks before the views: the camera moved this far along its view either side
#: of the pattern, in this many steps (a robot's error along the view, millimetres before
#: calibration, puts the pattern off the object plane; the views are centred where it is
#: sharpest) [m]
FOCUS_SPAN, FOCUS_STEPS = 8e-3, 9
MARGIN = 0.75e-3  #: a dot's predicted centre this far inside the image's edge [m]
MIN_DOTS = 3
#: the fit's standard uncertainties: on an accurate arm they are a few um and 0.003 deg (the
#: virtual UR5 without kinematic errors, 30 views); on an uncalibrated one the fit absorbs
#: the arm's error, which changes between the tilted views (a residual of 0.15-0.21 mm RMS,
#: uncertainties 0.014-0.022 mm on the virtual UR5): the limits are a gross fault's, as the
#: local map's; changes and residual as `camera_tcf`'s
DEFAULT_GATES = Gates(
    std_xy=0.03e-3,
    std_theta=math.radians(0.2),
    change_xy=2.0e-3,
    change_theta=math.radians(2.0),
    residual=1.0e-3,
)
#: view orientations tried per view asked for (the rest left out if unreachable)
CANDIDATES = 3
_R2 = (0.7548776662466927, 0.5698402909980532)  #: the R2 sequence's steps (spread views)


@dataclass(frozen=True)
class PoseView:
    """One planned view: joints [rad | m] and each dot's predicted reading in v [m] (M, 2)."""

    q: np.ndarray
    predicted: np.ndarray


@dataclass(frozen=True)
class PoseSetup:
    """Everything the run needs, planned before the first motion."""

    tool: str
    pattern: str
    dots: list[str]
    P: np.ndarray  # (M, 3) the dots in the pattern's frame [m]
    T_m_pattern: np.ndarray  # where the database (or the locate look) has the pattern
    T_e_v: np.ndarray  # the database's camera now
    model: CameraModel
    gates: Gates
    n_views: int
    tilt: float
    depth: float
    across: float
    speed: float
    q_approach: np.ndarray
    locate: PoseView
    scan: list[PoseView]  # the focus looks, FOCUS_HEIGHTS along the view from locate
    views: list[PoseView]
    q_retract: np.ndarray

    @property
    def dots_m(self) -> np.ndarray:
        """The pattern's dots in m where the plan has them (M, 3) [m]."""
        return pattern_points(self.T_m_pattern, self.P)


def pattern_dots(context: StageContext, pattern: str) -> tuple[list[str], np.ndarray]:
    """The pattern's dots (the `feature` frames whose parent is `pattern`, in name order)
    and their positions in its frame (M, 3) [m]; CalibrationError if there are too few."""
    frames = context.db.frames()
    if pattern not in frames:
        raise CalibrationError(
            f"{STAGE} (pose): the cell has no frame {pattern!r} (the dot pattern: a frame "
            "whose child features are its dots; name it with `pattern:`)"
        )
    names = sorted(n for n, f in frames.items() if f.parent == pattern and f.kind == "feature")
    if len(names) < MIN_DOTS:
        raise CalibrationError(
            f"{STAGE} (pose): the pattern {pattern!r} has {len(names)} dot(s) (features "
            f"under it); the whole pose needs at least {MIN_DOTS}, not in a line"
        )
    T_p_m = se3.inv(context.robot.T_m_frame(pattern))
    P = np.array([(T_p_m @ context.robot.T_m_frame(n))[:3, 3] for n in names])
    return names, P


def pattern_points(T_m_pattern: np.ndarray, P: np.ndarray) -> np.ndarray:
    """The dots `P` (M, 3) of a pattern at `T_m_pattern`, in m (M, 3) [m]."""
    out: np.ndarray = P @ T_m_pattern[:3, :3].T + T_m_pattern[:3, 3]
    return out


def predict(T_m_e: np.ndarray, T_e_v: np.ndarray, dots_m: np.ndarray) -> np.ndarray:
    """Each dot's reading (X, Y) in v [m] (M, 2) with the flange at `T_m_e` [m]."""
    T_v_m = se3.inv(T_m_e @ T_e_v)
    out: np.ndarray = (dots_m @ T_v_m[:3, :3].T + T_v_m[:3, 3])[:, :2]
    return out


def view_orientations(n: int, tilt: float, R0: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """N view orientations of the camera TCF in m from `R0` (straight down): tilted by
    `tilt` - 5, `tilt`, `tilt` + 5 deg about horizontal axes in R2-spread directions and
    turned about the view by R2-spread angles, in the order of the turn; each with its
    spread coordinate in [0, 1) for the offsets."""
    out = []
    for i in range(n):
        a, b = (0.25 + i * _R2[0]) % 1.0, (0.75 + i * _R2[1]) % 1.0
        phi = 2 * math.pi * a
        axis = np.array([math.cos(phi), math.sin(phi), 0.0])
        R = pin.exp3(axis * (tilt + TILT_STEP * (i % 3 - 1))) @ R0 @ se3.rot_z(2 * math.pi * b)
        out.append((b - 0.5, R, (a + b) % 1.0))
    out.sort(key=lambda t: t[0])
    return [(R, c) for _, R, c in out]


def plan_pose(
    options: Mapping[str, Any], context: StageContext, centre_shift: np.ndarray | None = None
) -> PoseSetup:
    """Check the options and plan every view (no motion). `centre_shift` (3,) [m]: how far
    from the database's the locate look saw the pattern, in m."""
    opts = StageOptions(STAGE, options, OPTIONS)
    robot = context.robot
    cams = [n for n, t in robot.tools.items() if t.kind == "camera"]
    tool = opts.name("tool", cams[0] if len(cams) == 1 else None)
    if tool is None or tool not in robot.tools or robot.tools[tool].kind != "camera":
        raise CalibrationError(
            f"{STAGE}: name the camera with `tool:` (cameras: {', '.join(cams) or 'none'})"
        )
    if len(robot.robot.lower) < 6:
        raise CalibrationError(
            f"{STAGE} (pose): a robot of {len(robot.robot.lower)} joints cannot tilt its "
            "camera, and without tilted views the tilts are not observed; use the paper's "
            "method (method: lsq: x, y, theta) and tcf_z's focus (z)"
        )
    opts.choice("method", "pose", ("pose",))
    pattern = opts.name("pattern", DEFAULT_PATTERN) or DEFAULT_PATTERN
    names, P = pattern_dots(context, pattern)
    n_views = opts.integer("views", DEFAULT_VIEWS, 6, 500)
    tilt = opts.quantity("tilt", DEFAULT_TILT, "angle", math.radians(10.0), math.radians(45.0))
    depth = opts.quantity("depth", DEFAULT_DEPTH, "length", 1e-3, 20e-3)
    across = opts.quantity("across", DEFAULT_ACROSS, "length", 0.0, 5e-3)
    speed = opts.percent("speed", SPEED_SCALE)
    gates = opts.gates(RobotScale.of(robot).gates(DEFAULT_GATES))
    model = CameraModel.from_tool(robot.tools[tool].params)
    T_e_v = robot.T_e_tcf(tool)
    T_m_p = robot.T_m_frame(pattern).copy()
    if centre_shift is not None:
        T_m_p[:3, 3] += centre_shift
    dots_m = pattern_points(T_m_p, P)
    T_c = tcf_on_target(se3.pose(T_m_p[:3, :3], dots_m.mean(axis=0)))  # straight down
    half = np.array(model.field_of_view) / 2 - MARGIN

    def view(T_m_v: np.ndarray, seed: np.ndarray, what: str) -> PoseView:
        q = solve(robot, T_m_v, tool, seed, what)
        pred = predict(robot.robot.fk(q), T_e_v, dots_m)
        over = float(np.max(np.abs(pred) - half))
        if over > 0:
            raise CalibrationError(
                f"{STAGE} (pose): at {what} a dot of {pattern!r} would be {over * 1e3:.3f} mm "
                "beyond the view: lower `across` or `tilt`, or use a smaller pattern"
            )
        return PoseView(q, pred)

    q_approach = solve(
        robot, lift(T_c, APPROACH), tool, context.q, "the approach above the pattern"
    )
    locate = view(T_c, q_approach, "the look straight down at the pattern")
    scan, q = [], locate.q
    for k, h in enumerate(np.linspace(-FOCUS_SPAN, FOCUS_SPAN, FOCUS_STEPS)):
        scan.append(view(T_c @ se3.trans(0.0, 0.0, float(h)), q, f"focus look {k + 1}"))
        q = scan[-1].q
    views: list[PoseView] = []
    skipped: list[str] = []
    q = scan[-1].q
    candidates = view_orientations(CANDIDATES * n_views, tilt, T_c[:3, :3])
    for i, (R, c) in enumerate(candidates):
        r = across * math.sqrt((0.5 + i * _R2[1]) % 1.0)
        off = np.array(
            [r * math.cos(2 * math.pi * c), r * math.sin(2 * math.pi * c), depth * (2 * c - 1)]
        )
        what = f"view {len(views) + 1}"
        try:  # a view the arm cannot reach, or not without a collision, is left out
            w = view(se3.pose(R, T_c[:3, 3] - R @ off), q, what)
            check_chain(context, [(w.q, what)], speed, q)
        except CalibrationError as exc:
            skipped.append(str(exc))
            continue
        views.append(w)
        q = w.q
        if len(views) == n_views:
            break
    if len(views) < n_views:
        raise CalibrationError(
            f"{STAGE} (pose): only {len(views)} of {n_views} views reachable without a "
            f"collision from {len(candidates)} tried (the first refused: {skipped[0]}); "
            "lower `tilt` or `views`, or move the pattern to a clearer place"
        )
    q_retract = solve(
        robot, lift(robot.fk_tcf(q, tool), APPROACH), tool, q, "the retract above the pattern"
    )
    return PoseSetup(
        tool,
        pattern,
        names,
        P,
        T_m_p,
        T_e_v,
        model,
        gates,
        n_views,
        tilt,
        depth,
        across,
        speed,
        q_approach,
        locate,
        scan,
        views,
        q_retract,
    )


__all__ = [
    "OPTIONS",
    "PoseSetup",
    "PoseView",
    "pattern_dots",
    "pattern_points",
    "plan_pose",
    "predict",
]

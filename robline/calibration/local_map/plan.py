"""The local map stage's plan: every look at a region's features, checked before any motion
(the stage: `robline.calibration.local_map.stage`).

The stage plans from the live database: for each mapping feature of the region (default:
every feature frame inside the region's footprint, 0 <= x <= size_x, 0 <= y <= size_y in
the region frame, that is not on a part: a part's fiducials move with it), the camera's
TCF is commanded over the feature where the database has it, once per camera yaw in
`turns` (default 0, -60, -120 deg about the feature's Z, or 0, 60, 120 where those move
the arm behind its last joint less: a Panda's last joint parks near a limit; more than
one yaw per feature tells the flange's turn from its shift, `robline.compensation.model`),
`repeats` sweeps (each look a fresh move, so the robot's repeatability averages). After
the first sweep, each look puts the dot at `offset` from the image centre (default 4 mm, in
directions spread over the sweeps and yaws; 0: at the centre): the camera is commanded
over where the first sweep saw the feature at that yaw, shifted in its own axes, so the
robot's error (up to a few mm) does not push the dot out of view. The offsets are what
lets the map fit the camera's yaw (`robline.compensation.model`); without them it has none.
In the first sweep each look at a board dot is followed by a defocused one, the camera
raised `defocus` (default 8 mm, within the camera's view depth; 0: none) straight up: it
sees the dot that much farther along its leaning axis, which gives the map's lean term
(eq. 6), the correction of points at another lever than the camera's (a held part).
Every look
uses one arm branch (`branch`, e.g. {elbow: right}; default: the one nearest the robot's
joints now): a map holds for the branch it was made in, and the planner uses it only
there. A feature raised above the board (a dot on a gauge post, `fit.RAISED`) is
looked at the same way and gives the map's tilt term (`robline.compensation.model`, eq. 4). A
move between two looks that would collide (the vacuum beside the camera skims a tall
part at the camera's working height) goes through two configurations lifted by the
approach height. A (feature, yaw) the arm cannot reach is skipped (listed in
the correction); a feature with no reachable yaw, too few features, or a set that no model
can be fitted to is refused before any motion, and every move is collision-checked first.

The camera takes the dot nearest where it is expected, within `search` of it (v, [m] in its
vision frame; another dot in view, a part's fiducial, does not count); a look whose dot is
cut by the image's border (the robot that far off: 6 mm on one cell in 400) is moved over
the dot's rough centre and taken again (the reading's `shift`); `result` fits the candidate
models to the features not held out (`holdout`), picks one by leave-one-feature-out, scores
it on the held-out features, gates it and returns the correction: no frame moves; the
region's model (JSON, `LocalMap.to_json` plus the branch, the flange domain mapped and the
statistics) is written with its revision. Units [m], [rad].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from robline.calibration.base import StageContext
from robline.calibration.gates import RobotScale
from robline.calibration.local_map.fit import (
    CANDIDATES,
    RAISED,
    CameraTilt,
    Lever,
    Readings,
    plane_of,
)
from robline.calibration.local_map.joint import LOOKS
from robline.calibration.local_map.looks import Look, checked, ik, offset_at, offset_look
from robline.calibration.local_map.select import score
from robline.calibration.moves import APPROACH, SPEED_SCALE
from robline.calibration.options import Gates, StageOptions
from robline.errors import CalibrationError, RoblineError, UnitError
from robline.geometry import se3
from robline.geometry.footprint import in_footprint
from robline.geometry.units import to_si
from robline.plan.targets import lift, tcf_on_target
from robline.robot.ik import Configuration
from robline.sensors.camera import CameraModel

STAGE = "local_map"
OPTIONS = (
    "region",
    "features",
    "camera",
    "turns",
    "repeats",
    "offset",
    "defocus",
    "holdout",
    "models",
    "lever",
    "branch",
    "search",
    "speed",
    "max_std",
    "max_change",
    "max_residual",
)
#: repeat scatter well above the robot's repeatability; corrections as large as the camera
#: could have seen at all (its search radius, 8 mm: an uncompensated robot's error in a
#: region reaches 6 mm in the tails, seed 60 of the Monte Carlo); a held-out RMS miss only
#: a gross fault gives (the map's own on the virtual SCARA: about 0.01 mm)
DEFAULT_GATES = Gates(
    std_xy=0.03e-3,
    std_theta=math.radians(1.0),
    change_xy=8.0e-3,
    change_theta=math.radians(1.0),
    residual=0.05e-3,
)
DEFAULT_TURNS = (0.0, math.radians(-60.0), math.radians(-120.0))
#: the candidates tried without `models`: the polynomials. The kinematic map is asked for
#: (`models: all`, or by name): on the SCARA its leave-one-out beats joint_harmonic at the
#: camera's points while its parts land worse (seeds 1000-1199: 95.0 % against 99.42 %, the
#: cylinder's mean 0.029 against 0.018 mm), on the UR5 it is the better map (91.4 -> 96.5 %)
DEFAULT_MODELS = tuple(n for n, (c, _, _) in CANDIDATES.items() if c != "kinematic")
#: the mirrored turns (0, 60, 120 deg) are taken when the default ones swing the arm behind
#: the last joint by this much more [rad | m] between two looks: a change of posture (the
#: Panda's, 55 deg at its last joint's limit), not the circle an offset camera's flange
#: turns on (a few degrees either way on the SCARA and the UR5: a tie, the default)
TURN_MARGIN = math.radians(20.0)
DEFAULT_REPEATS = 5  #: sweeps: the map's noise at a point goes as 1 / sqrt(sweeps)
SEARCH = 8e-3  #: the nearest dot farther than this from where it is expected is refused [m]
OFFSET = 4e-3  #: the dot's offset from the image centre in the later sweeps' looks [m]
DEFOCUS = 8e-3  #: how far the defocused looks raise the camera over a board dot [m]


@dataclass(frozen=True)
class MapSetup:
    """Everything the run needs, planned before the first motion."""

    region: str
    camera: str
    search_px: int
    features: list[str]
    holdout: list[str]
    turns: list[float]
    repeats: int
    offset: float  # [m] the dot's offset in the later sweeps (0: at the centre)
    defocus: float  # [m] the defocused looks' raise (0: none)
    candidates: list[str]
    lever: Lever  # the camera's lever correction: fitted, shared from another map, or none
    lever_from: str | None  # the region whose map fitted the shared lever (None: not shared)
    lever_model: dict[str, Any] | None  # that map as stored if kinematic (a joint fit)
    camera_tilt: CameraTilt  # the camera's tilt: fitted if seen (None), or shared with the lever
    gates: Gates
    speed: float
    configuration: Configuration
    T_e_v: np.ndarray  # the camera's TCF as the database has it
    model: CameraModel
    p_m: dict[str, np.ndarray]  # each feature's position in m [m] (the database's)
    q_approach: np.ndarray
    looks: list[Look]
    q_retract: np.ndarray
    skipped: list[tuple[str, float, str]]  # (feature, turn, why) not reachable

    @property
    def fits_yaw(self) -> bool:
        """Whether the map fits the camera's yaw: with its lever, from looks at offsets."""
        return self.lever is not False and self.offset > 0.0 and self.repeats > 1


def _names(opts: StageOptions, key: str, default: list[str]) -> list[str]:
    v = opts.raw.get(key, default)
    if not isinstance(v, list) or not all(isinstance(n, str) and n for n in v):
        raise CalibrationError(f"{STAGE}: option {key!r} must be a list of names, found {v!r}")
    if len(set(v)) != len(v):
        raise CalibrationError(f"{STAGE}: option {key!r} names a feature twice: {v}")
    return list(v)


def _arm_motion(
    robot: Any, feature: str, cam: str, turns: list[float], q: np.ndarray, conf: Any
) -> float:
    """How far [rad | m] the joints before the last move over the camera's `turns` at
    `feature` (the largest change between looks, each seeded by the one before, the first by
    `q`; inf if a look cannot be reached)."""
    prev = None
    most = 0.0
    for t in turns:
        T_v = tcf_on_target(robot.T_m_frame(feature) @ se3.pose(se3.rot_z(t), (0.0, 0.0, 0.0)))
        try:
            q, conf = ik(robot, T_v, cam, q, conf)
        except RoblineError:
            return math.inf
        if prev is not None:
            most = max(most, float(np.max(np.abs(q[:-1] - prev[:-1]))))
        prev = q
    return most


def _turns(opts: StageOptions) -> list[float] | None:
    """The `turns` given (None: the default, chosen by the plan with `_arm_motion`)."""
    raw = opts.raw.get("turns")
    if raw is None:
        return None
    if not isinstance(raw, list) or not raw:
        raise CalibrationError(
            f"{STAGE}: option 'turns' must be a list of camera yaws (deg), found {raw!r}"
        )
    try:
        turns = [to_si(t, "angle") for t in raw]
    except UnitError as exc:
        raise CalibrationError(f"{STAGE}: option 'turns': {exc}") from exc
    if any(abs(t) > 2 * math.pi for t in turns):
        raise CalibrationError(
            f"{STAGE}: option 'turns': each yaw lies in [-360, 360] deg, found {raw!r}"
        )
    return turns


def _choose(opts: StageOptions, context: StageContext) -> tuple[str, list[str], str]:
    frames = context.db.frames()
    regions = [n for n, f in frames.items() if f.kind == "region"]
    region = opts.name("region", None)
    if region is None or region not in frames or frames[region].kind != "region":
        raise CalibrationError(
            f"{STAGE}: name the region to map with `region:` (regions: "
            f"{', '.join(regions) or 'none'})"
            + (f"; {region!r} is not one" if region is not None else "")
        )
    size = frames[region].attrs.get("size")
    if size is None or len(size) < 2:
        raise CalibrationError(
            f"{STAGE}: region {region!r} has no `size` (its footprint "
            "[x, y] from its origin): give it one in the cell file"
        )
    robot = context.robot
    T_r_m = se3.inv(robot.T_m_frame(region))

    def offside(n: str) -> bool:
        return not in_footprint(T_r_m @ robot.T_m_frame(n), (float(size[0]), float(size[1])))

    def on_part(n: str) -> str | None:
        up = frames[n].parent
        while up is not None and up in frames:
            if frames[up].kind == "part":
                return up
            up = frames[up].parent
        return None

    default = [
        n
        for n, f in frames.items()
        if f.kind == "feature" and not offside(n) and on_part(n) is None
    ]
    features = _names(opts, "features", default)
    for f in features:
        if f not in frames or frames[f].kind != "feature":
            raise CalibrationError(f"{STAGE}: {f!r} is not a feature frame of the cell")
        if on_part(f) is not None:
            raise CalibrationError(
                f"{STAGE}: feature {f!r} is on part {on_part(f)!r} and moves "
                "with it: map with features fixed on the board"
            )
        if offside(f):
            p = (T_r_m @ robot.T_m_frame(f))[:2, 3] * 1e3
            raise CalibrationError(
                f"{STAGE}: feature {f!r} lies outside the footprint of "
                f"{region!r} (at {p[0]:.1f}, {p[1]:.1f} mm in it; size "
                f"{size[0] * 1e3:g} x {size[1] * 1e3:g} mm)"
            )
    tools = robot.tools
    cams = [n for n, t in tools.items() if t.kind == "camera"]
    cam = opts.name("camera", cams[0] if len(cams) == 1 else None)
    if cam is None or cam not in cams:
        raise CalibrationError(
            f"{STAGE}: name the camera with `camera:` (cameras: {', '.join(cams) or 'none'})"
        )
    return region, features, cam


@dataclass(frozen=True)
class SharedCamera:
    """What another region's map fitted of the camera, which is the camera's and not a
    region's: its lever correction `eps` (eps_x, eps_y) [m], its own tilt `camera_tilt`
    (tx, ty) [rad] (None: that map fitted none), and that `region`."""

    region: str
    eps: tuple[float, float]
    camera_tilt: tuple[float, float] | None
    #: that map as stored, if it is a kinematic one with its looks (for a joint fit)
    model: dict[str, Any] | None = None


def shared_camera(context: StageContext, region: str, camera: str) -> SharedCamera | None:
    """The newest map of `camera` in the database, not `region`'s own, that fitted the
    camera's lever itself (`SharedCamera`); None if no map has. A region's map then keeps
    the lever and the camera's tilt, and fits its own constant turn: the board's turn
    relative to that region's (compensation.model, "The camera's lever")."""
    best: tuple[int, SharedCamera] | None = None
    snap = context.db.snapshot()
    for name, rec in snap.frames.items():
        if rec.kind != "region" or name == region:
            continue
        model = snap.region_model(name)
        rev = snap.model_revision(name)
        corr = None if model is None else (model.get("tcf") or {}).get(camera)
        if model is None or rev is None or corr is None or len(corr) < 2:
            continue
        polynomial = model.get("coordinates") != "kinematic"  # a kinematic map fits its turn
        if (polynomial and model.get("theta_constant", True)) or model.get("lever_from"):
            continue  # it did not fit the lever itself
        tilt = model.get("camera_tilt") or []
        if best is None or rev > best[0]:
            best = (
                rev,
                SharedCamera(
                    name,
                    (float(corr[0]), float(corr[1])),
                    (float(tilt[0]), float(tilt[1])) if len(tilt) == 2 else None,
                    None if polynomial or LOOKS not in model else dict(model),
                ),
            )
    return None if best is None else best[1]


def plan_map(
    options: Mapping[str, Any], context: StageContext, design_check: bool = True
) -> MapSetup:
    """Check the options and plan every look (no motion); refuse what cannot work.
    `design_check` False: the looks are not scored for whether a model can be fitted
    (a caller that only counts or times them; about a second of a check's time)."""
    opts = StageOptions(STAGE, options, OPTIONS)
    region, features, cam = _choose(opts, context)
    if not features:
        raise CalibrationError(
            f"{STAGE}: region {region!r} has no mapping features (frames of "
            "kind feature in its footprint, not on a part)"
        )
    holdout = _names(opts, "holdout", [])
    unknown = [f for f in holdout if f not in features]
    if unknown:
        raise CalibrationError(
            f"{STAGE}: held-out features {unknown} are not among the mapping features {features}"
        )
    given_turns = _turns(opts)
    repeats = opts.integer("repeats", DEFAULT_REPEATS, 1, 100)
    if opts.raw.get("models") == "all":  # the polynomials and the kinematic map
        candidates = list(CANDIDATES)
    else:
        candidates = _names(opts, "models", list(DEFAULT_MODELS))
    bad = [c for c in candidates if c not in CANDIDATES]
    if bad:
        raise CalibrationError(f"{STAGE}: unknown models {bad}; models: {', '.join(CANDIDATES)}")
    lever: Lever = opts.boolean("lever", True)
    lever_from, lever_model = None, None
    camera_tilt: CameraTilt = None
    if lever is True:  # the camera's lever is the camera's: share it if a map already fitted it
        shared = shared_camera(context, region, cam)
        if shared is not None:
            lever_from, lever, camera_tilt = shared.region, shared.eps, shared.camera_tilt
            lever_model = shared.model
    branch = opts.raw.get("branch")
    try:
        conf: Configuration | None = None if branch is None else Configuration(**branch)
    except TypeError as exc:
        raise CalibrationError(
            f"{STAGE}: option 'branch' must be a mapping of shoulder, "
            f"elbow, wrist (e.g. {{elbow: right}}), found {branch!r}"
        ) from exc
    speed = opts.percent("speed", SPEED_SCALE)
    gates = opts.gates(RobotScale.of(context.robot).gates(DEFAULT_GATES, "repeatability"))
    search = opts.quantity("search", SEARCH, "length", 0.5e-3, 0.02)
    robot = context.robot
    T_e_v = robot.T_e_tcf(cam)
    cam_model = CameraModel.from_tool(robot.tools[cam].params)
    p_m = {f: robot.T_m_frame(f)[:3, 3] for f in features}
    q = np.asarray(context.q, dtype=float)
    turns = given_turns
    if turns is None:  # the way the arm behind the last joint moves least (a tie: default)
        default, mirrored = list(DEFAULT_TURNS), [-t for t in DEFAULT_TURNS]
        motion = max(_arm_motion(robot, f, cam, default, q, conf) for f in features)
        turns = default  # the mirrored ones are looked at only when the default ones swing
        if motion > TURN_MARGIN:
            mirror = max(_arm_motion(robot, f, cam, mirrored, q, conf) for f in features)
            turns = mirrored if mirror < motion - TURN_MARGIN else default
    per_feature: dict[str, list[tuple[float, np.ndarray, np.ndarray]]] = {}
    skipped: list[tuple[str, float, str]] = []
    for f in features:
        got = []
        for t in turns:
            T_v = tcf_on_target(robot.T_m_frame(f) @ se3.pose(se3.rot_z(t), (0.0, 0.0, 0.0)))
            try:
                qf, c = ik(robot, T_v, cam, q, conf)
            except RoblineError as exc:
                skipped.append((f, t, str(exc)))
                continue
            q, conf = qf, conf or c
            got.append((t, qf, T_v))
        if not got:
            raise CalibrationError(
                f"{STAGE}: the camera cannot look at feature {f!r} at any "
                f"yaw of {[round(math.degrees(t), 3) for t in turns]} deg "
                f"({skipped[-1][2]}): drop it or change `turns`"
            )
        per_feature[f] = got
    assert conf is not None  # every feature has a look
    offset = opts.quantity("offset", OFFSET, "length", 0.0, 5e-3)
    defocus = opts.quantity("defocus", DEFOCUS, "length", 0.0, 10e-3)
    plane = plane_of(p[2] for p in p_m.values())
    fit_names = [f for f in features if f not in holdout]
    if len(fit_names) < 3:
        raise CalibrationError(
            f"{STAGE}: {len(fit_names)} features to fit (after holding out "
            f"{len(holdout)}); a map needs at least 3: add features"
        )
    looks: list[Look] = []
    for r in range(repeats):
        order = features if r % 2 == 0 else features[::-1]
        for k, f in enumerate(order):
            seq = per_feature[f] if k % 2 == 0 else per_feature[f][::-1]  # less wrist travel
            for t, qf, T_v in seq:
                o = offset_at(offset, r, turns.index(t), len(turns), repeats)
                qo, o = offset_look(robot, T_v, o, cam, qf, conf)
                looks.append(Look(f, t, r, qo, T_v @ se3.trans(-o[0], -o[1], 0.0), offset=o))
                if r == 0 and defocus > 0.0 and abs(p_m[f][2] - plane) <= RAISED:
                    T_up = lift(T_v, defocus)
                    looks.append(
                        Look(
                            f,
                            t,
                            r,
                            ik(
                                robot,
                                T_up,
                                cam,
                                qf,
                                conf,
                                f"the camera {defocus * 1e3:g} mm above {f!r}",
                            )[0],
                            T_up,
                            depth=defocus,
                        )
                    )
    first, last = looks[0], looks[-1]
    q_approach = ik(
        robot,
        lift(first.T_m_v, APPROACH),
        cam,
        context.q,
        conf,
        f"the approach above {first.feature!r}",
    )[0]
    q_retract = ik(robot, lift(last.T_m_v, APPROACH), cam, last.q, conf, "the retract")[0]
    looks = checked(
        looks, q_approach, lift(first.T_m_v, APPROACH), q_retract, context, cam, conf, speed
    )
    setup = MapSetup(
        region,
        cam,
        round(search / cam_model.pixel_size_xy[0]),
        features,
        holdout,
        turns,
        repeats,
        offset,
        defocus,
        candidates,
        lever,
        lever_from,
        lever_model,
        camera_tilt,
        gates,
        speed,
        conf,
        T_e_v,
        cam_model,
        p_m,
        q_approach,
        looks,
        q_retract,
        skipped,
    )
    if design_check:
        _check_design(setup, robot)
    return setup


def planned_readings(s: MapSetup, robot: Any, jacobian: Any = None) -> Readings:
    """The readings the fit would get from the planned looks (held-out features left out)
    if the robot had no error and the camera no noise: each dot where the look expects it
    (`jacobian`: the robot's, for a kinematic map)."""
    fit = [k for k in s.looks if k.feature not in s.holdout]
    return Readings.of(
        [robot.robot.fk(k.q) for k in fit],
        [k.offset for k in fit],
        [s.p_m[k.feature] for k in fit],
        s.T_e_v,
        [k.feature for k in fit],
        [k.q for k in fit],
        depth=[k.depth for k in fit],
        jacobian=jacobian,
    )


def _check_design(s: MapSetup, robot: Any) -> None:
    """Refuse a set of looks from which no candidate model can be scored (the design only
    depends on where the flange goes, so this is known before any motion)."""
    d = planned_readings(s, robot)
    scores = []
    for c in s.candidates:  # the first one that can be scored will do
        scores.append(score(d, c, s.lever, s.fits_yaw, s.camera_tilt))
        if scores[-1].mse is not None:
            return
    why = "; ".join(f"{sc.model}: {sc.why}" for sc in scores)
    raise CalibrationError(
        f"{STAGE}: the planned looks at {len(set(d.feature))} features "
        f"of {s.region!r} cannot determine any model ({why})"
    )


__all__ = [
    "DEFAULT_GATES",
    "DEFAULT_MODELS",
    "DEFAULT_REPEATS",
    "DEFAULT_TURNS",
    "OPTIONS",
    "STAGE",
    "MapSetup",
    "SharedCamera",
    "plan_map",
    "planned_readings",
    "shared_camera",
]

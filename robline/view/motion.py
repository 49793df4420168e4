"""The job's motion as the viewer plays it: each moving joint's pose at a view rate, the
steps and the marks on the timeline (picks, places, touches), and each part's phases
(lying where it is, or held by the tool).

The source is a run's executed timeline (`robline.trajectory.timeline`, calibration moves
included) or its trajectory file (`robline run --trajectory`), resampled at `period`.
Poses come from the robot model's forward kinematics (Pinocchio) of the commanded
joints, in world [m], as (x, y, z, qx, qy, qz, qw).

**Held parts.** When a tool's suction switches on, the part it picks is the one whose
top centre (its frame, at its bottom centre, raised by its height along its Z) lies
nearest the tool's TCF, within `GRIP_REACH`; from then until the suction switches off
it moves rigidly with the joint carrying the flange, and stays where it was let go.
The parts' first poses are the scene revision's (robline's model, not the truth).

**Nominal, as commanded.** The robot is drawn by its nominal model at the joints it was
commanded. Where a local map pre-corrected a goal, the drawn tool stands off the goal by
the map's correction (the robot's error the map predicts: up to ~2.3 mm on the shipped
SCARA's boards), and so does a part it carries and lets go; the placements layer shows
where the parts truly landed (the run report).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from robline.errors import RoblineError
from robline.tolerances import VIEW_GRIP_REACH
from robline.trajectory.csvio import TrajectoryFile
from robline.trajectory.timeline import Timeline, resample
from robline.view.scene import Scene

__all__ = ["GRIP_REACH", "VIEW_PERIOD", "Mark", "Motion", "PartPhase", "Step", "motion_of"]

VIEW_PERIOD = 0.04  #: [s] the viewer's default frame period (25 frames a second)
MAX_FRAMES = 40_000  #: more frames than this: the period grows to keep the file small
GRIP_REACH = VIEW_GRIP_REACH  #: [m] how far from a part's top a switching suction picks it up


@dataclass(frozen=True)
class Step:
    """A step on the timeline: 1-based index, label, first and last time [s]."""

    index: int
    label: str
    start: float
    end: float


@dataclass(frozen=True)
class Mark:
    """An event marked on the timeline: `kind` pick, place or touch, at `time` [s]."""

    kind: str
    time: float
    label: str


@dataclass(frozen=True)
class PartPhase:
    """From `start` [s] until the next phase, a part lies at `T` (world [m], `joint` None)
    or is held: `T` in the frame of robot joint `joint`."""

    start: float
    T: np.ndarray
    joint: int | None = None


@dataclass
class Motion:
    """The job to play: `t` (N,) [s], `poses` (N, J, 7) of the joints `joints` (world,
    x y z qx qy qz qw [m]), the steps, the marks and each part's phases."""

    t: np.ndarray
    joints: list[int]
    poses: np.ndarray
    steps: list[Step]
    marks: list[Mark]
    parts: dict[str, list[PartPhase]] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0


@dataclass(frozen=True)
class _Samples:
    """What both sources give: times, joints, each sample's step and label and event,
    and each I/O tool's state."""

    t: np.ndarray
    q: np.ndarray
    step: list[int]
    label: list[str]
    event: list[str]
    io: Mapping[str, np.ndarray]


def _from_timeline(timeline: Timeline, period: float) -> _Samples:
    s = resample(timeline, period)
    segs = timeline.segments
    step = [segs[i].step + 1 for i in s.segment]
    label = [segs[i].label for i in s.segment]
    event = ["end" if e else segs[i].kind for i, e in zip(s.segment, s.end)]
    return _Samples(s.t, s.q, step, label, event, s.io)


def _from_file(f: TrajectoryFile, period: float) -> _Samples:
    if len(f.t) == 0:
        raise RoblineError("the trajectory file holds no samples")
    dt = float(np.median(np.diff(f.t))) if len(f.t) > 1 else period
    every = max(1, round(period / dt)) if dt > 0 else 1
    keep = list(range(0, len(f.t), every))
    if keep[-1] != len(f.t) - 1:
        keep.append(len(f.t) - 1)
    # keep every switching of an output, whatever the decimation
    for state in f.io.values():
        keep += [int(i) for i in np.flatnonzero(np.diff(state.astype(int))) + 1]
    k = np.array(sorted(set(keep)))
    return _Samples(
        f.t[k],
        f.q[k],
        [f.step[i] for i in k],
        [f.label[i] for i in k],
        [f.event[i] for i in k],
        {tool: state[k] for tool, state in f.io.items()},
    )


def motion_of(
    scene: Scene, source: Timeline | TrajectoryFile, period: float = VIEW_PERIOD
) -> Motion:
    """The motion of a run (module docstring) on the robot of `scene`, at `period` [s]."""
    if not period > 0:
        raise RoblineError(f"the view's frame period must be > 0 s, found {period!r}")
    if isinstance(source, Timeline):
        if not source.segments:
            raise RoblineError("nothing was executed: the run's timeline is empty")
        period = max(period, source.duration / MAX_FRAMES)
        s = _from_timeline(source, period)
    else:
        if len(source.t) > 1:
            period = max(period, float(source.t[-1] - source.t[0]) / MAX_FRAMES)
        s = _from_file(source, period)
    model = scene.robot.model
    if s.q.shape[1] != model.nq:
        raise RoblineError(
            f"the motion has {s.q.shape[1]} joints, robot {scene.robot.name!r} has {model.nq}"
        )
    joints = sorted(
        {int(v.parent.split(":")[1]) for v in scene.visuals if v.parent.startswith("joint:")}
        | {scene.tool_joint}
    )
    data = model.createData()
    T_w_m = pin.SE3(scene.T_world_m)
    poses = np.empty((len(s.t), len(joints), 7))
    for n, q in enumerate(s.q):
        pin.forwardKinematics(model, data, q)
        for k, j in enumerate(joints):
            poses[n, k] = pin.SE3ToXYZQUAT(T_w_m * data.oMi[j])
    return Motion(
        s.t,
        joints,
        poses,
        _steps(s),
        _marks(s),
        _part_phases(scene, s, joints, poses),
    )


def _steps(s: _Samples) -> list[Step]:
    out: list[Step] = []
    for i, (t, step, label) in enumerate(zip(s.t, s.step, s.label)):
        if out and out[-1].index == step and out[-1].label == label:
            out[-1] = Step(step, label, out[-1].start, float(t))
        elif i == 0 or s.event[i] != "end":
            out.append(Step(step, label, float(t), float(t)))
    return out


def _switches(s: _Samples) -> list[tuple[int, str, bool]]:
    """Every output switching: (sample index, tool, on), in time order."""
    return sorted(
        (int(i), tool, bool(state[i]))
        for tool, state in s.io.items()
        for i in np.flatnonzero(np.diff(state.astype(int))) + 1
    )


def _marks(s: _Samples) -> list[Mark]:
    out: list[Mark] = []
    for i, tool, on in _switches(s):
        kind = "pick" if on else "place"
        label = f"{kind}: {tool} {'on' if on else 'off'} ({s.label[i]})"
        out.append(Mark(kind, float(s.t[i]), label))
    touching = False
    for k, e in enumerate(s.event):
        if e == "touch" and not touching:
            out.append(Mark("touch", float(s.t[k]), f"touch ({s.label[k]})"))
        touching = e == "touch"
    return sorted(out, key=lambda m: m.time)


def _pose(x: np.ndarray) -> np.ndarray:
    return pin.XYZQUATToSE3(np.asarray(x, dtype=float)).homogeneous


def _part_phases(
    scene: Scene, s: _Samples, joints: Sequence[int], poses: np.ndarray
) -> dict[str, list[PartPhase]]:
    """Each part's phases (module docstring)."""
    now = {p: T.copy() for p, T in scene.parts.items()}
    phases = {p: [PartPhase(0.0, T.copy())] for p, T in now.items()}
    k_e = list(joints).index(scene.tool_joint)
    held: dict[str, tuple[str, np.ndarray]] = {}  # tool -> (part, T_joint_part)
    for i, tool, on in _switches(s):
        T_w_j = _pose(poses[i, k_e])
        t = float(s.t[i])
        if on:
            if tool not in scene.tcf:
                continue
            T_w_tcf = T_w_j @ scene.T_joint_e @ scene.tcf[tool]
            best, reach = None, GRIP_REACH
            for p, T in now.items():
                if any(h[0] == p for h in held.values()):
                    continue
                top = T[:3, 3] + T[:3, 2] * scene.part_heights.get(p, 0.0)
                d = float(np.linalg.norm(top - T_w_tcf[:3, 3]))
                if d <= reach:
                    best, reach = p, d
            if best is not None:
                T_j_p = np.linalg.inv(T_w_j) @ now[best]
                held[tool] = (best, T_j_p)
                phases[best].append(PartPhase(t, T_j_p, scene.tool_joint))
        elif tool in held:
            part, T_j_p = held.pop(tool)
            now[part] = T_w_j @ T_j_p
            phases[part].append(PartPhase(t, now[part].copy()))
    return phases

"""Load a robot's Pinocchio model and its limits, and compute forward kinematics.

A robot comes either from example-robot-data (PyPI's 6.x ships the files but no
Python loader, so its `share/example-robot-data/robots` folder is found from
the installed package) or from a URDF shipped beside the cell file. Joints the
cell does not list are locked (at `RobotSpec.locked`, else 0 clipped into
limits), so the model's configuration is exactly the cell's actuated joints.
All values SI: [m], [rad].
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from robline.cell.spec import JointSpec, RobotSpec
from robline.cell.urdf import EXAMPLE_ROBOTS, example_robot_data_dir, find_urdf
from robline.errors import FrameNotFoundError, RobotModelError

log = logging.getLogger(__name__)

__all__ = [
    "EXAMPLE_ROBOTS",
    "JointLimits",
    "RobotModel",
    "build_robot",
    "example_robot_data_dir",
    "load_example_robot",
    "load_robot",
    "urdf_path",
]


def urdf_path(spec: RobotSpec, base_dir: str | Path = ".") -> Path:
    """The URDF file a robot spec names (example-robot-data model or a cell-relative path)."""
    try:
        return find_urdf(spec.model, spec.urdf, base_dir)
    except RobotModelError as exc:
        raise RobotModelError(f"robot {spec.name!r}: {exc}") from exc


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits of the actuated joints, in model order. SI units."""

    names: tuple[str, ...]
    kinds: tuple[str, ...]  # "revolute" | "prismatic"
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


class RobotModel:
    """A fixed-base serial robot: Pinocchio model, its flange frame e, and limits.

    `fk(q)` gives `T_m_e`, the flange in the robot base frame m (the model's
    universe frame). Not thread-safe: it owns one `pinocchio.Data`.
    """

    def __init__(
        self,
        model: pin.Model,
        flange: str,
        limits: JointLimits,
        name: str,
        urdf: Path | None = None,
    ) -> None:
        if not model.existFrame(flange):
            raise FrameNotFoundError(
                flange,
                where=f"robot model {name!r}",
                hint="frames: " + ", ".join(f.name for f in model.frames),
            )
        self.model = model
        self.data = model.createData()
        self.name = name
        self.urdf = urdf
        self.flange = flange
        self.flange_id = model.getFrameId(flange)
        self.limits = limits
        self.nq = model.nq

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits [rad|m]."""
        return self.limits.lower

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits [rad|m]."""
        return self.limits.upper

    def fk(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """`T_m_e`: the flange pose in the base frame for joint values `q`."""
        q = np.asarray(q, dtype=float)
        pin.forwardKinematics(self.model, self.data, q)
        T_m_e: np.ndarray = pin.updateFramePlacement(
            self.model, self.data, self.flange_id
        ).homogeneous
        return T_m_e

    def fk_tcf(self, q: Sequence[float] | np.ndarray, T_e_tcf: np.ndarray) -> np.ndarray:
        """`T_m_tcf = T_m_e @ T_e_tcf`: a tool's TCF in the base frame."""
        T_m_tcf: np.ndarray = self.fk(q) @ T_e_tcf
        return T_m_tcf

    def frame_pose(self, q: Sequence[float] | np.ndarray, frame: str) -> np.ndarray:
        """`T_m_frame` of any model frame."""
        if not self.model.existFrame(frame):
            raise FrameNotFoundError(frame, where=f"robot model {self.name!r}")
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        T_m_frame: np.ndarray = pin.updateFramePlacement(
            self.model, self.data, self.model.getFrameId(frame)
        ).homogeneous
        return T_m_frame

    def limit_violation(self, q: Sequence[float] | np.ndarray) -> tuple[float, str]:
        """Largest excess of `q` over its limits [rad|m] (0 if within) and that joint's name."""
        q = np.asarray(q, dtype=float)
        excess = np.maximum(self.lower - q, q - self.upper)
        i = int(np.argmax(excess))
        return max(0.0, float(excess[i])), self.limits.names[i]

    def parked(self, home: Mapping[str, float]) -> np.ndarray:
        """Where the robot is parked [rad | m]: `home` (joint name -> value, a cell's
        `robot.home`), else the middle of the limits."""
        q = (self.lower + self.upper) / 2
        for name, value in home.items():
            q[self.limits.names.index(name)] = value
        return q

    def within_limits(self, q: Sequence[float] | np.ndarray, tol: float = 1e-9) -> bool:
        """True if every joint of `q` lies within its limits (+ `tol`)."""
        return self.limit_violation(q)[0] <= tol

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the joint limits."""
        return rng.uniform(self.lower, self.upper)


def _joint_kind(jm: pin.JointModel) -> str:
    short: str = jm.shortname()
    if short.startswith("JointModelR"):
        return "revolute"
    if short.startswith("JointModelP"):
        return "prismatic"
    return short


def build_robot(
    urdf: Path,
    flange: str,
    joints: Sequence[JointSpec] | None = None,
    locked: dict[str, float] | None = None,
    name: str | None = None,
    package_dirs: Sequence[Path] = (),
) -> RobotModel:
    """Build a `RobotModel` from a URDF file.

    `joints` lists the actuated joints and their limits (None: every 1-dof joint,
    with the URDF's position limits and generous rate limits). Other joints are
    locked at `locked[name]`, else at 0 clipped into their limits.
    """
    name = name or urdf.stem
    try:
        full = pin.buildModelFromUrdf(str(urdf))
    except (RuntimeError, ValueError) as exc:
        raise RobotModelError(f"robot {name!r}: cannot parse URDF {urdf}: {exc}") from exc
    model_joints = [full.names[i] for i in range(1, full.njoints)]
    if joints is None:
        joints = [
            JointSpec(n, None, None, math.pi, 4 * math.pi, 40 * math.pi)
            for n in model_joints
            if full.joints[full.getJointId(n)].nq == 1
        ]
    wanted = {j.name for j in joints}
    for j in joints:
        if j.name not in model_joints:
            raise FrameNotFoundError(
                j.name,
                where=f"robot model {name!r} ({urdf.name})",
                hint="its joints: " + ", ".join(model_joints),
            )
    locked = dict(locked or {})
    lock_ids, q_ref = [], pin.neutral(full)
    for jname in model_joints:
        jid = full.getJointId(jname)
        jm = full.joints[jid]
        if jname in wanted:
            if jm.nq != 1 or _joint_kind(jm) not in ("revolute", "prismatic"):
                raise RobotModelError(
                    f"robot {name!r}: joint {jname!r} is {jm.shortname()}; only 1-dof "
                    "revolute or prismatic joints can be actuated"
                )
            continue
        lock_ids.append(jid)
        lo, hi = full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]
        value = locked.get(jname, 0.0)
        if jm.nq == 1:
            q_ref[jm.idx_q] = min(max(value, lo), hi) if lo <= hi else value
    model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full
    order = [model.names[i] for i in range(1, model.njoints)]
    by_name = {j.name: j for j in joints}
    lower, upper, kinds = [], [], []
    for jname in order:
        jm = model.joints[model.getJointId(jname)]
        spec = by_name[jname]
        lo_m, hi_m = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        lo = lo_m if spec.lower is None else spec.lower
        hi = hi_m if spec.upper is None else spec.upper
        if not lo < hi:
            raise RobotModelError(
                f"robot {name!r}: joint {jname!r} has lower limit {lo} >= upper {hi}"
            )
        lower.append(lo)
        upper.append(hi)
        kinds.append(_joint_kind(jm))
    # keep the model's own limits equal to the cell's, so Pinocchio tools agree
    model.lowerPositionLimit = np.array(lower)
    model.upperPositionLimit = np.array(upper)
    limits = JointLimits(
        names=tuple(order),
        kinds=tuple(kinds),
        lower=np.array(lower),
        upper=np.array(upper),
        velocity=np.array([by_name[n].velocity for n in order]),
        acceleration=np.array([by_name[n].acceleration for n in order]),
        jerk=np.array([by_name[n].jerk for n in order]),
    )
    return RobotModel(model, flange, limits, name, urdf)


def load_robot(spec: RobotSpec, base_dir: str | Path = ".") -> RobotModel:
    """The `RobotModel` a cell's robot section describes."""
    path = urdf_path(spec, base_dir)
    log.debug("loading robot %s from %s", spec.name, path)
    return build_robot(path, spec.flange, spec.joints, spec.locked, spec.name)


def load_example_robot(
    model: str,
    flange: str,
    joints: Sequence[JointSpec] | None = None,
    locked: dict[str, float] | None = None,
) -> RobotModel:
    """A `RobotModel` straight from example-robot-data (for tests and benchmarks)."""
    spec = RobotSpec(
        name=model, flange=flange, joints=tuple(joints or ()), repeatability=0.0, model=model
    )
    return build_robot(urdf_path(spec), flange, joints, locked, model)

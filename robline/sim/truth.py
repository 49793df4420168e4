"""The ground truth of a virtual cell: the robot, tools and parts as they really are.

Built from a cell file's NOMINAL `CellSpec`, its `simulation:` section (schema in
`robline.sim.schema`; the cell loader hands it out apart from the spec:
`robline.cell.loader.CellFile`) and a numpy Generator. The deviations are drawn around
that file's own values, so the truth is fixed in absolute terms: whatever a database
later learns by calibration, the cell file and the seed give the same truth. What it holds:

- the true robot (`TrueRobot`): a copy of the nominal Pinocchio model whose
  joint placements carry link length errors (translation) and axis tilts
  (rotation about the two axes normal to the joint axis), and whose joints
  carry zero offsets: `T_m_e_true(q) = FK_true(q + offsets)`. Gaussian, sigmas
  from the section. With the defaults the TCF error varies by about 0.5 mm
  between two points 150 mm apart (the paper's Table III, compensation off);
  the figures measured over many seeds are in `robline.sim.survey`.
- the true TCF of each tool: `T_parent_tcf @ Δ`, Δ = (dx, dy, dz, θ about Z),
  uniform within +-max.
- a probe (`kind: probe`, mounted on a tool) hangs from its tool's TRUE TCF and gets
  none of that generic deviation: its one error is the misalignment of its interface,
  (mx, my) in the tool's TCF axes, uniform within +-`tablet.probe_misalignment` (or
  the explicit `tools.PROBE: {xyz: [mx, my, 0]}`). With the probe turned by a (0 or
  pi) about the tool axis its true offset from the tool's TCF is `[Rz(a) R_nom, p_nom
  + Rz(a) (mx, my, 0)]`: the nominal one plus the misalignment rotated by a (turning
  it 180° negates (mx, my)). `turn_probe` sets a.
- the digitizing tablet's distortion field, per frame with `device: tablet`
  (`robline.sim.tablet_field`).
- each part as delivered: `T_parent_part @ Δ`, Δ = (dx, dy, 0, θ about Z),
  uniform within +-max: parts stay on their board. Board reference frames
  (`references`) likewise, default 0.

Draws are made per category and per name from streams derived from the Generator (a category added
later takes a key drawn after the earlier ones'), so adding a part does not change the other parts'
deviations, and explicit values replace drawn ones without shifting any other draw. Nothing outside
`robline.sim` may read a `Truth` (docs/architecture.md, The truth stays in the virtual cell): the
planner and the calibration stages see only the database and what the controller reports.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from robline.cell.loader import CellFile
from robline.cell.spec import BASE, FLANGE, WORLD, CellSpec
from robline.cell.yamlio import load_marked_file, locate
from robline.errors import FrameNotFoundError, SimulationConfigError
from robline.geometry import inv, pose, rot_x, rot_y, rot_z
from robline.robot.error_jacobian import axis_normals, joint_axis
from robline.robot.model import RobotModel, load_robot
from robline.sim.schema import DeviationModel, SimConfig, noise_sigmas, parse_simulation
from robline.sim.tablet_field import draw_distortion
from robline.sim.world import root_of, tree_poses

TABLET_DEVICE = "tablet"  #: the `device` attribute of the tablet frame D


class TrueRobot:
    """The nominal model with kinematic errors: `fk(q)` is the true `T_m_e` [m].

    `placement_errors[i]` is Δ of joint i (model order): `placement_true =
    placement_nominal @ Δ`; `offsets` [rad | m] is added to the commanded q.
    Not thread-safe (one `pinocchio.Data`).
    """

    def __init__(
        self, nominal: RobotModel, offsets: np.ndarray, placement_errors: list[np.ndarray]
    ) -> None:
        self.model = pin.Model(nominal.model)  # a copy: the nominal model stays untouched
        for i, delta in enumerate(placement_errors, start=1):
            self.model.jointPlacements[i] = self.model.jointPlacements[i] * pin.SE3(delta)
        self.data = self.model.createData()
        self.flange_id = nominal.flange_id
        self.names = nominal.limits.names
        self.offsets = np.array(offsets, dtype=float)
        self.placement_errors = [np.array(d) for d in placement_errors]

    def fk(self, q: np.ndarray) -> np.ndarray:
        """The true flange pose `T_m_e` for commanded joints `q` [rad | m]."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float) + self.offsets)
        T: np.ndarray = pin.updateFramePlacement(self.model, self.data, self.flange_id).homogeneous
        return T


def _stream(key: int, name: str) -> np.random.Generator:
    """The Generator of one named item within a category (stable when items are added)."""
    return np.random.default_rng([key, zlib.crc32(name.encode())])


def _planar(dx: float, dy: float, dz: float, theta: float) -> np.ndarray:
    return pose(rot_z(theta), (dx, dy, dz))


def _draw_deviations(names: list[str], model: DeviationModel, key: int) -> dict[str, np.ndarray]:
    """Δ of each name: uniform within +-max, or the explicit value. The tilts about the
    frame's X and Y (`tilt_max`) come after the planar draws in each name's stream, so a
    cell without tilts draws what it always drew."""
    out = {}
    for name in names:
        u = _stream(key, name).uniform(-1.0, 1.0, size=6)
        drawn = _planar(
            u[0] * model.xy_max, u[1] * model.xy_max, u[2] * model.z_max, u[3] * model.angle_max
        )
        if model.tilt_max > 0.0:
            drawn[:3, :3] = (
                drawn[:3, :3] @ rot_x(u[4] * model.tilt_max) @ rot_y(u[5] * model.tilt_max)
            )
        out[name] = model.explicit.get(name, drawn)
    return out


def _draw_misalignments(probes: list[str], config: SimConfig, key: int) -> dict[str, np.ndarray]:
    """(mx, my) [m] of each probe: uniform within +-max per axis, or the explicit x, y."""
    out = {}
    for name in probes:
        drawn = _stream(key, name).uniform(-1.0, 1.0, size=2) * config.tablet.probe_misalignment
        explicit = config.tools.explicit.get(name)
        out[name] = drawn if explicit is None else np.array(explicit[:2, 3], dtype=float)
    return out


def probe_delta(T_tool_probe: np.ndarray, misalignment: np.ndarray, angle: float) -> np.ndarray:
    """Δ of a probe turned by `angle` [rad] about its tool's axis (the tool TCF's Z), with
    its interface misalignment (mx, my) [m]: `T_tool_probe_true = T_tool_probe @ Δ`."""
    R = rot_z(angle)
    p = T_tool_probe[:3, 3] + R @ np.array([misalignment[0], misalignment[1], 0.0])
    delta: np.ndarray = inv(T_tool_probe) @ pose(R @ T_tool_probe[:3, :3], p.tolist())
    return delta


def _draw_robot(
    nominal: RobotModel, config: SimConfig, key: int
) -> tuple[np.ndarray, list[np.ndarray]]:
    m = config.robot
    offsets, placements = [], []
    for i, (name, kind) in enumerate(zip(nominal.limits.names, nominal.limits.kinds), start=1):
        z = _stream(key, name).standard_normal(6)  # offset, 3 lengths, 2 tilts
        sigma = m.prismatic_offset_sigma if kind == "prismatic" else m.joint_offset_sigma
        offsets.append(m.joint_offsets.get(name, z[0] * sigma))
        u, v = axis_normals(joint_axis(nominal, i))
        tilt = (z[4] * u + z[5] * v) * m.axis_tilt_sigma
        drawn = pose(pin.exp3(tilt), (z[1:4] * m.link_length_sigma).tolist())
        placements.append(m.joint_placements.get(name, drawn))
    return np.array(offsets), placements


@dataclass
class Truth:
    """Everything the nominal cell does not know (SI). Read it only inside `robline.sim`.

    `poses` holds every frame in its root, true: fixed frames in `world`,
    tool frames in `flange` (= `T_e_tcf`). `deviations` holds each deviated
    frame's Δ; `noise` the per-axis flange noise sigmas (position [m], rotation [rad]).
    """

    spec: CellSpec
    config: SimConfig
    nominal: RobotModel
    robot: TrueRobot
    poses: dict[str, np.ndarray]
    deviations: dict[str, np.ndarray]
    noise: tuple[float, float]
    #: each probe's interface misalignment (mx, my) [m], in its tool's TCF axes
    probe_misalignment: dict[str, np.ndarray] = field(default_factory=dict)
    #: each probe's turn about its tool's axis now [rad] (0 or pi)
    probe_angle: dict[str, float] = field(default_factory=dict)
    #: the distortion field of each tablet frame D (`robline.sim.tablet_field`) [m]
    distortion: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def from_spec(
        cls, spec: CellSpec, simulation: Mapping[str, Any], rng: np.random.Generator
    ) -> Truth:
        """Draw the truth of the nominal cell `spec` by its `simulation:` section (file
        units, as the cell file holds it) with `rng`."""
        config = parse_config(spec, simulation)
        nominal = load_robot(spec.robot, spec.base_dir)
        k_robot, k_tools, k_refs, k_parts = (int(k) for k in rng.integers(0, 2**63 - 1, size=4))
        k_probes, k_tablet = (int(k) for k in rng.integers(0, 2**63 - 1, size=2))  # added later
        offsets, placements = _draw_robot(nominal, config, k_robot)
        by_kind = {
            kind: [n for n, f in spec.frames.items() if f.kind == kind]
            for kind in ("reference", "part")
        }
        probes = [n for n, t in spec.tools.items() if t.kind == "probe"]
        misalignment = _draw_misalignments(probes, config, k_probes)
        deviations = {
            **_draw_deviations([n for n in spec.tools if n not in probes], config.tools, k_tools),
            **{n: probe_delta(spec.frames[n].T, m, 0.0) for n, m in misalignment.items()},
            **_draw_deviations(by_kind["reference"], config.references, k_refs),
            **_draw_deviations(by_kind["part"], config.parts, k_parts),
        }
        distortion = {
            n: draw_distortion(_stream(k_tablet, n), config.tablet.accuracy)
            for n, f in spec.frames.items()
            if f.attrs.get("device") == TABLET_DEVICE
        }
        return cls(
            spec=spec,
            config=config,
            nominal=nominal,
            robot=TrueRobot(nominal, offsets, placements),
            poses=tree_poses(spec, deviations),
            deviations=deviations,
            noise=noise_sigmas(config.robot, spec.robot.repeatability),
            probe_misalignment=misalignment,
            probe_angle=dict.fromkeys(probes, 0.0),
            distortion=distortion,
        )

    @classmethod
    def ideal(cls, spec: CellSpec, simulation: Mapping[str, Any]) -> Truth:
        """The truth equal to the nominal cell `spec`: zero errors, zero noise (the
        `simulation` section's `vacuum` rules and `tablet` device settings are kept, its
        errors zeroed; nothing else of it is used)."""
        section: dict[str, Any] = {"ideal": True}
        for key in ("vacuum", "tablet"):
            if key in simulation:
                section[key] = simulation[key]
        return cls.from_spec(spec, section, np.random.default_rng(0))

    def T_w(self, name: str) -> np.ndarray:
        """The true pose of a fixed frame in `world` (a copy) [m]."""
        self._check(name, WORLD)
        return self.poses[name].copy()

    def T_e_tcf(self, tool: str) -> np.ndarray:
        """The true TCF of a tool in the flange frame e (a copy) [m]."""
        self._check(tool, FLANGE)
        return self.poses[tool].copy()

    def turn_probe(self, probe: str, angle: float) -> None:
        """Turn a probe on its interface to `angle` [rad] (0 or pi) about its tool's axis."""
        if probe not in self.probe_misalignment:
            raise FrameNotFoundError(probe, where="the probe tools of the virtual cell")
        self.probe_angle[probe] = float(angle)
        self.deviations[probe] = probe_delta(
            self.spec.frames[probe].T, self.probe_misalignment[probe], angle
        )
        self.poses = tree_poses(self.spec, self.deviations)

    def move(self, name: str, delta: np.ndarray) -> None:
        """Move the fixed frame `name` (and every frame under it) by Δ (4x4) [m] in its own
        axes: a board knocked or placed again after the cell was measured."""
        self._check(name, WORLD)
        self.deviations[name] = self.deviations.get(name, np.eye(4)) @ np.asarray(delta)
        self.poses = tree_poses(self.spec, self.deviations)

    @property
    def T_w_m(self) -> np.ndarray:
        """The robot base frame m in `world` [m]."""
        return self.poses[BASE].copy()

    def _check(self, name: str, root: str) -> None:
        if name not in self.spec.frames or root_of(self.spec, name) != root:
            raise FrameNotFoundError(name, where=f"the {root} tree of the virtual cell")


def parse_config(spec: CellSpec, section: Mapping[str, Any] | None) -> SimConfig:
    """Check a simulation section against the names of `spec`; SimulationConfigError names
    the key path."""
    return parse_simulation(
        section,
        joints={j.name: j.kind for j in spec.robot.joints},
        tools=set(spec.tools),
        parts={n for n, f in spec.frames.items() if f.kind == "part"},
        references={n for n, f in spec.frames.items() if f.kind == "reference"},
        source=spec.source,
        probes={n for n, t in spec.tools.items() if t.kind == "probe"},
    )


def file_config(cell: CellFile) -> SimConfig:
    """The `simulation:` section of a cell file checked against its names: a
    SimulationConfigError names the key path, at its line and column in the file."""
    try:
        return parse_config(cell.spec, cell.simulation)
    except SimulationConfigError as exc:
        mark = locate(load_marked_file(cell.path), exc.key_path) if cell.path.is_file() else None
        if mark is None:
            raise
        raise exc.located(mark) from exc

"""`VirtualCell`: the default controller, a ground-truth twin of the cell.

It moves the TRUE robot (`robline.sim.truth`) along the commanded joint
trajectories and picks and places the TRUE parts with the TRUE tools
(`robline.sim.vacuum`). Nothing runs in real time: executing a trajectory
advances a virtual clock by its duration, and every executed trajectory is
logged. `joints()` reports the commanded joints (the encoders are exact; the
errors are in the kinematics).

Repeatability: at the end of every motion that moves, the flange lands at the
true FK of the commanded final q perturbed in Cartesian space, `T_m_e =
[exp(ω) R, p + δ]` with δ ~ N(0, σ_p² I) and ω ~ N(0, σ_r² I) in the base
axes; σ_p = repeatability / 3 per axis (the stated ± band is 3σ), σ_r =
σ_p / 0.3 m unless `robot.repeatability_angle` is given. A "hold" (constant
q) does not move the robot and draws no noise.

Collisions along a motion are not checked here (the planner checks its paths);
a release reports a landed part that overlaps another (`robline.sim.vacuum`).
A motion outside the joint limits, or one that does not start at `joints()`,
raises `ControllerError` and moves nothing. Only the scoring (`robline.sim.score`,
`robline.sim.robot_table`: the report, after the fact) and the benchmarks' oracle may look
at the truth (`VirtualCell.truth`, `VirtualCell.true_state`).

Which virtual cell: a cell file and a seed. `VirtualCell.from_file` draws the truth around
the file's own nominal values by its own `simulation:` section (for an exported file, those
of the file its `virtual_cell:` names: `robline.cell.loader`), so the truth is fixed in
absolute terms and does not move when a database learns calibrated values. Nothing builds
a virtual cell from a database's spec.

Sensors: each camera tool (`robline.sim.camera_sensor`) and the digitizing tablet
(`robline.sim.tablet`, "tablet" or the name of the frame with `device: tablet`).
Touch-off (`touch`, a guarded move: `robline.sim.touch`) draws ONE repeatability
perturbation at its start from the same stream and by the same formula as the end of a
motion, and the robot moves under it until its tool point meets a true surface.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from robline.cell.dbschema import stored
from robline.cell.loader import CellFile, load_cell_file
from robline.cell.spec import WORLD, CellSpec
from robline.control.controller import Controller, MotionResult, TouchResult, VacuumEvent
from robline.errors import ControllerError
from robline.geometry import MM, inv, pose
from robline.sim.camera_sensor import VirtualCamera
from robline.sim.state import TrueState
from robline.sim.tablet import VirtualTablet
from robline.sim.touch import contact_surfaces, executed_part, walk
from robline.sim.truth import TABLET_DEVICE, Truth, file_config, parse_config
from robline.sim.vacuum import (
    Obstacle,
    PartState,
    Support,
    find_pick,
    land,
    overhang,
    surface_plane,
)
from robline.sim.world import root_of, solid
from robline.tolerances import CONTROLLER_LIMIT_TOL, CONTROLLER_START_TOL
from robline.trajectory.types import JointTrajectory

DEFAULT_SEED = 0  #: the seed when neither the caller nor the section gives one


@dataclass(frozen=True)
class ExecutedMotion:
    """One entry of the execution log: when it started [s], what, how far it ran."""

    t0: float
    trajectory: JointTrajectory
    samples: int  # samples executed (len(trajectory) unless stopped)
    stopped: bool


class VirtualCell(Controller):
    """The simulated cell (see the module docstring): the nominal cell `spec` and its
    `simulation:` section (file units, as the cell file holds it; `from_file` reads both
    from a cell file). `seed` None: the section's, else 0.

    `truth` None: drawn from `spec` by `simulation` with the seed (given: the seed drives
    only the noise); `q0` None: where the cell parks the robot (`robot.home`, else the
    middle of the joint limits) [rad | m].
    `on_sample(t, q)`, if set, is called at every executed sample (progress displays; it
    may call `stop`).
    """

    def __init__(
        self,
        spec: CellSpec,
        simulation: Mapping[str, Any],
        *,
        seed: int | None = None,
        truth: Truth | None = None,
        q0: np.ndarray | None = None,
    ) -> None:
        if seed is None:
            seed = parse_config(spec, simulation).seed
        self.seed: int = DEFAULT_SEED if seed is None else seed  #: the seed the truth came from
        if self.seed < 0:
            raise ControllerError(f"a seed is a whole number >= 0, found {self.seed}")
        # children 0: the truth, 1: repeatability, 2: the cameras' pixel noise (images never
        # shift the robot's), 3: the tablet's reading noise, 4: the touch-off trip noise
        seeds = np.random.SeedSequence(self.seed).spawn(5)
        if truth is None:
            truth = Truth.from_spec(spec, simulation, np.random.default_rng(seeds[0]))
        self._truth = truth
        self._rng = np.random.default_rng(seeds[1])  # repeatability noise only
        self.spec = spec
        robot = self._truth.nominal
        self._lower, self._upper = robot.lower, robot.upper
        q = robot.parked(spec.robot.home) if q0 is None else np.array(q0, dtype=float)
        if q.shape != (robot.nq,):
            raise ControllerError(f"q0 must have {robot.nq} values, found shape {q.shape}")
        self._check_limits(q[None, :], "the start configuration")
        self._q = q
        T_m_e = self._truth.robot.fk(q)
        self.clock = 0.0  #: virtual time [s]
        self.log: list[ExecutedMotion] = []
        self.on_sample: Callable[[float, np.ndarray], None] | None = None
        self._stop = False
        parts = {
            n: PartState(
                n, solid(f.attrs["shape"], centred=False, base_dir=spec.base_dir), truth.T_w(n)
            )
            for n, f in spec.frames.items()
            if f.kind == "part"
        }
        self._state = TrueState(spec, truth, T_m_e, parts)
        self._supports, self._obstacles = self._fixed_world()
        self._camera_seed = seeds[2]
        self._cameras: dict[str, VirtualCamera] = {}
        self._tablet_rng = np.random.default_rng(seeds[3])
        self._tablet: VirtualTablet | None = None
        self._touch_rng = np.random.default_rng(seeds[4])

    @classmethod
    def from_file(
        cls,
        file: str | os.PathLike[str] | CellFile,
        seed: int | None = None,
        q0: np.ndarray | None = None,
    ) -> VirtualCell:
        """The virtual cell of a cell file (a path, or the file as loaded) and a seed.

        Its nominal values and `simulation:` section are the file's own, or, for a file
        whose `virtual_cell:` names another (an export), that file's: the truth is fixed in
        absolute terms (module docstring). Poses are taken as a database stores them
        (`robline.cell.dbschema.stored`), so that a fresh database of the file and its
        virtual cell agree to the last bit. `seed` None: the section's, else 0; `q0` None:
        where the cell parks the robot (`robot.home`, else the middle of the joint limits)
        [rad | m]. CellFileError if the file is missing or malformed, SimulationConfigError
        (at file:line:col) if its section is.
        """
        cell = file if isinstance(file, CellFile) else load_cell_file(file)
        if cell.names_virtual_cell:
            cell = load_cell_file(cell.virtual_cell)
        file_config(cell)  # errors located in the file
        return cls(stored(cell.spec), cell.simulation, seed=seed, q0=q0)

    @property
    def truth(self) -> Truth:
        """The ground truth of this cell (read-only): for the scoring and the benchmarks'
        oracle only. Nothing that plans or calibrates may read it (docs/architecture.md, The truth
        stays in the virtual cell)."""
        return self._truth

    @property
    def true_state(self) -> TrueState:
        """The true state now (the truth, the true flange pose, every part; read-only): what
        the sensors read and the scoring (`robline.sim.score`) measures, simulation only."""
        return self._state

    def _fixed_world(self) -> tuple[list[Support], list[Obstacle]]:
        supports, obstacles = [], []
        for name, f in self.spec.frames.items():
            if root_of(self.spec, name) != WORLD:
                continue
            if f.kind == "target" and "part" in f.attrs:
                supports.append(Support(name, "hole", self._truth.T_w(name)))
            elif f.kind == "fixture" and "shape" in f.attrs:
                s = solid(f.attrs["shape"], centred=True, base_dir=self.spec.base_dir)
                T = self._truth.T_w(name)
                supports.append(Support(name, "surface", surface_plane(T, s), s))
                obstacles.append(Obstacle(name, s, T))
        return supports, obstacles

    def bump(self, frame: str, delta: np.ndarray) -> None:
        """Move the fixed frame `frame` of the TRUE cell by Δ (4x4) [m] in its own axes: a
        board knocked or placed again after it was measured. What is under it moves along
        (its features, holes, the parts still on it as delivered or placed there); the
        database knows nothing of it. Simulation only (what a test or benchmark does to the
        cell between steps)."""
        truth = self._truth
        T_old = truth.T_w(frame)
        truth.move(frame, delta)
        shift = truth.T_w(frame) @ inv(T_old)
        for name, p in self._state.parts.items():
            if p.held_by is not None:
                continue
            if not p.released and _under(self.spec, name, frame):
                p.T_w = truth.T_w(name)
            elif p.support is not None and _under(self.spec, p.support, frame):
                p.T_w = shift @ p.T_w
        self._supports, self._obstacles = self._fixed_world()

    # ---- Controller ----------------------------------------------------------------------
    def joints(self) -> np.ndarray:
        """The joint values now [rad | m] (the commanded ones: the encoders are exact)."""
        return self._q.copy()

    def execute(self, trajectory: JointTrajectory) -> MotionResult:
        """Run `trajectory` from the current joints; stops early at a sample if `stop()` was
        called."""
        q, t = self._checked(trajectory)
        done = len(q)  # samples executed
        for k in range(len(q)):
            if self._stop:
                done = k
                break
            if self.on_sample is not None:
                self.on_sample(self.clock + float(t[k] - t[0]), q[k])
        stopped, end = done < len(q), max(done - 1, 0)
        duration = float(t[end] - t[0])
        self.log.append(ExecutedMotion(self.clock, trajectory, done, stopped))
        self.clock += duration
        if np.any(q[: end + 1] != q[0]):
            self._q = q[end].copy()
            self._state.T_m_e = self._noisy(self._truth.robot.fk(self._q))
        events = (
            [f"stopped at t = {duration:.3f} s of {trajectory.duration:.3f} s"] if stopped else []
        )
        return MotionResult(q=self._q.copy(), duration=duration, stopped=stopped, events=events)

    def set_vacuum(self, tool: str, on: bool) -> VacuumEvent:
        """Suction on: take the part under the true cup; off: release what the tool holds."""
        spec = self.spec.tools.get(tool)
        if spec is None or spec.kind != "vacuum":
            vac = [n for n, t in self.spec.tools.items() if t.kind == "vacuum"]
            raise ControllerError(
                f"{tool!r} is not a vacuum tool of the cell; vacuum tools: "
                f"{', '.join(vac) or 'none'}"
            )
        held = next((p for p in self._state.parts.values() if p.held_by == tool), None)
        T_w_tcf = self._state.T_w_tcf(tool)
        if on:
            if held is not None:
                return VacuumEvent(tool, True, held.name, f"already holding {held.name!r}")
            part, note = find_pick(
                list(self._state.parts.values()), T_w_tcf, self._truth.config.vacuum
            )
            if part is None:
                return VacuumEvent(tool, True, None, note)
            part.held_by, part.support = tool, None
            part.T_tcf_part = inv(T_w_tcf) @ part.T_w
            over = overhang(part, T_w_tcf, float(spec.params.get("cup_diameter", 0.0)))
            rules = self._truth.config.vacuum
            msg = (
                f"the cup overhangs the edge of {part.name!r} by {over / MM:.2f} mm"
                if over > rules.collision_margin
                else ""
            )
            return VacuumEvent(tool, True, part.name, msg)
        if held is None:
            return VacuumEvent(tool, False, None, "nothing held")
        assert held.T_tcf_part is not None
        T_w_held = T_w_tcf @ held.T_tcf_part
        held.held_by, held.T_tcf_part = None, None
        landing = land(
            held,
            T_w_held,
            self._supports,
            list(self._state.parts.values()),
            self._obstacles,
            self._truth.config.vacuum,
        )
        held.T_w, held.support, held.released = landing.T_w, landing.support, True
        held.note = "; ".join(landing.messages)
        return VacuumEvent(tool, False, held.name, held.note)

    def touch(self, trajectory: JointTrajectory, tool: str) -> TouchResult:
        """A guarded move: run `trajectory` until the TRUE point of `tool` (a vacuum or probe
        tool) meets a TRUE surface (`robline.sim.touch`), stop there; `stop()` ends it early."""
        q, t = self._checked(trajectory)
        spec = self.spec.tools.get(tool)
        if spec is None or spec.kind not in ("vacuum", "probe"):
            ok = [n for n, s in self.spec.tools.items() if s.kind in ("vacuum", "probe")]
            raise ControllerError(
                f"{tool!r} is not a vacuum or probe tool of the cell: it cannot "
                f"touch off; tools that can: {', '.join(ok) or 'none'}"
            )
        holders = {tool, spec.params.get("mounted_on", tool)}
        held = next((p.name for p in self._state.parts.values() if p.held_by in holders), None)
        if held is not None:
            raise ControllerError(
                f"cannot touch off with {tool!r} while it holds {held!r} (the "
                "virtual cell models the contact of the tool point only)"
            )
        noise = self._draw_noise()
        T_w_m, T_e_tcf, fk = self._truth.T_w_m, self._truth.T_e_tcf(tool), self._truth.robot.fk
        trip = float(self._touch_rng.standard_normal()) * self._truth.config.touch.trip_noise
        clock, callback = self.clock, self.on_sample
        on_sample = None if callback is None else (lambda dt, qk: callback(clock + dt, qk))
        w = walk(
            q,
            t,
            lambda qk: (T_w_m @ self._perturb(fk(qk), noise) @ T_e_tcf)[:3, 3],
            contact_surfaces(self._supports, list(self._state.parts.values())),
            trip,
            lambda: self._stop,
            on_sample,
        )
        duration = w.t - float(t[0])
        ran = executed_part(trajectory, w)
        self.log.append(ExecutedMotion(self.clock, ran, len(ran), w.stopped))
        self.clock += duration
        if w.contact or np.any(ran.q != q[0]):
            self._q = w.q.copy()
            self._state.T_m_e = self._perturb(fk(self._q), noise)
        if w.contact:
            events = [
                f"contact with {w.what!r} at t = {duration:.3f} s of {trajectory.duration:.3f} s"
            ]
        elif w.stopped:
            events = [f"stopped at t = {duration:.3f} s of {trajectory.duration:.3f} s"]
        else:
            events = ["no contact along the trajectory"]
        return TouchResult(
            self._q.copy(), w.contact, duration, w.what, events, stopped=w.stopped and not w.contact
        )

    def sensor(self, name: str) -> VirtualCamera | VirtualTablet:
        """A sensor: a camera tool by its name, or "camera" for the cell's only camera;
        "tablet" (or the name of the frame with `device: tablet`) for the tablet.

        Returns the same `VirtualCamera` for the same tool (its `capture()` images the truth,
        its `model` is the nominal `CameraModel`), each camera with its own pixel-noise stream;
        the same `VirtualTablet` (`robline.sensors.tablet.Tablet`; its stylus the cell's
        first probe tool) with its own reading-noise stream.
        """
        cams = [n for n, t in self.spec.tools.items() if t.kind == "camera"]
        frame = next(
            (n for n, f in self.spec.frames.items() if f.attrs.get("device") == TABLET_DEVICE), None
        )
        if frame is not None and name in ("tablet", frame):
            return self._tablet_sensor(frame)
        tool = name if name in cams else (cams[0] if name == "camera" and len(cams) == 1 else None)
        if tool is None:
            known = cams + ([f"tablet (frame {frame!r})"] if frame is not None else [])
            raise ControllerError(
                f"the virtual cell has no sensor {name!r}; sensors: {', '.join(known) or 'none'}"
            )
        if tool not in self._cameras:
            ss = self._camera_seed  # child k of it, by key (spawn() would count calls)
            child = np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, cams.index(tool)))
            rng = np.random.default_rng(child)
            self._cameras[tool] = VirtualCamera(self._state, tool, rng)
        return self._cameras[tool]

    def wait(self, seconds: float) -> None:
        """Advance the virtual clock by `seconds` [s]."""
        if not seconds >= 0:
            raise ControllerError(f"cannot wait {seconds!r} s: a wait must be >= 0")
        self.clock += float(seconds)

    def stop(self) -> None:
        """Stop: the running `execute` ends at its current sample, later ones do not move."""
        self._stop = True

    def resume(self) -> None:
        """Clear a stop: the next `execute` moves again."""
        self._stop = False

    @property
    def stopped(self) -> bool:
        """True after `stop()` until `resume()`."""
        return self._stop

    # ---- internals -----------------------------------------------------------------------
    def _checked(self, trajectory: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
        """(q, t) of a trajectory that starts at the joints and keeps within the limits."""
        q, t = np.asarray(trajectory.q, dtype=float), np.asarray(trajectory.t, dtype=float)
        if q.ndim != 2 or q.shape[1] != len(self._q) or len(q) == 0 or len(t) != len(q):
            raise ControllerError(
                f"a trajectory needs N >= 1 samples of {len(self._q)} joints and "
                f"N times; found q {q.shape}, t {t.shape}"
            )
        gap = float(np.max(np.abs(q[0] - self._q)))
        if gap > CONTROLLER_START_TOL:
            raise ControllerError(
                f"the trajectory starts {gap:.3g} away from the robot's joints "
                f"(tolerance {CONTROLLER_START_TOL:g}): plan it from controller.joints()"
            )
        self._check_limits(q, "the trajectory")
        return q, t

    def _tablet_sensor(self, frame: str) -> VirtualTablet:
        if self._tablet is None:
            probes = [n for n, t in self.spec.tools.items() if t.kind == "probe"]
            if not probes:
                raise ControllerError(
                    "the tablet needs a stylus: the cell has no probe tool (kind: probe)"
                )
            self._tablet = VirtualTablet(self._state, frame, probes[0], self._tablet_rng)
        return self._tablet

    def _draw_noise(self) -> np.ndarray | None:
        """One draw of the repeatability noise (6 standard normals), None when it is zero."""
        sigma_p, sigma_r = self._truth.noise
        if sigma_p == 0.0 and sigma_r == 0.0:
            return None
        return self._rng.standard_normal(6)

    def _perturb(self, T_m_e: np.ndarray, d: np.ndarray | None) -> np.ndarray:
        """`T_m_e` perturbed by the noise draw `d`: `[exp(σ_r d[3:]) R, p + σ_p d[:3]]`."""
        if d is None:
            return T_m_e
        sigma_p, sigma_r = self._truth.noise
        return pose(pin.exp3(d[3:] * sigma_r) @ T_m_e[:3, :3], T_m_e[:3, 3] + d[:3] * sigma_p)

    def _noisy(self, T_m_e: np.ndarray) -> np.ndarray:
        return self._perturb(T_m_e, self._draw_noise())

    def _check_limits(self, q: np.ndarray, what: str) -> None:
        excess = np.maximum(self._lower - q, q - self._upper)
        if excess.max() > CONTROLLER_LIMIT_TOL:
            k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
            name = self._truth.nominal.limits.names[j]
            raise ControllerError(
                f"{what} leaves the limits of joint {name!r} by "
                f"{excess[k, j]:.3g} at sample {k}: the robot faults"
            )


def _under(spec: CellSpec, name: str, frame: str) -> bool:
    """Whether `frame` is `name` or one of its ancestors in `spec`."""
    up: str | None = name
    while up is not None and up in spec.frames:
        if up == frame:
            return True
        up = spec.frames[up].parent
    return False

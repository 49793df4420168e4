"""Steps to motions: every name resolved against the database now (late binding), IK of every goal.

`Planner.plan_step` turns one task step into motions and actions, reading
the frames from the database at that moment, so a correction applied by an
earlier step is used. It checks names, reachability within joint limits
(approach and retract points included) and what is held; timing, straight-
line tracking and collisions are checked when the motions are timed.
Every goal of a target in a mapped region is pre-corrected with that region's
local error model of the same revision (`robline.compensation.regions`); each
planned step lists its targets, corrected or not and why (`PlannedStep.targets`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from robline.cell.snapshot import Snapshot
from robline.cell.spec import BASE, FLANGE
from robline.compensation.correct import lever_of
from robline.compensation.regions import Compensation, Compensator
from robline.errors import DatabaseError, IKError, PlanError, SourceMark, TaskFileError
from robline.geometry import inv, pose_error
from robline.plan.motion import Action, Held, Motion, PlannedStep, PlanState
from robline.plan.targets import lift, tcf_on_target
from robline.robot.cell_robot import CellRobot
from robline.robot.ik import Configuration, IKSolution
from robline.task import steps as st
from robline.tolerances import GRIP_TOL


def _joint_si(value: st.JointValue, kind: str, joint: str) -> float:
    """A joint value in SI for its joint's kind, as a PlanError at its position if wrong."""
    try:
        return value.si(kind, joint)
    except TaskFileError as exc:
        mark, message = exc.errors[0]
        raise PlanError(message, mark) from exc


def describe(step: st.Step) -> str:
    """A short human label of a step, e.g. "place chip1 at hole1"."""
    if isinstance(step, st.Move):
        return f"move{'l' if step.kind == 'line' else 'j'} to {step.target}"
    if isinstance(step, st.JointMove):
        return "home" if step.home else "joints " + ", ".join(step.joints)
    if isinstance(step, st.Pick):
        return f"pick {step.part}"
    if isinstance(step, st.Place):
        return f"place {step.part} at {step.at}"
    if isinstance(step, st.Wait):
        return f"wait {step.seconds:g} s"
    if isinstance(step, st.SetSpeed):
        return "speed"
    if isinstance(step, st.SetTool):
        return f"tool {step.tool}"
    if isinstance(step, st.Vacuum):
        return f"vacuum {'on' if step.on else 'off'}"
    if isinstance(step, st.Calibrate):
        return f"calibrate {step.stage}"
    return type(step).__name__


class Planner:
    """Plans the steps of one task against a cell database and its robot."""

    def __init__(self, robot: CellRobot) -> None:
        self.cr = robot
        self.db = robot.db
        self._snap: Snapshot | None = None
        self._comp = Compensator(robot.error_jacobian)
        self._targets: list[Compensation] = []
        #: plan a target whose region's map cannot be used there uncorrected (the task's
        #: `uncorrected: accept`); else that is a problem
        self.accept_uncorrected = False

    @property
    def snapshot(self) -> Snapshot:
        """The database as the last step was planned against it (PlanError before any)."""
        if self._snap is None:
            raise PlanError("nothing has been planned yet")
        return self._snap

    # -- state ------------------------------------------------------------------------------
    def initial_state(self, script: st.TaskScript, q0: np.ndarray) -> PlanState:
        """The state before the first step: joints `q0`, the task's tool, speeds and home (the
        task's `home`, over the cell's `robot.home` if it has one, else over `q0`)."""
        home = (q0 if self.cr.home is None else self.cr.home).copy()
        names, kinds = self.cr.robot.limits.names, self.cr.robot.limits.kinds
        for name, value in script.home.items():
            if name not in names:
                raise PlanError(
                    f"home: {name!r} is not a joint of the robot; joints: {', '.join(names)}",
                    value.mark,
                )
            i = names.index(name)
            home[i] = _joint_si(value, kinds[i], name)
        excess, joint = self.cr.robot.limit_violation(home)
        if excess > 0:
            raise PlanError(
                "home: " + self._limit_message(home, joint),
                script.home[joint].mark if joint in script.home else script.mark,
            )
        self._check_tool(script.tool, script.marks.get("tool", script.mark))
        return PlanState(q0.copy(), script.tool, script.joint_scale, script.line_speed, home)

    def _limit_message(self, q: np.ndarray, joint: str) -> str:
        """'joint elbow at 170 deg is outside its limits [-145, 145] deg'."""
        lim = self.cr.robot.limits
        i = lim.names.index(joint)
        unit, f = ("mm", 1e3) if lim.kinds[i] == "prismatic" else ("deg", 180.0 / np.pi)
        return (
            f"joint {joint} at {q[i] * f:.6g} {unit} is outside its limits "
            f"[{lim.lower[i] * f:.6g}, {lim.upper[i] * f:.6g}] {unit}"
        )

    # -- names ------------------------------------------------------------------------------
    def _check_tool(self, tool: str, mark: SourceMark, kind: str | None = None) -> str:
        if tool not in self.cr.tools:
            raise PlanError(f"no tool named {tool!r}; tools: {', '.join(self.cr.tools)}", mark)
        if kind is not None and self.cr.tools[tool].kind != kind:
            raise PlanError(
                f"tool {tool!r} is a {self.cr.tools[tool].kind}, not a {kind} tool", mark
            )
        return tool

    def _frame(self, name: str, mark: SourceMark) -> np.ndarray:
        try:
            return self.snapshot.resolve(BASE, name)
        except DatabaseError as exc:  # unknown name, or a frame of the flange tree
            raise PlanError(str(exc), mark) from exc

    def _tcf(self, tool: str) -> np.ndarray:
        return self.snapshot.resolve(FLANGE, tool)

    def _ik(
        self,
        T_m_tcf: np.ndarray,
        tool: str,
        seed: np.ndarray,
        mark: SourceMark,
        what: str,
        configuration: Configuration | None = None,
    ) -> IKSolution:
        try:
            return self.cr.solver.solve_tcf(T_m_tcf, self._tcf(tool), seed, configuration)
        except IKError as exc:
            raise PlanError(f"{what}: {exc}", mark) from exc

    def _flange(self, s: PlanState) -> np.ndarray:
        """The TRUE flange pose the plan means the robot to be at now (`PlanState.T_m_e`)."""
        return self.cr.robot.fk(s.q) if s.T_m_e is None else s.T_m_e

    # -- steps ------------------------------------------------------------------------------
    def plan_step(
        self, index: int, step: st.Step, state: PlanState
    ) -> tuple[PlannedStep, PlanState]:
        """Plan one step from `state`; returns it and the state after it. Raises `PlanError`."""
        # one consistent view for the whole step, read again whenever the database has changed
        if self._snap is None or self._snap.revision != self.db.head():
            self._snap = self.db.snapshot()
        self._comp.update(self._snap)
        self._targets = []
        revision = self._snap.revision
        s = state.copy()
        items: list[Motion | Action] = []
        label = describe(step)
        if isinstance(step, st.Move):
            items.append(self._move(step, s))
        elif isinstance(step, st.JointMove):
            items.append(self._joint_move(step, s))
        elif isinstance(step, st.Pick):
            items += self._pick(step, s)
        elif isinstance(step, st.Place):
            items += self._place(step, s)
        elif isinstance(step, st.Wait):
            items.append(Action("wait", label, seconds=step.seconds))
        elif isinstance(step, st.SetSpeed):
            s.joint_scale = step.joint_scale if step.joint_scale is not None else s.joint_scale
            s.line_speed = step.line_speed if step.line_speed is not None else s.line_speed
        elif isinstance(step, st.SetTool):
            s.tool = self._check_tool(step.tool, step.mark_of("tool"))
        elif isinstance(step, st.Vacuum):
            items.append(self._vacuum(step, s))
        elif isinstance(step, st.Calibrate):
            items.append(Action("calibrate", label, stage=step.stage, options=dict(step.options)))
            s.T_m_e = None  # the stage's own moves end where the runner reads the joints
        else:  # pragma: no cover - the parser makes only the kinds above
            raise PlanError(f"unknown step {type(step).__name__}", step.mark)
        first: dict[str, Compensation] = {}
        for c in self._targets:  # the first goal of each target stands for it
            first.setdefault(c.target, c)
        targets = tuple(first.values())
        unusable = [c for c in targets if c.unusable]
        if unusable and not self.accept_uncorrected:
            c = unusable[0]
            raise PlanError(
                f"{label}: {c.target!r} cannot be planned corrected ({c.note}): command it on "
                "the map's arm branch (configuration:), map the region on this one, or plan "
                "it uncorrected with `uncorrected: accept` in the task header",
                step.mark,
            )
        return PlannedStep(index, step, label, tuple(items), revision, targets), s

    def _motion(
        self,
        kind: str,
        label: str,
        tool: str,
        T_m_tcf: np.ndarray,
        s: PlanState,
        mark: SourceMark,
        speed: float | None,
        configuration: Configuration | None = None,
        allow: frozenset[frozenset[str]] = frozenset(),
        target: tuple[str, np.ndarray] | None = None,
        height: float | None = None,
        lever: float | None = None,
    ) -> Motion:
        """A motion whose TRUE TCF goal is `T_m_tcf`; a goal of `target` (its name and pose
        in m) in a mapped region is commanded pre-corrected, for the point at `height` [m]
        and `lever` [m] below the flange (None: the TCF) to land."""
        sol = self._ik(T_m_tcf, tool, s.q, mark, label, configuration)
        T_e_tcf = self._tcf(tool)
        T_cmd, q, comp = T_m_tcf, sol.q, None
        if target is not None:
            seed, solver = s.q, self.cr.solver

            def solve(T: np.ndarray, conf: Configuration) -> np.ndarray:
                try:
                    return solver.solve_tcf(T, T_e_tcf, seed, conf).q
                except IKError as exc:
                    raise PlanError(f"{label} (pre-corrected): {exc}", mark) from exc

            T_cmd, q, comp = self._comp.goal(
                target[0],
                target[1],
                T_m_tcf,
                T_e_tcf,
                tool,
                sol.q,
                sol.configuration,
                solve,
                height,
                lever,
            )
            self._targets.append(comp)
        corrected = comp is not None and comp.corrected
        held = s.held.get(tool)
        m = Motion(
            kind,
            label,
            tool,
            q,
            T_cmd,
            T_e_tcf,
            speed if speed is not None else (s.joint_scale if kind == "joint" else s.line_speed),
            configuration,
            held.part if held else None,
            allow,
            T_m_tcf if corrected else None,
            comp,
        )
        s.q = q
        s.T_m_e = T_m_tcf @ inv(T_e_tcf) if corrected else None
        return m

    def _move(self, step: st.Move, s: PlanState) -> Motion:
        tool = self._check_tool(step.tool or s.tool, step.mark_of("tool"))
        T_m_target = self._frame(step.target, step.mark_of("to"))
        T = tcf_on_target(T_m_target, step.offset, step.tool_offset)
        conf = Configuration(**step.configuration) if step.configuration else None
        return self._motion(
            step.kind,
            describe(step),
            tool,
            T,
            s,
            step.mark_of("to"),
            step.speed,
            conf,
            self._expected_contacts(step, tool, s),
            (self.snapshot.frame(step.target).name, T_m_target),
        )

    def _expected_contacts(
        self, step: st.Move, tool: str, s: PlanState
    ) -> frozenset[frozenset[str]]:
        """Contacts a hand-made pick or place makes on a straight line: the tool on the part
        whose target it goes to; a held part on the board it leaves and the one it goes to."""
        if step.kind != "line":
            return frozenset()
        pairs: set[frozenset[str]] = set()
        target = self.snapshot.frame(step.target)
        parent = self.snapshot.frames.get(target.parent or "")
        if target.kind == "target" and parent is not None and parent.kind == "part":
            pairs.add(frozenset((tool, parent.name)))
        held = s.held.get(tool)
        if held is not None:
            for support in (held.support, self._support(target.name)):
                if support is not None:
                    pairs.add(frozenset((held.part, support)))
        return frozenset(pairs)

    def _joint_move(self, step: st.JointMove, s: PlanState) -> Motion:
        robot = self.cr.robot
        q = s.home.copy() if step.home else s.q.copy()
        names = robot.limits.names
        for name, value in step.joints.items():
            if name not in names:
                raise PlanError(
                    f"{name!r} is not a joint of the robot; joints: {', '.join(names)}",
                    step.mark_of(name),
                )
            i = names.index(name)
            q[i] = _joint_si(value, robot.limits.kinds[i], name)
        excess, joint = robot.limit_violation(q)
        if excess > 0:
            raise PlanError(self._limit_message(q, joint), step.mark_of(joint))
        tool = s.tool
        T_e_tcf = self._tcf(tool)
        T = robot.fk(q) @ T_e_tcf
        held = s.held.get(tool)
        m = Motion(
            "joint",
            describe(step),
            tool,
            q,
            T,
            T_e_tcf,
            step.speed if step.speed is not None else s.joint_scale,
            None,
            held.part if held else None,
        )
        s.q = q
        s.T_m_e = None
        return m

    def _grip_target(self, step: st.Pick | st.Place) -> tuple[str, np.ndarray]:
        """The part's grip target name and `T_part_grip`."""
        part = step.part
        frames = self.snapshot.frames
        rec = frames.get(part)
        if rec is None or rec.kind != "part":
            parts = [n for n, r in frames.items() if r.kind == "part"]
            raise PlanError(
                f"no part named {part!r}; parts: {', '.join(parts)}", step.mark_of("part")
            )
        grips = [n for n, r in frames.items() if r.parent == part and r.kind == "target"]
        grip = (
            step.grip if isinstance(step, st.Pick) and step.grip else (grips[0] if grips else None)
        )
        if grip is None:
            return part, np.eye(4)
        if grip not in grips:
            raise PlanError(
                f"{grip!r} is not a target of part {part!r}; its targets: "
                f"{', '.join(grips) or 'none'}",
                step.mark_of("grip"),
            )
        return grip, self.snapshot.resolve(part, grip)

    def _contact(self, tool: str, part: str, support: str | None) -> frozenset[frozenset[str]]:
        pairs = {frozenset((tool, part))}
        if support is not None:
            pairs.add(frozenset((part, support)))
        return frozenset(pairs)

    def _support(self, frame: str) -> str | None:
        """The fixture or part a frame rests on: its nearest ancestor's sibling fixture, if any."""
        snap = self.snapshot
        rec = snap.frame(frame)
        while rec.parent is not None:
            parent = snap.frame(rec.parent)
            for other in snap.frames.values():
                if other.parent == parent.name and other.kind == "fixture":
                    return other.name
            rec = parent
        return None

    def _vacuum(self, step: st.Vacuum, s: PlanState) -> Action:
        """Suction by hand: on picks the part whose grip target the cup is on, off releases
        what is held where it is."""
        tool = self._check_tool(step.tool or s.tool, step.mark_of("tool"), "vacuum")
        T_m_e = self._flange(s)
        label = describe(step)
        if not step.on:
            held = s.held.pop(tool, None)
            if held is not None:
                s.placed[held.part] = T_m_e @ held.T_e_part
            return Action("vacuum_off", label, tool=tool, part=held.part if held else None)
        if tool in s.held:
            raise PlanError(f"{tool} already holds {s.held[tool].part}", step.mark)
        part = self._part_under(T_m_e @ self._tcf(tool), s)
        if part is not None:
            T_m_part = s.placed.get(part)
            if T_m_part is None:
                T_m_part = self.snapshot.resolve(BASE, part)
            s.held[tool] = Held(part, tool, inv(T_m_e) @ T_m_part, self._support(part))
        return Action("vacuum_on", label, tool=tool, part=part)

    def _part_under(self, T_m_tcf: np.ndarray, s: PlanState) -> str | None:
        """The part one of whose targets the TCF is on (within GRIP_TOL), as planned."""
        held = {h.part for h in s.held.values()}
        for name, rec in self.snapshot.frames.items():
            if rec.kind != "part" or name in held:
                continue
            T_m_part = s.placed.get(name)
            if T_m_part is None:
                T_m_part = self.snapshot.resolve(BASE, name)
            for _grip, g in self.snapshot.frames.items():
                if g.parent == name and g.kind == "target":
                    d, _ = pose_error(tcf_on_target(T_m_part @ g.T), T_m_tcf)
                    if d <= GRIP_TOL:
                        return name
        return None

    def _pick(self, step: st.Pick, s: PlanState) -> list[Motion | Action]:
        tool = self._check_tool(step.tool or s.tool, step.mark_of("tool"), "vacuum")
        if tool in s.held:
            raise PlanError(
                f"{tool} already holds {s.held[tool].part}: place it before picking {step.part}",
                step.mark,
            )
        if any(h.part == step.part for h in s.held.values()):
            raise PlanError(f"{step.part} is already held", step.mark_of("part"))
        grip, T_part_grip = self._grip_target(step)
        T_m_part = s.placed.get(step.part)
        if T_m_part is None:
            T_m_part = self._frame(step.part, step.mark_of("part"))
        T_grip = tcf_on_target(T_m_part @ T_part_grip)
        support = self._support(step.part)

        def hold() -> None:  # the part is on the cup from here on (where the TRUE cup is)
            s.held[tool] = Held(step.part, tool, inv(self._flange(s)) @ T_m_part, support)

        return self._touch(
            step,
            "vacuum_on",
            tool,
            T_grip,
            s,
            step.mark_of("part"),
            self._contact(tool, step.part, support),
            hold,
            (grip, T_m_part @ T_part_grip),
            float(T_m_part[2, 3]),
        )

    def _touch(
        self,
        step: st.Pick | st.Place,
        vacuum: str,
        tool: str,
        T_goal: np.ndarray,
        s: PlanState,
        mark: SourceMark,
        allow: frozenset[frozenset[str]],
        at_contact: Callable[[], None],
        target: tuple[str, np.ndarray],
        height: float,
    ) -> list[Motion | Action]:
        """Joint move above `T_goal` by the approach, line down, vacuum, dwell, line up by the
        retract; `at_contact()` updates what is held when the vacuum switches. Every goal
        is one of `target` (name, pose in m): pre-corrected if it lies in a mapped region,
        for the part's origin at `height` [m] (at the contact) to land, all at its lever
        below the flange at the contact (so the line down stays one line)."""
        label = describe(step)
        lever = lever_of(T_goal, self._tcf(tool), height)
        items: list[Motion | Action] = [
            self._motion(
                "joint",
                f"{label}: to approach",
                tool,
                lift(T_goal, step.approach),
                s,
                mark,
                None,
                target=target,
                height=height,
                lever=lever,
            ),
            self._motion(
                "line",
                f"{label}: approach",
                tool,
                T_goal,
                s,
                mark,
                step.speed,
                allow=allow,
                target=target,
                height=height,
                lever=lever,
            ),
            Action(vacuum, f"{label}: {vacuum.replace('_', ' ')}", tool=tool, part=step.part),
            Action("wait", f"{label}: dwell", seconds=step.dwell),
        ]
        at_contact()
        items.append(
            self._motion(
                "line",
                f"{label}: retract",
                tool,
                lift(T_goal, step.retract),
                s,
                mark,
                step.speed,
                allow=allow,
                target=target,
                height=height,
                lever=lever,
            )
        )
        return items

    def _place(self, step: st.Place, s: PlanState) -> list[Motion | Action]:
        tool = self._check_tool(step.tool or s.tool, step.mark_of("tool"), "vacuum")
        held = s.held.get(tool)
        if held is None or held.part != step.part:
            what = f"{tool} holds {held.part}" if held else f"{tool} holds nothing"
            raise PlanError(f"place {step.part} before it is picked ({what})", step.mark_of("part"))
        T_m_at = self._frame(step.at, step.mark_of("at"))
        # the part goes where the target is: TCF = target · (part -> TCF as held)
        T_part_tcf = inv(held.T_e_part) @ self._tcf(tool)
        T_goal = T_m_at @ T_part_tcf

        def release() -> None:  # the part stays where the (TRUE) cup set it down
            del s.held[tool]
            s.placed[step.part] = self._flange(s) @ held.T_e_part

        return self._touch(
            step,
            "vacuum_off",
            tool,
            T_goal,
            s,
            step.mark_of("at"),
            self._contact(tool, step.part, self._support(step.at)),
            release,
            (self.snapshot.frame(step.at).name, T_m_at),
            float(T_m_at[2, 3]),
        )

"""A task's job: plan and check every step, then execute step by step, re-planning each.

`Job.plan` plans, times and collision-checks the whole script against the
database as it is now and collects every error (nothing moves). `Job.run`
does that first; if anything fails, nothing moves. Then it executes step by
step, planning each step again just before it runs (late binding), so a
calibration's correction is used by every later step.
"""

from __future__ import annotations

import logging
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from robline.calibration.auto import expand
from robline.calibration.base import Progress as StageProgress
from robline.calibration.base import RobotClock, StageContext, apply_correction
from robline.calibration.registry import get_stage
from robline.calibration.results import StageResult
from robline.cell.db import CellDatabase
from robline.cell.spec import BASE, WORLD
from robline.compensation.regions import Compensation
from robline.control.controller import Controller
from robline.control.recorder import Recorder, StepContext
from robline.errors import CalibrationError, PlanError, RoblineError
from robline.job.at_once import plan_at_once
from robline.job.plans import Plan, StepPlan, Timed
from robline.plan.motion import Action, Motion, PlanState
from robline.plan.planner import Planner
from robline.robot.cell_robot import CellRobot
from robline.robot.collision import CollisionWorld
from robline.robot.collision.world import Pair
from robline.task.steps import TaskScript
from robline.trajectory.joint import plan_joint_move
from robline.trajectory.line import LineRequest, plan_line
from robline.trajectory.timeline import Timeline
from robline.trajectory.types import SAMPLE_DT, JointTrajectory

log = logging.getLogger(__name__)

#: how far [m] an expected contact (cup on part, part on board) may overlap: a touch, not a press
MAX_CONTACT_DEPTH = 0.5e-3


@dataclass
class StepRun:
    """One executed step: the revision its targets were read at, planned and executed times."""

    index: int
    label: str
    revision: int
    planned_s: float
    executed_s: float
    events: list[str] = field(default_factory=list)
    #: (revision written, the stage's result) of each calibration the step ran
    calibrations: list[tuple[int, StageResult]] = field(default_factory=list)
    #: the step's targets as planned at run time: pre-corrected by a local map, or not
    targets: tuple[Compensation, ...] = ()


@dataclass
class RunResult:
    """What `Job.run` did: the check, the steps run, and where it stopped if it did."""

    plan: Plan
    steps: list[StepRun]
    #: everything executed, on the job's clock: the task's motions, the calibration stages'
    #: own moves and touches, the dwells and the vacuum switchings
    timeline: Timeline
    stopped: str | None = None  # why it stopped early (None: it ran to the end)

    @property
    def ok(self) -> bool:
        return self.plan.ok and self.stopped is None


Progress = Callable[[str], None]


class Job:
    """A task script bound to a cell database, its robot and a collision world."""

    def __init__(
        self,
        script: TaskScript,
        db: CellDatabase,
        *,
        collisions: bool = True,
        dt: float = SAMPLE_DT,
    ) -> None:
        self.script = expand(script, db)  # `calibrate: auto` becomes the stages it needs
        self.db = db
        self.robot = CellRobot(db)
        self.planner = Planner(self.robot)
        self.planner.accept_uncorrected = self.script.accept_uncorrected
        self.dt = dt
        self.collisions = collisions
        self.world: CollisionWorld | None = None
        self.profile: dict[str, float] = defaultdict(float)
        self._stop_reason: str | None = None

    # -- planning ---------------------------------------------------------------------------
    def fresh_world(self) -> CollisionWorld | None:
        """The collision world at the database's poses, nothing held (built once, then reset)."""
        if not self.collisions:
            return None
        t0 = time.perf_counter()
        if self.world is None:
            # a probe is mounted only for its calibration: it is not part of a task's tool set
            tools = [n for n, t in self.robot.tools.items() if t.kind != "probe"]
            self.world = CollisionWorld.from_cell(self.robot.robot, self.db, tools=tools)
        else:
            for part in self.world.held:
                self.world.detach(part, self.db.resolve(WORLD, part))
            self.world.update_static_poses(self.db, keep_placed=False)
            self.world.update_tool_poses(self.db)
        self.profile["collision setup"] += time.perf_counter() - t0
        return self.world

    def line_request(self, m: Motion, q_from: np.ndarray) -> LineRequest:
        """The straight line of motion `m` from joints `q_from`, ending exactly at its goal."""
        return LineRequest(
            self.robot.robot.fk(q_from) @ m.T_e_tcf,
            m.T_m_tcf_goal,
            m.T_e_tcf,
            q_from,
            self.robot.robot.limits,
            m.speed,
            dt=self.dt,
            configuration=m.configuration,
            q_goal=m.q_goal,
        )

    def time_motion(self, m: Motion, q_from: np.ndarray) -> JointTrajectory:
        """Motion `m` from joints `q_from` timed: Ruckig for a joint move, a line otherwise."""
        limits = self.robot.robot.limits
        t0 = time.perf_counter()
        if m.kind == "joint":
            traj = plan_joint_move(q_from, m.q_goal, limits, m.speed, self.dt)
            self.profile["ruckig"] += time.perf_counter() - t0
        else:
            traj = plan_line(self.robot.solver, self.line_request(m, q_from))
            self.profile["lines (ik)"] += time.perf_counter() - t0
        return traj

    def contacts(self, world: CollisionWorld, m: Motion, q_from: np.ndarray) -> list[Pair]:
        """The pairs motion `m` from `q_from` may touch: its expected contacts, and for a line
        what it starts touching (a retract after a release leaves it)."""
        # each allowed contact is a pair of two object names (`Planner._contact`)
        ignore = [cast("Pair", tuple(p)) for p in m.allow]
        if m.kind == "line":
            ignore += list(world.check(q_from, ignore).pairs)
        return ignore

    def collide(self, world: CollisionWorld | None, m: Motion, traj: JointTrajectory) -> None:
        """Check motion `m`'s trajectory against the world as it is now: its path, then its
        expected contacts' depth; PlanError saying where it collides."""
        if world is None:
            return
        t0 = time.perf_counter()
        hit = world.check_path(traj.q, ignore=self.contacts(world, m, traj.q[0]))
        if hit is None:
            self.check_contact_depth(world, m, traj.q[0], traj.q[-1])
        self.profile["collision"] += time.perf_counter() - t0
        if hit is not None:
            where = f"{traj.t[hit.index]:.2f} s into the motion" if len(traj) > 1 else "at its goal"
            pairs = ", ".join(f"{a} with {b}" for a, b in hit.report.pairs)
            hint = ""
            if m.label == "home" and self.robot.home is None and not self.script.home:
                hint = (
                    " (neither the cell's robot.home nor the task's home: is given, so home is "
                    "where the robot started: give one of them)"
                )
            raise PlanError(f"{m.label}: collision {where}: {pairs}{hint}")

    def _path_checker(
        self, world: CollisionWorld | None
    ) -> Callable[[np.ndarray, str], None] | None:
        return None if world is None else stage_path_checker(world, self.profile)

    def check_contact_depth(
        self, world: CollisionWorld, m: Motion, q_first: np.ndarray, q_last: np.ndarray
    ) -> None:
        """An expected contact (the cup on a part, a part on its board) may touch, not press in.
        Along a straight line the depth into a convex body is largest at an end: check both,
        the motion's first and last joints."""
        for pair in m.allow:
            a, b = sorted(pair)
            for q in (q_first, q_last):
                depth = world.penetration(q, a, b)
                if depth > MAX_CONTACT_DEPTH:
                    raise PlanError(
                        f"{m.label}: {a} and {b} would be pressed {depth * 1e3:.2f} mm "
                        f"into each other (they may touch: up to "
                        f"{MAX_CONTACT_DEPTH * 1e3:g} mm)"
                    )

    def track(self, world: CollisionWorld | None, a: Action, after: PlanState) -> None:
        """Keep the collision world's held parts in step with vacuum actions."""
        if world is None or a.part is None:
            return
        if a.kind == "vacuum_on":
            assert a.tool is not None, "the planner names the tool of every vacuum action"
            world.attach(a.part, after.held[a.tool].T_e_part)
        elif a.kind == "vacuum_off":
            world.detach(a.part, self.planner.snapshot.resolve(WORLD, BASE) @ after.placed[a.part])

    def action(
        self, world: CollisionWorld | None, item: Action, q: np.ndarray, after: PlanState
    ) -> tuple[Timed, np.ndarray]:
        """An action planned at joints `q`: a calibration's check (its stage plans its moves and
        their robot time), a vacuum switch tracked in the world; the joints after it."""
        self.track(world, item, after)
        if item.kind != "calibrate":
            return Timed(item), q
        clock = RobotClock()
        context = StageContext(self.db, self.robot, None, q, self._path_checker(world), clock=clock)
        end = get_stage(item.stage or "").check(item.options, context)
        q_end = q if end is None else np.asarray(end, dtype=float)
        return Timed(item, robot_time=clock.seconds, q_from=context.q), q_end

    def plan_step(
        self, index: int, state: PlanState, world: CollisionWorld | None
    ) -> tuple[StepPlan, PlanState]:
        """Plan, time and check one step from `state` (errors raise `PlanError`)."""
        step = self.script.steps[index]
        t0 = time.perf_counter()
        planned, after = self.planner.plan_step(index, step, state)
        self.profile["plan (ik)"] += time.perf_counter() - t0
        q = state.q
        timed: list[Timed] = []
        for item in planned.items:
            try:
                if isinstance(item, Motion):
                    traj = self.time_motion(item, q)
                    self.collide(world, item, traj)
                    q = traj.goal
                    timed.append(Timed(item, traj))
                else:
                    t, q = self.action(world, item, q, after)
                    timed.append(t)
            except RoblineError as exc:
                if isinstance(exc, PlanError) and exc.mark is not None:
                    raise
                msg = exc.message if isinstance(exc, PlanError) else f"{item.label}: {exc}"
                raise PlanError(
                    msg, step.mark_of("to") if isinstance(item, Motion) else step.mark
                ) from exc
        after.q = q
        return StepPlan(planned, timed), after

    def plan(self, q0: np.ndarray) -> Plan:
        """Plan and check the whole script from joints `q0`; every error is collected.

        First all at once (`robline.job.at_once`: every step planned, then every motion
        timed and every path bounded together); if that fails anywhere, step by step, each
        motion timed and checked as it is planned, which reports every error where it
        arises."""
        self.profile.clear()
        world = self.fresh_world()
        if world is not None:
            plan = plan_at_once(self, q0, world)
            if plan is not None:
                return plan
            log.info("the plan at once failed: planning step by step")
            world = self.fresh_world()
        return self._plan(q0, world)

    def _plan(self, q0: np.ndarray, world: CollisionWorld | None) -> Plan:
        errors: list[PlanError] = []
        steps: list[StepPlan] = []
        try:
            state = self.planner.initial_state(self.script, np.asarray(q0, dtype=float))
        except PlanError as exc:
            return Plan([], [exc], dict(self.profile))
        for index in range(len(self.script.steps)):
            try:
                sp, state = self.plan_step(index, state, world)
                steps.append(sp)
            except PlanError as exc:
                errors.append(exc)
        return Plan(steps, errors, dict(self.profile))

    # -- execution --------------------------------------------------------------------------
    def stop(self, reason: str) -> None:
        """Ask a running job to stop at the next chance (signal handlers call this)."""
        self._stop_reason = reason

    def run(
        self,
        controller: Controller,
        progress: Progress | None = None,
        moves: StageProgress | None = None,
    ) -> RunResult:
        """Check everything, then execute step by step (late binding); nothing moves on an
        error. `progress` is told each step's label, `moves` each move of a calibration
        stage (`StageContext.progress`)."""
        say = progress or (lambda _msg: None)
        self._stop_reason = None
        q0 = controller.joints()
        plan = self.plan(q0)
        recorder = Recorder(controller)
        timeline = recorder.timeline
        if not plan.ok:
            return RunResult(plan, [], timeline, stopped="the check failed: nothing moved")
        controller = recorder
        world = self.fresh_world()
        state = self.planner.initial_state(self.script, q0)
        runs: list[StepRun] = []
        n = len(self.script.steps)
        for index in range(n):
            if self._stop_reason:
                return RunResult(plan, runs, timeline, self._where(index, runs))
            try:
                sp, after = self.plan_step(index, state, world)  # late binding: now
            except PlanError as exc:
                return RunResult(
                    plan,
                    runs,
                    timeline,
                    f"step {index + 1} could not be planned at run time: {exc}",
                )
            say(f"[{index + 1:>{len(str(n))}}/{n}] {sp.planned.label}")
            run = StepRun(
                index,
                sp.planned.label,
                sp.planned.revision,
                sp.duration,
                0.0,
                targets=sp.planned.targets,
            )
            recorder.step = StepContext(
                index,
                sp.planned.label,
                None,
                sp.planned.revision,
                any(c.corrected for c in sp.planned.targets),
            )
            for t in sp.timed:
                if isinstance(t.item, Motion):
                    recorder.step.tool = t.item.tool
                elif t.item.kind == "calibrate":
                    recorder.step.tool = None
                try:
                    stopped = self._execute(controller, t, run, world, moves)
                except CalibrationError as exc:
                    runs.append(run)
                    if self._stop_reason:  # a stop request cut the stage's own moves short
                        return RunResult(plan, runs, timeline, self._where(index, runs, t))
                    return RunResult(
                        plan,
                        runs,
                        timeline,
                        f"step {index + 1} ({sp.planned.label}) failed: {exc}",
                    )
                if stopped:
                    runs.append(run)
                    return RunResult(plan, runs, timeline, self._where(index, runs, t))
            if any(isinstance(t.item, Action) and t.item.kind == "calibrate" for t in sp.timed):
                world = self._refresh_world(world)  # the correction moved frames
                after.q = controller.joints()  # where the stage's own moves left the robot
            runs.append(run)
            state = after
        return RunResult(plan, runs, timeline)

    def _refresh_world(self, world: CollisionWorld | None) -> CollisionWorld | None:
        """After a calibration: boards and tools where the database now has them; what the
        job has placed or holds stays where it is."""
        if world is None:
            return None
        world.update_static_poses(self.db, keep_placed=True)
        world.update_tool_poses(self.db)
        return world

    def _execute(
        self,
        controller: Controller,
        t: Timed,
        run: StepRun,
        world: CollisionWorld | None = None,
        moves: StageProgress | None = None,
    ) -> bool:
        """Run one item; True if the job was stopped during it."""
        item = t.item
        if t.trajectory is not None:
            result = controller.execute(t.trajectory)
            run.executed_s += result.duration
            run.events += result.events
            return result.stopped or bool(self._stop_reason)
        assert isinstance(item, Action)
        if item.kind in ("vacuum_on", "vacuum_off"):
            event = controller.set_vacuum(item.tool or "", item.kind == "vacuum_on")
            if event.message:
                run.events.append(event.message)
        elif item.kind == "wait":
            controller.wait(item.seconds)
            run.executed_s += item.seconds
        elif item.kind == "calibrate":
            stage = get_stage(item.stage or "")
            base = self.db.head()  # what the stage reads: its correction is checked against it
            try:
                correction = stage.run(
                    item.options,
                    StageContext(
                        self.db,
                        self.robot,
                        controller,
                        controller.joints(),
                        self._path_checker(world),
                        moves,
                    ),
                )
            except CalibrationError:
                raise
            except RoblineError as exc:  # a controller fault during the stage's moves
                raise CalibrationError(f"{item.stage}: {exc}; the database is unchanged") from exc
            rev = apply_correction(self.db, correction, base)
            run.executed_s += correction.result.motion_time
            run.events.append(f"{item.stage}: revision {rev}: {correction.reason}")
            run.calibrations.append((rev, correction.result))
        return bool(self._stop_reason)

    def _where(self, index: int, runs: list[StepRun], t: Timed | None = None) -> str:
        label = self.script.steps[index].mark
        during = f" during {t.item.label}" if t is not None else " before it started"
        done = sum(1 for r in runs if r.index < index)  # the cut step is not done
        return (
            f"stopped ({self._stop_reason or 'controller stop'}) at step {index + 1} "
            f"({label}){during}; {done} step(s) done"
            + (f", step {index + 1} cut short" if t is not None else "")
        )


def start_joints(job: Job) -> np.ndarray:
    """Where the robot is assumed to start: the task's home, else where the cell parks it
    (`robot.home`, else the middle of the limits; a home that is wrong is reported by the
    check, with its position)."""
    q = job.robot.parked.copy()
    if job.script.home:
        try:
            return job.planner.initial_state(job.script, q).home
        except PlanError:
            return q
    return q


def stage_path_checker(
    world: CollisionWorld, profile: dict[str, float] | None = None
) -> Callable[[np.ndarray, str], None]:
    """A calibration stage's collision check of its own joint paths (`StageContext.check_path`):
    a move may leave what it starts touching (after a touch-off) and must end free of it;
    nothing else may be touched. Time spent goes to `profile['collision']`."""

    def check(Q: np.ndarray, label: str) -> None:
        t0 = time.perf_counter()
        start = list(world.check(Q[0]).pairs)
        hit = world.check_path(Q, ignore=start)
        end = world.check(Q[-1]) if start and hit is None else None
        if profile is not None:
            profile["collision"] += time.perf_counter() - t0
        if hit is not None:
            pairs = ", ".join(f"{a} with {b}" for a, b in hit.report.pairs)
            raise CalibrationError(f"{label}: collision at sample {hit.index} of {len(Q)}: {pairs}")
        if end is not None and end.pairs:
            pairs = ", ".join(f"{a} with {b}" for a, b in end.pairs)
            raise CalibrationError(f"{label}: starts in contact and does not leave it: {pairs}")

    return check


__all__ = ["Job", "Plan", "RunResult", "StepPlan", "StepRun", "Timed", "stage_path_checker"]

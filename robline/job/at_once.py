"""A whole plan at once: every step planned, then all motions timed and all paths bounded together.

`Job.plan` tries this first. A step's motions do not depend on their timing:
each starts where the one before was planned to end (a joint move ends exactly at
its planned goal joints, and so does a line where its own IK agrees with them;
one that does not sends the job step by step), so the planner can run through
every step first, keeping the collision world in step with what is held and
recording, for each motion, the pairs it is checked against and the bodies as
placed then. The lines are then timed together (`plan_line_moves`), the joint
moves one by one, and every path is bounded in one pass (`CollisionWorld.bound`)
and the samples the bounds leave decided by coal (`certify`). Where the bounds
do not pay (an arm whose links stay near one another, `bounds_pay`; or more than
`CERTIFY_SHARE` of the samples left), the paths are checked densely instead, in a
world replayed through the steps' picks and places. Anything that fails (an
error in a step, a line the batch leaves to be planned alone and that fails
then, a path that may collide) makes it answer None: the job is then planned
step by step, which reports every error exactly where and as it arises, and
plans the steps after a failed one from where that one began.
"""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np

from robline.errors import RoblineError
from robline.job.plans import Plan, StepPlan, Timed
from robline.plan.motion import Action, Motion, PlannedStep, PlanState
from robline.plan.planner import Planner
from robline.robot.cell_robot import CellRobot
from robline.robot.collision import CollisionWorld
from robline.robot.collision.batch import PathQuery, Placed
from robline.task.steps import TaskScript
from robline.trajectory.line import LineRequest
from robline.trajectory.lines import plan_line_moves
from robline.trajectory.types import JointTrajectory

__all__ = ["CERTIFY_SHARE", "Job", "plan_at_once"]

#: the bounds' narrowphase decides when the samples they cannot clear are at most this share
#: of all (coal from Python, tens of µs a sample); above it the paths are checked again
#: densely in a replayed world (Pinocchio's loop in C++, a few µs a sample)
CERTIFY_SHARE = 0.05

#: a motion's pairs it may touch and the bodies as placed, when the plan is not bounded
_NOT_BOUNDED: tuple[np.ndarray | None, Placed | None] = (None, None)

#: a motion waiting for its trajectory: (motion, q_from, the pairs it may touch, the bodies
#: as placed; both None when the plan is not bounded)
_Pending = tuple[Motion, np.ndarray, np.ndarray | None, Placed | None]

#: a step planned: (planned, the state after it, its items)
_Step = tuple[PlannedStep, PlanState, list["Timed | _Pending"]]


class Job(Protocol):
    """What planning at once needs of `robline.job.runner.Job`."""

    script: TaskScript
    planner: Planner
    robot: CellRobot
    profile: dict[str, float]
    dt: float

    def contacts(
        self, world: CollisionWorld, m: Motion, q_from: np.ndarray
    ) -> list[tuple[str, str]]: ...

    def check_contact_depth(
        self, world: CollisionWorld, m: Motion, q_first: np.ndarray, q_last: np.ndarray
    ) -> None: ...

    def action(
        self, world: CollisionWorld | None, item: Action, q: np.ndarray, after: PlanState
    ) -> tuple[Timed, np.ndarray]: ...

    def line_request(self, m: Motion, q_from: np.ndarray) -> LineRequest: ...

    def time_motion(self, m: Motion, q_from: np.ndarray) -> JointTrajectory: ...

    def fresh_world(self) -> CollisionWorld | None: ...

    def collide(self, world: CollisionWorld | None, m: Motion, traj: JointTrajectory) -> None: ...

    def track(self, world: CollisionWorld | None, a: Action, after: PlanState) -> None: ...


def plan_at_once(job: Job, q0: np.ndarray, world: CollisionWorld) -> Plan | None:
    """The whole plan from joints q0 with every motion timed and checked, or None if any
    step fails anywhere (module docstring). Time goes to `job.profile`."""
    profile = job.profile
    bounded = world.bounds_pay()  # else every path is checked densely, replayed (`_replay`)
    try:
        state = job.planner.initial_state(job.script, np.asarray(q0, dtype=float))
        steps: list[_Step] = []
        for index, step in enumerate(job.script.steps):
            t0 = time.perf_counter()
            planned, after = job.planner.plan_step(index, step, state)
            profile["plan (ik)"] += time.perf_counter() - t0
            q = state.q
            items: list[Timed | _Pending] = []
            for item in planned.items:
                if isinstance(item, Motion):
                    ignored, placed = _NOT_BOUNDED
                    if bounded:
                        t0 = time.perf_counter()
                        ignore = job.contacts(world, item, q)
                        ignored, placed = world.path_state(ignore)
                        job.check_contact_depth(world, item, q, item.q_goal)
                        profile["collision"] += time.perf_counter() - t0
                    items.append((item, q, ignored, placed))
                    q = item.q_goal
                else:
                    timed, q = job.action(world, item, q, after)
                    items.append(timed)
            after.q = q
            steps.append((planned, after, items))
            state = after
        motions = [x for _, _, items in steps for x in items if isinstance(x, tuple)]
        trajectories = _time_all(job, motions)
    except RoblineError:
        return None
    if trajectories is None:
        return None
    t0 = time.perf_counter()
    free: bool | None = None
    if bounded:
        queries = [
            PathQuery(traj.q, ig, placed)
            for traj, (_, _, ig, placed) in zip(trajectories, motions)
            if placed is not None and ig is not None
        ]
        found = world.bound(queries)
        near = len(found.starts())
        if near <= CERTIFY_SHARE * sum(len(q.Q) for q in queries):
            free = world.certify(queries, found)
    profile["collision"] += time.perf_counter() - t0
    if free is None:  # bodies that stay close (an arm's wrist links): the dense check pays
        free = _replay(job, steps, trajectories)
    if not free:
        return None
    timed_of = {id(m[0]): traj for m, traj in zip(motions, trajectories)}
    out = [
        StepPlan(
            planned,
            [x if isinstance(x, Timed) else Timed(x[0], timed_of[id(x[0])]) for x in items],
        )
        for planned, _, items in steps
    ]
    return Plan(out, [], dict(profile))


def _replay(job: Job, steps: list[_Step], trajectories: list[JointTrajectory]) -> bool:
    """True if every motion is free, each checked as step-by-step planning checks it
    (`Job.collide`) in a fresh world that holds and releases the parts as the steps do."""
    world = job.fresh_world()
    trajectory = iter(trajectories)
    for _, after, items in steps:
        for x in items:
            if isinstance(x, Timed):
                if isinstance(x.item, Action):
                    job.track(world, x.item, after)
                continue
            try:
                job.collide(world, x[0], next(trajectory))
            except RoblineError:
                return False
    return True


def _time_all(job: Job, motions: list[_Pending]) -> list[JointTrajectory] | None:
    """Every motion's trajectory: the lines together, a line the batch leaves and the joint
    moves one by one; None if one fails, or does not end at its planned goal joints."""
    profile = job.profile
    t0 = time.perf_counter()
    lines = [i for i, (m, *_) in enumerate(motions) if m.kind == "line"]
    batch = plan_line_moves(
        job.robot.solver, [job.line_request(motions[i][0], motions[i][1]) for i in lines]
    )
    profile["lines (ik)"] += time.perf_counter() - t0
    out: list[JointTrajectory | None] = [None] * len(motions)
    for i, traj in zip(lines, batch):
        out[i] = traj
    for i, (m, q_from, *_) in enumerate(motions):
        if out[i] is None:  # a joint move; a line alone: refined, retimed, or its error
            out[i] = job.time_motion(m, q_from)
    done = [t for t in out if t is not None]
    if len(done) < len(out):
        return None
    for (m, *_), traj in zip(motions, done):  # a line that reaches its goal on another
        if not np.array_equal(traj.goal, m.q_goal):  # turn: the next starts from there
            return None
    return done

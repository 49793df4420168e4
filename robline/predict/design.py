"""Calibration plans designed by the uncertainty model: the looks, sweeps and speed that
reach a target predicted yield at the least robot time (docs/calibration.md, designed
calibration).

A `calibrate` step with `target_yield: P` (or `calibrate: auto` with it: every stage it
derives) is designed before anything moves, from the task's first plan and the
prediction of `robline.predict.placements`:

- **rigid_body** (a part located by its fiducials): its `looks` per feature. The
  location's covariance goes as 1 / looks; the part takes the fewest of `LOOKS` that
  reach its goal.
- **local_map** (a region's map): its `repeats` (sweeps). The map's prediction error at a
  hole goes as p / n, n its in-focus looks. Every designed map takes the same sweeps: a
  map of a region where parts are only located enters their placements through the
  difference between the camera's and the cup's configurations, which the model does not
  carry, so it is measured as densely as the holes'. The sweeps are chosen over `REPEATS`
  for the least planned robot time of the maps and the locations together.
- **tcf_z, tablet_tcf**: the cup's TCF error does not reach a placement (a part held
  rigidly is let go where it was taken relative to the TCF the database holds), so they
  take `TCF`: the fewest repeats whose scatter the stage's gates still check, few extras.
- **camera_tcf** keeps its repeats and extras: the camera's TCF error reaches every
  location, only partly absorbed by the local map's lever, a term the model does not
  carry (on seeds 300-329, its 3 repeats and 12 extras put the cylinder's sigma at
  0.0171 / 0.0154 mm against 0.0118 / 0.0114 with its default 10 and 45).
- **speed**: every designed stage moves at `SPEED` of the joint limits: the stated
  repeatability is the robot's at speed (ISO 9283 measures it at 100 %).

A part's goal is the target, or, when its pick and place alone (the robot's
repeatability) keep it below the target, its ceiling less `CEILING_MARGIN`: the best any
calibration could give it, less 0.1 percentage point. What a step writes stays: the
design fills only the options it leaves out. Robot time is each stage's check timed
(`robline.calibration.base.RobotClock`), from where the plan has the robot.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from robline.calibration.base import RobotClock, StageContext
from robline.calibration.local_map.plan import plan_map
from robline.calibration.registry import get_stage
from robline.job.runner import Job, Plan
from robline.plan.motion import Action
from robline.predict.placements import PartPrediction, Predictor
from robline.task import steps as st

__all__ = [
    "CEILING_MARGIN",
    "LOOKS",
    "MEAN_MARGIN",
    "REPEATS",
    "SPEED",
    "TCF",
    "Design",
    "PartGoal",
    "StepDesign",
]
__all__ += ["design_calibration", "designed_job"]

#: the looks per feature a designed rigid_body may take
LOOKS = (1, 2, 3, 4, 5, 6, 8, 10, 12, 16)
#: the sweeps a designed local_map may take
REPEATS = (1, 2, 3, 4, 5, 6, 8)
#: how far below its ceiling a part's goal may lie when the target is above it [-] (what
#: the issue allows the calibrated job against the oracle)
CEILING_MARGIN = 5e-3
#: how far below their mean ceiling the placements' mean may be asked to lie [-]
MEAN_MARGIN = 1e-3
#: a designed stage's speed, of the joint limits
SPEED = "100%"
#: the TCF stages' design (module docstring): the cup's error does not reach a placement
TCF: dict[str, dict[str, Any]] = {
    "tcf_z": {"repeats": 3},
    "camera_tcf": {},
    "tablet_tcf": {"repeats": 3, "extra": 6},
}


@dataclass(frozen=True)
class StepDesign:
    """A designed calibrate step: its place in the script (1-based), the stage, what it
    calibrates, the options the design filled in (the step's own stay), and its planned
    robot time as designed [s]."""

    index: int
    stage: str
    subject: str
    options: dict[str, Any]
    planned_s: float


@dataclass(frozen=True)
class PartGoal:
    """A part the design serves: the target, the yield designed for (the target, or the
    ceiling less `CEILING_MARGIN` below it), its ceiling (every designed term left out), and the
    yield predicted under the design [-]."""

    part: str
    target: float
    goal: float
    ceiling: float
    predicted: float

    @property
    def held_by_ceiling(self) -> bool:
        """The target lies above what any calibration could give this part."""
        return self.goal < self.target - 1e-9


@dataclass(frozen=True)
class Design:
    """A task's designed calibration: the target, the script with the designed options,
    each designed step, each part served, and whether every goal was reached."""

    target: float
    script: st.TaskScript
    steps: tuple[StepDesign, ...]
    parts: tuple[PartGoal, ...]
    reached: bool

    @property
    def planned_s(self) -> float:
        """The designed steps' planned robot time [s]."""
        return sum(s.planned_s for s in self.steps)


def designed_job(job: Job, q0: np.ndarray) -> tuple[Job, Design | None]:
    """`job` with its `target_yield` steps designed (a new Job on the same database), and
    the design; `job` itself and None when no step asks for a design or its plan does
    not check (the check reports why)."""
    if not job.script.asks_design:
        return job, None
    plan = job.plan(q0)
    if not plan.ok:
        return job, None
    design = design_calibration(job, plan, q0)
    return Job(design.script, job.db, collisions=job.collisions, dt=job.dt), design


class _Timer:
    """Each calibrate step's planned robot time under other options, from where the plan
    starts it (cached)."""

    def __init__(self, job: Job, plan: Plan) -> None:
        self.job = job
        self.q_from: dict[int, np.ndarray] = {}
        for sp in plan.steps:
            for t in sp.timed:
                if isinstance(t.item, Action) and t.q_from is not None:
                    self.q_from[sp.planned.index] = t.q_from
        self._cache: dict[tuple[int, str], float] = {}

    def seconds(self, index: int, step: st.Calibrate, options: Mapping[str, Any]) -> float:
        key = (index, repr(sorted(options.items())))
        if key not in self._cache:
            clock = RobotClock()
            context = StageContext(
                self.job.db, self.job.robot, None, self.q_from[index], None, clock=clock
            )
            if step.stage == "local_map":  # its looks timed; the final plan checks them
                plan_map(options, context, design_check=False)
            else:
                get_stage(step.stage).check(options, context)
            self._cache[key] = clock.seconds
        return self._cache[key]


def design_calibration(job: Job, plan: Plan, q0: np.ndarray) -> Design:
    """The design of every `target_yield` step of a checked plan (module docstring)."""
    steps = job.script.steps
    designed = {
        i: s
        for i, s in enumerate(steps)
        if isinstance(s, st.Calibrate) and s.target_yield is not None
    }
    timer = _Timer(job, plan)
    predictor = Predictor(job, plan, q0)
    src = predictor.sources
    rigid = {s.subject: i for i, s in designed.items() if s.stage == "rigid_body"}
    maps = {s.subject: i for i, s in designed.items() if s.stage == "local_map"}
    free_looks = [p for p, i in rigid.items() if "looks" not in designed[i].options]
    free_maps = [r for r, i in maps.items() if "repeats" not in designed[i].options]

    # the goals: a part's own location's target, else its hole's map's
    placements = predictor.placements
    target: dict[str, float] = {}
    for pl in placements:
        ts = [designed[rigid[pl.pick.part]].target_yield] if pl.pick.part in rigid else []
        ts += [designed[maps[pl.region]].target_yield] if pl.region in maps else []
        if ts:
            target[pl.pick.part] = max(t for t in ts if t is not None)
    for p in free_looks:
        src.looks[p] = math.inf
    for r in free_maps:
        src.repeats[r] = math.inf
    ceiling = {p.part: p.p_within for p in predictor.predict(set(target), radius=False)}
    goal = {part: min(t, (ceiling[part] or 0.0) - CEILING_MARGIN) for part, t in target.items()}
    top = max(target.values(), default=0.0)
    goal_all = min(top, sum((ceiling[p] or 0.0) for p in goal) / max(len(goal), 1) - MEAN_MARGIN)

    def looks_for(part: str) -> int | None:
        """The fewest looks reaching the part's goal under the sweeps set now."""
        for n in LOOKS:
            src.looks[part] = n
            if _yield(predictor.predict({part}, radius=False), part) >= goal[part]:
                return n
        return None

    best: tuple[float, int | None, dict[str, int]] | None = None
    for sweeps in REPEATS if free_maps else (None,):
        for r in free_maps:
            src.repeats[r] = sweeps if sweeps is not None else math.inf
        chosen: dict[str, int] = {}
        for p in free_looks:
            n = looks_for(p) if p in goal else LOOKS[0]
            if n is None:
                break
            chosen[p] = n
        else:
            for p in free_looks:
                src.looks[p] = chosen[p]
            _raise_mean(predictor, chosen, goal_all, set(goal), timer, rigid, designed)
            now = predictor.predict(set(goal), radius=False)
            if all(_yield(now, p) >= g for p, g in goal.items()) and _mean(now) >= goal_all:
                cost = sum(
                    _rigid_time(timer, rigid[p], designed[rigid[p]], chosen[p]) for p in free_looks
                )
                if sweeps is not None:
                    cost += sum(
                        timer.seconds(
                            maps[r], designed[maps[r]], _map_options(designed[maps[r]], sweeps)
                        )
                        for r in free_maps
                    )
                if best is None or cost < best[0]:
                    best = (cost, sweeps, chosen)
    reached = best is not None
    if best is None:  # no design reaches every goal: the most sweeps, and for each part
        # the fewest looks that reach its own goal there, the most where none does
        for r in free_maps:
            src.repeats[r] = REPEATS[-1]
        densest = {p: (looks_for(p) if p in goal else LOOKS[0]) or LOOKS[-1] for p in free_looks}
        best = (0.0, REPEATS[-1] if free_maps else None, densest)
    _, sweeps, chosen = best
    for r in free_maps:
        src.repeats[r] = float(sweeps or REPEATS[-1])
    for p in free_looks:
        src.looks[p] = chosen[p]
    final = {p.part: p for p in predictor.predict()}

    new_steps = list(steps)
    out: list[StepDesign] = []
    for i, s in designed.items():
        fill: dict[str, Any] = {"speed": SPEED, **TCF.get(s.stage, {})}
        if s.stage == "rigid_body" and s.subject in chosen:
            fill["looks"] = chosen[s.subject]
        if s.stage == "local_map" and s.subject in free_maps:
            fill["repeats"] = sweeps
        fill = {k: v for k, v in fill.items() if k not in s.options}
        options = {**s.options, **fill}
        new_steps[i] = dataclasses.replace(s, options=options, target_yield=None)
        out.append(StepDesign(i + 1, s.stage, s.subject, fill, timer.seconds(i, s, options)))
    parts = tuple(
        PartGoal(p, target[p], goal[p], ceiling[p] or 0.0, _yield(list(final.values()), p))
        for p in goal
    )
    script = dataclasses.replace(job.script, steps=tuple(new_steps))
    first = next(iter(designed.values()))
    return Design(first.target_yield or 0.0, script, tuple(out), parts, reached)


def _raise_mean(
    predictor: Predictor,
    chosen: dict[str, int],
    goal_all: float,
    parts: set[str],
    timer: _Timer,
    rigid: dict[str, int],
    designed: dict[int, st.Calibrate],
) -> None:
    """More looks where they buy the most predicted yield per second, until the job's
    placements reach `goal_all` on average (or every part has the most looks); `chosen`
    and the predictor's looks are raised in place."""
    src = predictor.sources

    def seconds(p: str, n: int) -> float:
        return _rigid_time(timer, rigid[p], designed[rigid[p]], n)

    while _mean(predictor.predict(parts, radius=False)) < goal_all:
        gains = []
        for p, n in chosen.items():
            if n == LOOKS[-1]:
                continue
            nxt = LOOKS[LOOKS.index(n) + 1]
            now = _yield(predictor.predict({p}, radius=False), p)
            src.looks[p] = nxt
            gain = _yield(predictor.predict({p}, radius=False), p) - now
            src.looks[p] = n
            gains.append((gain / max(seconds(p, nxt) - seconds(p, n), 1e-6), p, nxt))
        if not gains:
            return
        _, p, nxt = max(gains)
        chosen[p] = nxt
        src.looks[p] = nxt


def _mean(predictions: list[PartPrediction]) -> float:
    """The placements' mean predicted yield (0 for one not predicted)."""
    ys = [p.p_within if p.p_within is not None else 0.0 for p in predictions]
    return sum(ys) / len(ys) if ys else 1.0


def _yield(predictions: list[PartPrediction], part: str) -> float:
    """The lowest predicted yield of `part`'s placements (0: not predicted)."""
    ys = [p.p_within for p in predictions if p.part == part]
    return min((y if y is not None else 0.0) for y in ys) if ys else 0.0


def _map_options(step: st.Calibrate, sweeps: int) -> dict[str, Any]:
    return {"speed": SPEED, **step.options, "repeats": sweeps}


def _rigid_time(timer: _Timer, index: int, step: st.Calibrate, looks: int) -> float:
    """A location's planned robot time with `looks` per feature: linear in the looks (each
    later look the same back-off and return), timed at one and two."""
    base = {"speed": SPEED, **step.options}
    one = timer.seconds(index, step, {**base, "looks": 1})
    if looks == 1:
        return one
    two = timer.seconds(index, step, {**base, "looks": 2})
    return one + (looks - 1) * (two - one)

"""Each placement's predicted error against its tolerance, before anything moves: the
uncertainty of the calibration the task plans (or the database already holds) and the
robot's stated repeatability carried to every `place` step.

For a part P picked at one pose and placed at another, its error in the hole's plane is
the sum of independent terms (each a 2 x 2 covariance [m²] in the base plane, turned into
the hole's axes at the end; `robline.predict.noise` for one arrival):

- **pick**: the cup's arrival noise at the pick (at the part's origin, the lever from the
  flange): the part is held with it and carried, turned by the flange's yaw change;
- **place**: the arrival noise at the place (at the hole, the part's origin then);
- **location** (a `rigid_body` of P in the task, or a revision of it): its features seen by
  the camera, each the mean of `looks` fresh arrivals, fitted as a planar rigid body: at
  the part's origin x, C_f (1/N + |x - c|² / S) with C_f a feature's noise, c the
  features' centroid, S the sum of their squared distances to it; the turn's variance
  C_f / S (per axis). The map's error at the part is common to the camera that locates it
  and the cup that picks it (the same map pre-corrects both), so it does not enter;
- **map** (a `local_map` of the hole's region in the task, or in the database): the map's
  prediction error at the hole, a look's noise times p / n (its parameters p, its in-focus
  looks n: the mean leverage of a least-squares fit);
- **unmeasured**: a part no stage locates, a hole no map covers: the robot's stated absolute
  accuracy (`pose_accuracy`, a 3 sigma band) per axis, or no prediction when the cell
  states none.

Nothing here reads the virtual cell: the inputs are the cell file's statements, the
task's calibrate steps (their designs) and the database's revisions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from robline.calibration.base import StageContext
from robline.calibration.registry import result_of
from robline.cell.db import CellDatabase
from robline.cell.spec import BASE, FLANGE
from robline.errors import RoblineError
from robline.job.runner import Job, Plan
from robline.plan.motion import Action, Motion
from robline.predict.noise import Repeatability, plane_covariance
from robline.predict.yields import within_circle
from robline.task import steps as st

if TYPE_CHECKING:
    from robline.calibration.local_map.result import LocalMapResult

__all__ = [
    "HARMONIC_PARAMETERS",
    "PartPrediction",
    "Predictor",
    "Term",
    "predict_placements",
    "region_of",
]

#: a map's parameters when the task's map is yet to be chosen: the harmonic SCARA map's
#: six (`robline.compensation.model`, eq. 5)
HARMONIC_PARAMETERS = 6


@dataclass(frozen=True)
class Term:
    """One source of a placement's error: its name, covariance in the hole's axes [m²]."""

    name: str
    covariance: np.ndarray

    @property
    def sigma(self) -> tuple[float, float]:
        """Standard deviations along the hole's x and y [m]."""
        return float(math.sqrt(self.covariance[0, 0])), float(math.sqrt(self.covariance[1, 1]))


@dataclass(frozen=True)
class PartPrediction:
    """A placement predicted: the part, its hole, the place step (1-based), the position
    tolerance [m] and angle tolerance [rad] (None: none), the error's standard deviations
    along the hole's x and y [m], the radius holding 95 % of it [m], the turn's standard
    deviation [rad], the probability of being within both tolerances (None: not
    predicted, `why`), and the terms."""

    part: str
    hole: str
    step: int
    tolerance: float | None
    tolerance_angle: float | None
    sigma_x: float
    sigma_y: float
    r95: float
    sigma_angle: float
    p_within: float | None
    terms: list[Term] = field(default_factory=list)
    why: str = ""


@dataclass
class _Pick:
    part: str
    T_m_e: np.ndarray
    p_part: np.ndarray


def _yaw(T: np.ndarray) -> float:
    return math.atan2(float(T[1, 0]), float(T[0, 0]))


def _rot2(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


class _Sources:
    """What the task's calibration (or the database's) says of each part and region."""

    def __init__(self, job: Job, db: CellDatabase, q0: np.ndarray) -> None:
        self.job, self.db = job, db
        self.context = StageContext(db, job.robot, None, np.asarray(q0, dtype=float))
        self.rigid: dict[str, dict[str, Any]] = {}
        self.maps: dict[str, dict[str, Any]] = {}
        for s in job.script.steps:
            if isinstance(s, st.Calibrate) and s.stage == "rigid_body":
                self.rigid[str(s.options.get("frame"))] = dict(s.options)
            elif isinstance(s, st.Calibrate) and s.stage == "local_map":
                self.maps[str(s.options.get("region"))] = dict(s.options)
        #: a design's looks per located part and sweeps per mapped region, in place of the
        #: task's (`robline.predict.design`; math.inf: the term left out, the ceiling)
        self.looks: dict[str, float] = {}
        self.repeats: dict[str, float] = {}
        self._setups: dict[str, Any] = {}
        self._in_focus: dict[tuple[str, float], tuple[int, np.ndarray]] = {}
        self.done: dict[str, LocalMapResult] = {}
        self.located: set[str] = set()
        for rev in db.history():
            if rev.source != "calibration":
                continue
            r = result_of(rev.data)
            if r is not None and r.stage == "local_map":  # a map's result (registry.RESULTS)
                done = cast("LocalMapResult", r)
                self.done[done.region] = done
            elif rev.data.get("stage") == "rigid_body":
                self.located.update(c.frame for c in rev.changes)

    def location(
        self, part: str, noise: Repeatability, T_m_e: np.ndarray, x_m: np.ndarray
    ) -> tuple[np.ndarray, float] | None:
        """(covariance at the part's origin [m²], the turn's variance [rad²]) of its
        rigid-body location, None when nothing locates it."""
        if part in self.rigid:
            return self._location(part, self.rigid[part], noise, T_m_e, x_m)
        if part in self.located:  # by an earlier run: the stage's default design
            return self._location(part, {"frame": part}, noise, T_m_e, x_m)
        return None

    def _location(
        self,
        part: str,
        options: Mapping[str, Any],
        noise: Repeatability,
        T_m_e: np.ndarray,
        x_m: np.ndarray,
    ) -> tuple[np.ndarray, float]:
        if part not in self._setups:
            # a check that locates nothing does not import the stage's planning (30 ms)
            from robline.calibration.rigid.plan import plan_rigid  # noqa: PLC0415

            self._setups[part] = plan_rigid(options, self.context)
        setup = self._setups[part]
        looks = self.looks.get(part, setup.looks)
        T_e_v = self.job.robot.T_e_tcf(setup.camera)
        C_look = plane_covariance(noise, T_m_e[:3, :3] @ T_e_v[:3, 3]) / looks
        f = np.array([self.db.resolve(BASE, ft.name)[:2, 3] for ft in setup.features])
        c = f.mean(axis=0)
        spread = float(np.sum((f - c) ** 2))
        d2 = float(np.sum((x_m[:2] - c) ** 2))
        var_f = float(np.trace(C_look)) / 2.0
        return C_look * (1.0 / len(f) + d2 / spread), var_f / spread

    def map_error(self, region: str, noise: Repeatability, T_m_e: np.ndarray) -> np.ndarray | None:
        """The map's prediction error covariance at a pose in `region` [m²], None: no map."""
        if region in self.maps:
            repeats = self.repeats.get(region)
            if repeats == math.inf:
                return np.zeros((2, 2))
            n, T_e_v = self.map_looks(region, repeats)
            p = HARMONIC_PARAMETERS
        elif region in self.done:
            r = self.done[region]
            n = sum(1 for k in r.readings if k.depth == 0.0)
            p = r.parameters
            T_e_v = self.db.resolve(FLANGE, r.camera)
        else:
            return None
        C_look = plane_covariance(noise, T_m_e[:3, :3] @ T_e_v[:3, 3])
        return C_look * p / max(n, 1)

    def map_looks(self, region: str, repeats: float | None) -> tuple[int, np.ndarray]:
        """The in-focus looks of the task's map of `region` with `repeats` sweeps (None: as
        the task writes it), and its camera's TCF in the flange [m]."""
        options = dict(self.maps[region])
        if repeats is not None:
            options["repeats"] = int(repeats)
        key = (region, float(options.get("repeats", 0)))
        if key not in self._in_focus:
            # a check that maps nothing does not import the maps' planning (70 ms)
            from robline.calibration.local_map.plan import plan_map  # noqa: PLC0415

            setup = plan_map(options, self.context, design_check=False)
            self._in_focus[key] = (sum(1 for k in setup.looks if k.depth == 0.0), setup.T_e_v)
        return self._in_focus[key]


def region_of(db: CellDatabase, name: str) -> str | None:
    """The region frame `name` lies in (its nearest ancestor of kind region), or None."""
    spec = db.spec()
    f = spec.frames.get(name)
    while f is not None:
        if f.kind == "region":
            return f.name
        f = spec.frames.get(f.parent) if f.parent else None
    return None


@dataclass(frozen=True)
class _Placement:
    """A place step's part as the plan carries it: the step (1-based), the step, its
    pick, and the flange where the part is let go [m]."""

    index: int
    step: st.Place
    pick: _Pick
    T_m_e: np.ndarray
    hole: str
    T_m_hole: np.ndarray
    tolerance: Mapping[str, Any]
    region: str | None


class Predictor:
    """A checked plan's placements, predicted again under other designs of its calibration
    (`sources.looks`, `sources.repeats`; `robline.predict.design`)."""

    def __init__(self, job: Job, plan: Plan, q0: np.ndarray) -> None:
        if not plan.ok:
            raise RoblineError("a placement is predicted from a plan that checked")
        self.job, self.db = job, job.db
        spec = self.db.spec()
        self.noise = Repeatability.stated(spec.robot.repeatability)
        self.accuracy = spec.robot.pose_accuracy
        self.sources = _Sources(job, self.db, q0)
        self.placements = _placements(job, plan)

    def predict(self, parts: set[str] | None = None, radius: bool = True) -> list[PartPrediction]:
        """Every placement (of `parts`, None: all) under the design `sources` holds now;
        `radius` False leaves r95 out (nan: a design's search needs only the yield)."""
        return [
            _one(p, self.noise, self.accuracy, self.sources, radius)
            for p in self.placements
            if parts is None or p.pick.part in parts
        ]


def _placements(job: Job, plan: Plan) -> list[_Placement]:
    robot, db = job.robot, job.db
    picks: dict[str, _Pick] = {}
    out: list[_Placement] = []
    for sp in plan.steps:
        last: Motion | None = None
        for item in sp.planned.items:
            if isinstance(item, Motion):
                last = item
                continue
            if not isinstance(item, Action) or item.part is None or last is None:
                continue
            T_m_e = robot.robot.fk(last.q_goal)
            if item.kind == "vacuum_on":
                picks[item.part] = _Pick(item.part, T_m_e, db.resolve(BASE, item.part)[:3, 3])
            elif (
                item.kind == "vacuum_off"
                and item.part in picks
                and isinstance(sp.planned.step, st.Place)
            ):
                at = sp.planned.step.at
                out.append(
                    _Placement(
                        sp.planned.index + 1,
                        sp.planned.step,
                        picks.pop(item.part),
                        T_m_e,
                        db.frame(at).name,
                        db.resolve(BASE, at),
                        db.frame(at).attrs.get("tolerance") or {},
                        region_of(db, at),
                    )
                )
    return out


def predict_placements(job: Job, plan: Plan, q0: np.ndarray) -> list[PartPrediction]:
    """Every place step of a checked plan, predicted (module docstring)."""
    return Predictor(job, plan, q0).predict()


def _one(
    pl: _Placement,
    noise: Repeatability,
    accuracy: float | None,
    sources: _Sources,
    radius: bool = True,
) -> PartPrediction:
    pick, T_m_e, T_m_hole, hole = pl.pick, pl.T_m_e, pl.T_m_hole, pl.hole
    turn = _yaw(T_m_e) - _yaw(pick.T_m_e)
    R = _rot2(turn)
    C_pick = plane_covariance(noise, pick.p_part - pick.T_m_e[:3, 3])
    terms = [
        ("pick", R @ C_pick @ R.T),
        ("place", plane_covariance(noise, T_m_hole[:3, 3] - T_m_e[:3, 3])),
    ]
    var_angle = 2.0 * noise.sigma_r**2
    why = ""
    unmeasured = None if accuracy is None else (accuracy / 3.0) ** 2 * np.eye(2)
    loc = sources.location(pick.part, noise, pick.T_m_e, pick.p_part)
    if loc is not None:
        terms.append(("location", R @ loc[0] @ R.T))
        var_angle += loc[1]
    elif unmeasured is not None:
        terms.append(("part unmeasured", unmeasured))
    else:
        why = f"{pick.part} is not located and the cell states no pose accuracy"
    C_map = sources.map_error(pl.region, noise, T_m_e) if pl.region else None
    if C_map is not None:
        terms.append(("map", C_map))
    elif unmeasured is not None:
        terms.append(("hole unmapped", unmeasured))
    else:
        why = why or f"no map covers {hole} and the cell states no pose accuracy"
    R_h = T_m_hole[:2, :2].T  # base plane -> the hole's axes
    hole_terms = [Term(name, R_h @ C @ R_h.T) for name, C in terms]
    C = sum((t.covariance for t in hole_terms), np.zeros((2, 2)))
    tol_p, tol_a = pl.tolerance.get("position"), pl.tolerance.get("orientation")
    if loc is None and tol_a is not None and not why:
        why = f"{pick.part}'s turn as delivered is not measured (no rigid_body locates it)"
    p_within = None
    if not why:
        p_pos = within_circle(C, float(tol_p)) if tol_p is not None else 1.0
        p_ang = (
            math.erf(float(tol_a) / math.sqrt(2.0 * var_angle))
            if tol_a is not None and var_angle > 0
            else 1.0
        )
        p_within = p_pos * p_ang
    return PartPrediction(
        pick.part,
        hole,
        pl.index,
        None if tol_p is None else float(tol_p),
        None if tol_a is None else float(tol_a),
        float(math.sqrt(C[0, 0])),
        float(math.sqrt(C[1, 1])),
        _radius(C, 0.95) if radius else math.nan,
        math.sqrt(var_angle),
        p_within,
        hole_terms,
        why,
    )


def _radius(C: np.ndarray, p: float) -> float:
    """The radius [m] holding the share `p` of a zero-mean 2-D Gaussian (bisection)."""
    lo, hi = 0.0, 10.0 * math.sqrt(float(np.trace(C))) + 1e-12
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if within_circle(C, mid) < p else (lo, mid)
    return hi

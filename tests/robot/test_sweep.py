"""The certified path check (robline.robot.collision.sweep) against the dense one, sample by sample:
every path of every shipped task, and random motions of the three robots; the bounds it rests on
against coal's exact distances."""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pytest

from robline.cell.db import CellDatabase
from robline.cell.loader import load_cell
from robline.cell.spec import WORLD
from robline.job.runner import Job, start_joints
from robline.robot.chain import JointFrames
from robline.robot.collision import CollisionWorld
from robline.robot.collision import world as world_module
from robline.robot.collision.batch import PathQuery
from robline.robot.collision.bounds import capsule_capsule, cover_of, sphere_box
from robline.robot.collision.reach import never_within
from robline.robot.model import load_robot
from robline.task import parse_task

ROOT = Path(__file__).resolve().parents[2]
TASKS = sorted((ROOT / "tasks").glob("*.yaml"))
CELLS = ROOT / "cells"
SEED = 20261225
#: random motions per robot (SCARA, UR5, Panda): over 1 000 in all
RANDOM_MOTIONS = {"scara_assembly.yaml": 600, "ur5_assembly.yaml": 250, "panda_assembly.yaml": 250}
SAMPLES = 48  #: samples of a random motion
#: a bound and coal's distance agree to rounding where both are exact [m]
EXACT_TOL = 1e-9


def _trajectories(plan) -> list[np.ndarray]:  # type: ignore[no-untyped-def]
    return [t.trajectory.q for st in plan.steps for t in st.timed if t.trajectory is not None]


@pytest.mark.parametrize("path", TASKS, ids=lambda p: p.name)
def test_every_shipped_task_plans_at_once_as_step_by_step_with_the_dense_check(
    path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The plan at once (all paths bounded together, `certify`, or replayed densely for an
    arm whose links stay close) succeeds, and is sample for sample the plan made step by
    step with the dense check at every sample, in which every path's certified answer
    (`check_path`) is also the dense one."""
    from robline.job import runner

    calls = {"at once": 0, "paths": 0}
    check = CollisionWorld.check_path
    at_once = runner.plan_at_once

    def counted(*args):  # type: ignore[no-untyped-def]
        out = at_once(*args)
        calls["at once"] += out is not None
        return out

    monkeypatch.setattr(runner, "plan_at_once", counted)
    script = parse_task(path)
    with CellDatabase.create(tmp_path / "cell.db", load_cell(script.cell)) as db:
        job = Job(script, db)
        q0 = start_joints(job)
        fast = job.plan(q0)
        assert fast.ok, fast.errors
        assert calls["at once"] == 1

        def dense(world, Q, ignore=(), dense=False):  # type: ignore[no-untyped-def]
            ref = check(world, Q, ignore, dense=True)
            mine = check(world, Q, ignore)
            assert (ref is None) == (mine is None) and (ref is None or ref.index == mine.index)
            calls["paths"] += 1
            return ref

        monkeypatch.setattr(CollisionWorld, "check_path", dense)
        monkeypatch.setattr(runner, "plan_at_once", lambda *a: None)
        slow = job.plan(q0)
    assert slow.ok, slow.errors
    assert calls["paths"] > 10
    a, b = _trajectories(fast), _trajectories(slow)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def _random_world(
    cell: str, tmp_path: Path
) -> tuple[CollisionWorld, dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """The cell's collision world, where its parts rest (T_world_part), the joint limits."""
    spec = load_cell(CELLS / cell)
    robot = load_robot(spec.robot, spec.base_dir)
    with CellDatabase.create(tmp_path / "cell.db", spec) as db:
        world = CollisionWorld.from_cell(robot, db)
        rest = {n: db.resolve(WORLD, n) for n, k in world.objects().items() if k == "part"}
    return world, rest, robot.lower, robot.upper


@pytest.mark.parametrize("cell", sorted(RANDOM_MOTIONS))
def test_random_motions_agree_with_the_dense_check(
    cell: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Straight joint-space motions between random configurations, some short, some with a
    part held and some contacts allowed: the first colliding sample and its pairs are the
    dense check's, and a motion is never certified free when it collides. The bounds are
    asked for every path here (as if it were long, and on an arm whose links they cannot
    clear: `SWEEP_MIN`, `bounds_pay`), so that they are what is tested."""
    monkeypatch.setattr(world_module, "SWEEP_MIN", 0)
    monkeypatch.setattr(CollisionWorld, "bounds_pay", lambda self, query: True)
    world, rest, lo, hi = _random_world(cell, tmp_path)
    rng = np.random.default_rng(SEED)
    parts = sorted(rest)
    statics = sorted(n for n, k in world.objects().items() if k in ("part", "fixture"))
    tool = next(n for n, k in world.objects().items() if k == "tool")
    grip = np.eye(4)
    grip[2, 3] = 0.03  # the part 30 mm below the flange
    hits = close = grazing = 0
    for i in range(RANDOM_MOTIONS[cell]):
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if i % 2:  # from near the middle of the limits, where arms stand clear more often
            a = np.clip(0.5 * (lo + hi) + rng.normal(0.0, 0.2, len(a)) * (hi - lo), lo, hi)
        if i % 3 == 0:  # short motions, mostly near where they start
            b = np.clip(a + rng.normal(0.0, 0.05, len(a)) * (hi - lo), lo, hi)
        Q = a + np.linspace(0.0, 1.0, SAMPLES)[:, None] * (b - a)
        held = parts[i % len(parts)] if i % 4 == 0 else None
        if held is not None:
            world.attach(held, grip)
        ignore = [(tool, statics[i % len(statics)])] if i % 5 == 0 else []
        ref = world.check_path(Q, ignore, dense=True)
        fast = world.check_path(Q, ignore)
        assert (ref is None) == (fast is None), i
        if ref is not None:
            assert fast is not None and (fast.index, fast.report) == (ref.index, ref.report), i
            hits += 1
        queries = [PathQuery(Q, *world.path_state(ignore))]
        certified = world.certify(queries)
        assert not (certified and ref is not None), i  # no collision missed
        close += ref is None and not certified  # free, but too close for the bounds alone
        found = world._sweep.candidates(queries, world._threshold)
        grazing += ref is None and len(found.path) > 0
        if held is not None:
            world.detach(held, rest[held])
    n = RANDOM_MOTIONS[cell]
    # colliding motions, and free ones that pass close enough for the exact check to decide
    assert 0.05 * n < hits < 0.95 * n and grazing > 0.02 * n, (hits, grazing, close)


def test_sphere_box_is_the_exact_distance_outside() -> None:
    rng = np.random.default_rng(SEED)
    for _ in range(200):
        h = rng.uniform(0.01, 0.2, 3)
        R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        R *= np.sign(np.linalg.det(R))
        o, c, r = rng.normal(0, 0.1, 3), rng.normal(0, 0.4, 3), rng.uniform(0.001, 0.05)
        d = float(sphere_box(c[:, None], np.array([r]), o[:, None], R[:, :, None], h[:, None])[0])
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        exact = coal.distance(
            coal.Sphere(r),
            coal.Transform3s(np.eye(3), c),
            coal.Box(*(2 * h)),
            coal.Transform3s(R, o),
            req,
            res,
        )
        if exact > 1e-6:
            assert abs(d - exact) < 1e-7
        else:
            assert d <= 1e-7


def test_capsule_capsule_is_the_exact_distance_outside() -> None:
    rng = np.random.default_rng(SEED)
    for _ in range(300):
        caps = []
        for _ in range(2):
            R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
            R *= np.sign(np.linalg.det(R))
            c, half, rad = rng.normal(0, 0.2, 3), rng.uniform(0.0, 0.2), rng.uniform(0.001, 0.05)
            caps.append((c - half * R[:, 2], c + half * R[:, 2], rad, R, c, half))
        (a0, a1, ra, Ra, ca, ha), (b0, b1, rb, Rb, cb, hb) = caps
        d = float(
            capsule_capsule(
                a0[:, None], a1[:, None], np.array([ra]), b0[:, None], b1[:, None], np.array([rb])
            )[0]
        )
        exact = coal.distance(
            coal.Capsule(ra, 2 * ha),
            coal.Transform3s(Ra, ca),
            coal.Capsule(rb, 2 * hb),
            coal.Transform3s(Rb, cb),
            coal.DistanceRequest(),
            coal.DistanceResult(),
        )
        if exact > 1e-6:
            assert abs(d - exact) < 1e-6
        else:
            assert d <= 1e-6


@pytest.mark.parametrize(
    "geometry",
    [coal.Box(0.445, 0.12, 0.04), coal.Cylinder(0.012, 0.33), coal.Sphere(0.03)],
    ids=["box", "cylinder", "sphere"],
)
def test_every_volume_of_a_cover_holds_the_geometry(geometry: coal.CollisionGeometry) -> None:
    """Points drawn inside the geometry lie in its box, coarse sphere, capsule and a fine sphere."""
    cv = cover_of(geometry)
    rng = np.random.default_rng(SEED)
    pts = rng.uniform(-1.0, 1.0, (4000, 3)) * cv.half
    inside = np.array([geometry_contains(geometry, p) for p in pts])
    pts = pts[inside]
    assert len(pts) > 1000
    assert (np.linalg.norm(pts - cv.center, axis=1) <= cv.radius + EXACT_TOL).all()
    seg = cv.ends[1] - cv.ends[0]
    u = np.clip((pts - cv.ends[0]) @ seg / (seg @ seg), 0.0, 1.0)
    assert (
        np.linalg.norm(pts - cv.ends[0] - u[:, None] * seg, axis=1) <= cv.capsule_radius + EXACT_TOL
    ).all()
    d = np.linalg.norm(pts[:, None, :] - cv.fine_centers[None], axis=2) - cv.fine_radii
    assert (d.min(axis=1) <= EXACT_TOL).all()


def geometry_contains(geometry: coal.CollisionGeometry, p: np.ndarray) -> bool:
    if isinstance(geometry, coal.Sphere):
        return bool(np.linalg.norm(p) <= geometry.radius)
    if isinstance(geometry, coal.Cylinder):
        return bool(np.hypot(p[0], p[1]) <= geometry.radius and abs(p[2]) <= geometry.halfLength)
    return True  # a box fills its own box


def test_scara_arm_and_quill_never_meet_but_a_reaching_tool_may(tmp_path: Path) -> None:
    """Link 1 and the quill cannot come within 1 mm anywhere in the limits (they are certified
    apart: folded, the quill passes 158 mm beside link 1's axis); a ball on the wrist that
    reaches link 1 is not."""
    spec = load_cell(CELLS / "scara_assembly.yaml")
    robot = load_robot(spec.robot, spec.base_dir)
    frames = JointFrames(robot.model)
    with CellDatabase.create(tmp_path / "cell.db", spec) as db:
        world = CollisionWorld.from_cell(robot, db)
    sweep = world._sweep
    link1, quill = sweep.row[world._gids["link1"][0]], sweep.row[world._gids["quill_link"][0]]
    _, placed = world.path_state()
    j1, j3 = int(sweep.mjoint[link1]), int(sweep.mjoint[quill])
    assert never_within(
        frames,
        j1,
        placed.points[link1, 1:],
        placed.cap_r[link1],
        j3,
        placed.points[quill, 1:],
        placed.cap_r[quill],
        1e-3,
    )
    ball = np.zeros((2, 3))  # a ball of 0.3 m about the wrist reaches link 1 somewhere
    assert not never_within(
        frames, j1, placed.points[link1, 1:], placed.cap_r[link1], 4, ball, 0.3, 1e-3
    )

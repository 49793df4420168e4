"""The local_map stage in the virtual cell with the robot's errors on: the camera commanded
over held-out features with the region's model lands within the paper's Table III figures
(the truth scores it), and the stage's refusals leave the robot and the database alone."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers.maps import DEG, MM, calibrated_rig, camera_misses, mapping_spec
from helpers.stages import Rig

from robline.calibration.base import apply_correction
from robline.calibration.local_map.fit import CANDIDATES
from robline.calibration.local_map.result import LocalMapResult
from robline.calibration.registry import get_stage
from robline.cli.results import map_report
from robline.errors import CalibrationError
from robline.sim.cell import VirtualCell

HOLDOUT = {"p_region": ["p5", "p8"], "a_region": ["a6", "a7"]}
#: the issue's target (Table III, compensation on): held-out points [m]
MEAN_TOL, WORST_TOL, THETA_TOL = 0.015 * MM, 0.045 * MM, 0.02 * DEG


#: the polynomial candidates (the kinematic one left out: its own test below)
POLYNOMIAL = [n for n, (coordinates, _, _) in CANDIDATES.items() if coordinates != "kinematic"]


@pytest.mark.parametrize("region", ["p_region", "a_region"])
def test_a_mapped_region_puts_the_camera_on_held_out_features(tmp_path, region) -> None:
    rig = calibrated_rig(tmp_path, seed=3)
    options = {"region": region, "holdout": HOLDOUT[region], "models": POLYNOMIAL}
    c = get_stage("local_map").run(options, rig.context())
    assert c.changes == {} and set(c.models) == {region}
    r = c.result
    assert isinstance(r, LocalMapResult)
    posts = ["p9", "p10", "p11"] if region == "p_region" else []  # on the gauge posts
    assert r.holdout == HOLDOUT[region] and len(r.features) == 8 + len(posts)
    assert r.model == "joint_harmonic"  # of the polynomials, the data choose the SCARA's own
    tilt = r.tilt
    if posts:
        assert tilt is not None and (tilt.raised, tilt.degree) == (posts, 1)
    else:
        assert tilt is None
    lean = r.lean  # from the defocused looks at the board's own dots: the virtual
    # cell's flange leans alike over a board within the noise, so the data keep it constant
    assert lean is not None
    assert lean.degree == 0 and lean.lever == pytest.approx(0.150, abs=2e-3)
    assert [sc.degree for sc in lean.scores if sc.loo_rms is not None] == [0, 1]
    assert sorted(lean.features) == sorted(f for f in r.features if f not in posts)
    assert r.residual < 0.02 * MM  # the held-out RMS: about the repeatability
    rev = apply_correction(rig.db, c)
    model = rig.db.region_model(region)
    assert model is not None and model["region"] == region and rig.db.head() == rev
    assert rig.db.history()[-1].models[0].region == region
    turns = [0.0, -45 * DEG]  # a mapped yaw and one between the mapped ones
    off = camera_misses(rig, HOLDOUT[region], None, turns, repeats=1)
    on = camera_misses(rig, HOLDOUT[region], model, turns, repeats=3)
    miss_off, miss_on = np.hypot(off[:, 0], off[:, 1]), np.hypot(on[:, 0], on[:, 1])
    assert miss_off.mean() > 0.2 * MM  # the robot is ~1 mm off uncompensated
    assert miss_on.mean() <= MEAN_TOL and miss_on.max() <= WORST_TOL, miss_on / MM
    # the camera's yaw, fitted from the looks at offsets, puts its vision frame on the
    # goal's yaw within the 0.02 deg (its TCF stage leaves 0.03 deg on this seed)
    assert len(c.result.tcf["camera"]) == 3 and "camera yaw" in c.reason
    report = "\n".join(map_report(r))  # what `robline calibrate` prints of it
    assert "yaw" in report and "from the looks at offsets" in report
    assert "lean (constant, from defocused looks at 8 features)" in report
    assert "its degree chosen by leave-one-out over the defocused looks (constant" in report
    assert np.abs(on[:, 2]).max() < THETA_TOL < np.abs(off[:, 2]).mean()
    # the record as the revision stores it reads back, and one from before the lever and
    # the camera's tilt were shared (no such keys) reads with them None
    data = r.to_data()
    assert LocalMapResult.from_data(data).to_data() == data
    old = LocalMapResult.from_data(
        {k: v for k, v in data.items() if k not in ("lever_from", "turn", "camera_tilt")}
    )
    assert (old.lever_from, old.turn, old.camera_tilt) == (None, None, None)


def test_refusals_before_motion(tmp_path) -> None:
    rig = Rig(tmp_path, mapping_spec(), 1)
    stage, n = get_stage("local_map"), len(rig.cell.log)
    bad = [
        ({}, "name the region"),
        ({"region": "p_ref"}, "regions: p_region, a_region"),
        ({"region": "p_region", "features": ["p1", "chip1_f1"]}, "on part 'chip1'"),
        ({"region": "p_region", "features": ["p1", "a1"]}, "outside the footprint"),
        ({"region": "p_region", "features": ["p1", "p2", "p3"], "holdout": ["p3"]}, "at least 3"),
        ({"region": "p_region", "holdout": ["a1"]}, "not among the mapping features"),
        ({"region": "p_region", "turns": [0]}, "cannot determine any model"),
        ({"region": "p_region", "turns": "0"}, "list of camera yaws"),
        ({"region": "p_region", "models": ["spline"]}, "unknown models"),
        ({"region": "p_region", "branch": {"knee": "up"}}, "option 'branch'"),
        ({"region": "p_region", "repeat": 2}, "did you mean"),
    ]
    for options, match in bad:
        with pytest.raises(CalibrationError, match=match):
            stage.check(options, rig.context(controller=False))
    assert len(rig.cell.log) == n
    end = stage.check({"region": "a_region"}, rig.context(controller=False))
    assert end is not None and len(rig.cell.log) == n


def test_a_missing_dot_or_a_failed_gate_changes_nothing(tmp_path) -> None:
    spec = mapping_spec()
    rig = Rig(tmp_path, spec, 2)
    head = rig.db.head()
    with pytest.raises(CalibrationError, match=r"gate max_residual .* feature 'p"):
        get_stage("local_map").run(
            {"region": "p_region", "max_residual": 0.001, "repeats": 1, "max_std": "unchecked"},
            rig.context(),
        )
    # a dot the database has that is not on the board (the truth has no p8)
    truth_file = mapping_spec()
    del truth_file.spec.frames["p8"]
    rig.cell = VirtualCell(truth_file.spec, truth_file.simulation, seed=2, q0=rig.cell.joints())
    with pytest.raises(CalibrationError, match=r"feature 'p8'.*nothing was changed"):
        get_stage("local_map").run(
            {"region": "p_region", "repeats": 1, "max_std": "unchecked"}, rig.context()
        )
    assert rig.db.head() == head and rig.db.region_model("p_region") is None


def test_moves_between_looks_that_would_collide_are_lifted(tmp_path) -> None:
    """With the cell's collision check, a move between two looks that would drag the vacuum
    (beside the camera, 20 mm above the board) through a tall part goes up and over."""
    from robline.calibration.local_map.plan import plan_map
    from robline.job.runner import stage_path_checker
    from robline.robot.collision import CollisionWorld
    from robline.trajectory.joint import plan_joint_move

    rig = Rig(tmp_path, mapping_spec(), 1)
    world = CollisionWorld.from_cell(rig.robot.robot, rig.db, tools=["camera", "vacuum"])
    check = stage_path_checker(world)
    context = rig.context(controller=False)
    s = plan_map({"region": "p_region"}, replace(context, check_path=check))
    lifted = [k for k in s.looks if k.via]
    assert lifted and all(len(k.via) == 2 for k in lifted)
    limits = rig.robot.robot.limits
    q = s.q_approach
    for k in s.looks:  # every move as run is clear
        for goal in (*k.via, k.q):
            check(plan_joint_move(q, goal, limits, s.speed).q, k.feature)
            q = goal
    for k in lifted:  # each lift raises the quill, the arm stays where it was
        assert rig.robot.robot.fk(k.via[1])[2, 3] > rig.robot.robot.fk(k.q)[2, 3] + 0.015
    # without a collision check nothing is lifted
    assert not any(k.via for k in plan_map({"region": "p_region"}, context).looks)


def test_a_dot_cut_by_the_images_border_is_looked_at_again(tmp_path) -> None:
    """The robot far enough off at a feature that the first look cuts its dot by the image's
    border (seed 352 of the Monte Carlo, at p2): the look is moved over the dot's rough
    centre and taken again, and the later sweeps re-centre from there. Here the database
    has the part board 6.5 mm from where it is (beyond the image's half-height of 6 mm)."""
    rig = calibrated_rig(tmp_path, seed=3)
    moved = rig.db.resolve("p_region", "p_ref")  # p_ref's parent
    placed = rig.cell.truth.deviations["p_ref"]  # the board as placed (the test may look)
    moved[:2, 3] += placed[:2, 3] + [6.5 * MM, 0.0]
    rig.db.apply({"p_ref": moved}, "manual", "the board moved in the database only")
    c = get_stage("local_map").run(
        {"region": "p_region", "holdout": HOLDOUT["p_region"]}, rig.context()
    )
    shifts = [np.hypot(*rd.shift) for rd in c.result.readings]
    assert max(shifts) > 0.3 * MM and sum(s > 0.0 for s in shifts) < len(shifts)
    assert c.result.residual < 0.02 * MM  # the map absorbs the board's offset


@pytest.mark.parametrize("region", ["p_region", "a_region"])
def test_the_kinematic_map_puts_the_camera_on_held_out_features(tmp_path, region) -> None:
    """Offered every candidate (`models: all`), the data choose the kinematic map on this
    seed (the SCARA's error is its kinematic parameters'); its twist carries the tilt and
    the lean."""
    rig = calibrated_rig(tmp_path, seed=3)
    options = {"region": region, "holdout": HOLDOUT[region], "models": "all"}
    c = get_stage("local_map").run(options, rig.context())
    r = c.result
    assert isinstance(r, LocalMapResult)
    assert r.model == "kinematic" and r.tilt is None and r.lean is None
    assert "kinematic parameters of the robot" in c.reason
    assert r.kinematic is not None and r.kinematic.parameters == 24  # 4 joints x 6
    assert 0 < r.kinematic.dof < 24 and r.kinematic.joint_with is None
    report = "\n".join(map_report(r))
    assert "kinematic: 24 parameters of the robot" in report and "quill tilt" not in report
    data = r.to_data()
    assert LocalMapResult.from_data(data).to_data() == data
    scores = {s.model: s for s in r.scores}
    assert scores["kinematic"].loo_rms is not None and scores["joint_harmonic"].loo_rms is not None
    apply_correction(rig.db, c)
    model = rig.db.region_model(region)
    assert model is not None and model["kinematic"] and model["robot"]
    on = camera_misses(rig, HOLDOUT[region], model, [0.0, -45 * DEG], repeats=3)
    miss = np.hypot(on[:, 0], on[:, 1])
    assert miss.mean() <= MEAN_TOL and miss.max() <= WORST_TOL, miss / MM
    assert np.abs(on[:, 2]).max() < THETA_TOL


#: a board's turn relative to the first mapped board: the camera's noise over its ~99 mm
#: lever and what the robot's yaw error changes between the boards (constant on a SCARA) [rad]
TURN_TOL = 0.01 * DEG


@pytest.mark.parametrize("models", [None, "all"])
def test_the_second_map_keeps_the_cameras_lever_and_fits_its_boards_turn(tmp_path, models) -> None:
    """The camera's lever and tilt are the camera's: the first map fits them (and with them
    its board's turn, which turns the lever alike); the second keeps both and fits its
    board's turn relative to the first board (compensation.model, "The camera's lever").
    Two kinematic maps (`models: all`) are fitted together: one robot."""
    rig = calibrated_rig(tmp_path, seed=3)
    extra = {} if models is None else {"models": models}
    first = get_stage("local_map").run({"region": "p_region", **extra}, rig.context())
    apply_correction(rig.db, first)
    options = {"region": "a_region", "holdout": ["a6", "a7"], **extra}
    c = get_stage("local_map").run(options, rig.context())
    r, p = c.result, first.result
    assert isinstance(r, LocalMapResult) and isinstance(p, LocalMapResult)
    assert p.lever_from is None and p.turn is None and p.camera_tilt is not None
    assert r.lever_from == "p_region" and r.camera_tilt == p.camera_tilt
    assert r.tcf["camera"][:2] == p.tcf["camera"][:2]  # the lever shared, the yaw its own
    dev = rig.cell.truth.deviations
    yaw = {b: np.arctan2(dev[b][1, 0], dev[b][0, 0]) for b in ("p_ref", "a_ref")}
    assert r.turn is not None
    assert abs(r.turn - (yaw["a_ref"] - yaw["p_ref"])) < TURN_TOL, (r.turn, yaw)
    assert "shared from p_region" in c.reason
    if models is None:
        assert r.kinematic is None and set(c.models) == {"a_region"}
    else:  # both kinematic on this seed: the second refits the first's looks with its own
        assert r.kinematic is not None and r.kinematic.joint_with == "p_region"
        assert set(c.models) == {"a_region", "p_region"}
        assert c.models["p_region"]["kinematic"] == c.models["a_region"]["kinematic"]
    report = "\n".join(map_report(r))
    assert "the camera's lever is shared from the map of 'p_region'" in report
    apply_correction(rig.db, c)
    model = rig.db.region_model("a_region")
    on = camera_misses(rig, ["a6", "a7"], model, [0.0, -45 * DEG], repeats=2)
    miss = np.hypot(on[:, 0], on[:, 1])
    assert miss.mean() <= MEAN_TOL and miss.max() <= WORST_TOL, miss / MM
    assert np.abs(on[:, 2]).max() < THETA_TOL

"""The kinematic local map (eq. 7 of robline.compensation.model) on the UR5: readings made
by a true robot with kinematic errors over a board placed by hand, through a camera whose
lever is off; the fit puts the camera, and the vacuum's TCF (a point the camera never was),
where the true robot takes them, to second order without noise and within the noise with it.

The camera alone cannot tell its lever error eps from a constant turn of the flange about
its axis (both turn with the flange): a fit that takes eps puts that turn in it, which is
right for the camera and for every tool whose TCF was calibrated under the same turn (the
job's order: the TCF stages first), and not for a tool whose TCF is exact, as here. So the
vacuum is checked with the lever known (as a later region's map has it), the camera with
the lever fitted."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers.kinematics import true_robot

from robline.calibration.local_map.fit import Readings, misses
from robline.calibration.local_map.joint import fit_joint, looks_json, readings_of
from robline.calibration.local_map.kinematic import (
    RIDGES,
    choose_ridge,
    fit_kinematic,
    ridge_scores,
)
from robline.calibration.local_map.select import select
from robline.cell.db import CellDatabase
from robline.cell.loader import load_cell_file
from robline.compensation.correct import compensate_q
from robline.compensation.model import LocalMap
from robline.compensation.regions import _parse
from robline.geometry import se3
from robline.plan.targets import tcf_on_target
from robline.robot.cell_robot import CellRobot
from robline.robot.error_jacobian import PER_JOINT
from robline.sim.truth import TrueRobot

CELLS = Path(__file__).resolve().parents[3] / "cells"
MM, DEG = 1e-3, math.pi / 180
FEATURES = [f"p{i}" for i in range(1, 9)]
TURNS = (0.0, -60 * DEG, 60 * DEG)
DEPTH = 8 * MM  #: the defocused looks' raise
EPS = (0.25 * MM, -0.15 * MM)  #: the camera's lever error in e
#: each board's true shift and turn about its first feature
BOARDS = {"p": (0.6 * MM, -0.4 * MM, 0.3 * DEG), "a": (-0.5 * MM, 0.7 * MM, -0.4 * DEG)}
#: what a first-order model leaves of a UR5-class error at the readings
SECOND_ORDER_TOL = 2e-3 * MM
#: and at goals between the features and at yaws never looked from (90 deg beyond the
#: looks' 60: the directions the looks barely see, taken from the fit's least norm)
EXTRAPOLATED_TOL = 6e-3 * MM
#: one first-order delta over two boards some 300 mm apart (each board's second-order
#: terms differ: seed 15 leaves 0.0076 mm)
TWO_BOARD_TOL = 0.01 * MM
NOISE = 2e-3 * MM  #: the readings' noise per axis (the camera's, with the robot's)
#: a corrected goal's miss with that noise: the flange's tilt is seen over the looks' 8 mm
#: of defocus, and the vacuum lies 30 mm deeper and 70 mm aside of the camera's TCF (the
#: measured worst over seeds 12, 13: 0.015-0.037 mm)
NOISY_TOL = 0.05 * MM


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> CellRobot:
    cell = load_cell_file(CELLS / "ur5_assembly.yaml")
    db = CellDatabase.create(tmp_path_factory.mktemp("k") / "ur5.db", cell.spec)
    return CellRobot(db)


def _true_robot(robot: CellRobot, rng: np.random.Generator) -> TrueRobot:
    """Errors of the cell's own size (0.14 deg offsets, 0.35 mm lengths, 0.055 deg tilts)."""
    sigma = np.array([0.14 * DEG, 0.35 * MM, 0.35 * MM, 0.35 * MM, 0.055 * DEG, 0.055 * DEG])
    z = rng.standard_normal((robot.robot.nq, len(PER_JOINT)))
    return true_robot(robot.robot, (z * sigma).ravel())


def _board(p: np.ndarray, origin: np.ndarray, board: str = "p") -> np.ndarray:
    """A database point where the board truly puts it."""
    dx, dy, t = BOARDS[board]
    q = se3.rot_z(t) @ (p - origin) + origin
    return q + np.array([dx, dy, 0.0])


def _looks(
    robot: CellRobot, true: TrueRobot, rng: np.random.Generator, noise: float, board: str = "p"
) -> tuple[list, ...]:
    """(nominal flange poses, the dots seen, the features' positions, names, joints,
    depths) of the camera over each feature of `board` at each yaw, in focus and raised."""
    T_e_v = robot.T_e_tcf("camera")
    T_e_v_true = T_e_v.copy()
    T_e_v_true[:2, 3] += EPS
    origin = robot.T_m_frame(f"{board}1")[:3, 3]
    T, v, pf, names, qs, deep = [], [], [], [], [], []
    q_seed = robot.parked
    for f in (f"{board}{i}" for i in range(1, 9)):
        T_f = robot.T_m_frame(f)
        for t in TURNS:
            for dz in (0.0, DEPTH):
                goal = se3.trans(0.0, 0.0, dz) @ tcf_on_target(
                    T_f @ se3.pose(se3.rot_z(t), (0, 0, 0))
                )
                q = robot.ik_tcf(goal, "camera", q_seed).q
                seen = se3.inv(true.fk(q) @ T_e_v_true) @ np.append(
                    _board(T_f[:3, 3], origin, board), 1.0
                )
                T.append(robot.robot.fk(q))
                v.append(seen[:2] + rng.normal(0.0, noise, 2))
                pf.append(T_f[:3, 3])
                names.append(f)
                qs.append(q)
                deep.append(dz)
    return T, v, pf, names, qs, deep


def _readings(
    robot: CellRobot, true: TrueRobot, rng: np.random.Generator, noise: float, board: str = "p"
) -> Readings:
    T, v, pf, names, qs, deep = _looks(robot, true, rng, noise, board)
    T_e_v = robot.T_e_tcf("camera")
    return Readings.of(T, v, pf, T_e_v, names, qs, depth=deep, jacobian=robot.error_jacobian)


def _misses(
    robot: CellRobot, true: TrueRobot, lm: LocalMap, tool: str, board: str = "p"
) -> np.ndarray:
    """|true TCF - true goal| [m] (x, y) of `tool` (the camera: with its true lever) at
    goals between the features and at yaws the camera never looked from, each commanded
    through the map."""
    T_e_t = robot.T_e_tcf(tool)
    T_e_true = T_e_t.copy()
    if tool == "camera":
        T_e_true[:2, 3] += EPS
    origin = robot.T_m_frame(f"{board}1")[:3, 3]
    out = []
    for i, j in ((1, 6), (2, 7), (3, 5), (4, 8)):
        a, b = robot.T_m_frame(f"{board}{i}"), robot.T_m_frame(f"{board}{j}")
        mid = (a[:3, 3] + b[:3, 3]) / 2
        for yaw in (0.0, 45 * DEG, 90 * DEG):
            goal = tcf_on_target(se3.pose(se3.rot_z(yaw), mid.tolist()))
            q0 = robot.ik_tcf(goal, tool, robot.parked).q

            def solve(T: np.ndarray, q0: np.ndarray = q0) -> np.ndarray:
                return robot.ik_tcf(T, tool, q0).q

            _, q, _ = compensate_q(
                lm, goal, T_e_t, solve, tool, q_goal=q0, jacobian=robot.error_jacobian
            )
            assert q is not None
            landed = (true.fk(q) @ T_e_true)[:3, 3]
            out.append(np.hypot(*(landed - _board(goal[:3, 3], origin, board))[:2]))
    return np.array(out)


def test_without_noise_the_camera_and_the_vacuum_land_to_second_order(robot: CellRobot) -> None:
    rng = np.random.default_rng(11)
    true = _true_robot(robot, rng)
    d = _readings(robot, true, rng, 0.0)
    lm = fit_kinematic(d, robot.error_jacobian, RIDGES[0], lever=True).map
    assert np.sqrt(np.mean(misses(lm, d, "camera") ** 2)) < SECOND_ORDER_TOL
    worst = _misses(robot, true, lm, "camera").max()
    assert worst < EXTRAPOLATED_TOL, worst / MM
    lm = fit_kinematic(d, robot.error_jacobian, RIDGES[0], lever=EPS).map
    worst = _misses(robot, true, lm, "vacuum").max()
    assert worst < EXTRAPOLATED_TOL, worst / MM


def test_with_noise_the_data_choose_the_penalty_and_the_tools_land(robot: CellRobot) -> None:
    rng = np.random.default_rng(12)
    true = _true_robot(robot, rng)
    d = _readings(robot, true, rng, NOISE)
    for lever, tool in ((True, "camera"), (EPS, "vacuum")):
        scores = ridge_scores(d, robot.error_jacobian, FEATURES, lever)
        pick = choose_ridge(scores)
        best = min(scores, key=lambda s: s.mse)
        assert pick.ridge >= best.ridge and pick.mse <= best.mse + best.se
        sel = select(d, lever=lever, jacobian=robot.error_jacobian)
        assert sel.chosen.model == "kinematic" and sel.chosen.ridge == pick.ridge
        assert 3 < sel.map.dof < robot.error_jacobian.n
        worst = _misses(robot, true, sel.map, tool).max()
        assert worst < NOISY_TOL, (tool, worst / MM)


def test_a_kinematic_map_round_trips_and_is_refused_without_the_robot(robot: CellRobot) -> None:
    rng = np.random.default_rng(13)
    true = _true_robot(robot, rng)
    lm = fit_kinematic(_readings(robot, true, rng, 0.0), robot.error_jacobian, 1e-6).map
    back = LocalMap.from_json(lm.to_json())
    assert back == lm and back.robot == robot.robot.name
    goal = tcf_on_target(robot.T_m_frame("p5"))
    with pytest.raises(Exception, match="error Jacobian"):
        compensate_q(lm, goal, robot.T_e_tcf("vacuum"), lambda T: robot.ik_tcf(T, "vacuum").q)
    with pytest.raises(Exception, match="needs its parameters"):
        LocalMap.from_json(lm.to_json() | {"kinematic": []})


def test_a_kinematic_map_is_not_used_with_another_robot(robot: CellRobot, tmp_path: Path) -> None:
    rng = np.random.default_rng(14)
    true = _true_robot(robot, rng)
    model = fit_kinematic(_readings(robot, true, rng, 0.0), robot.error_jacobian, 1e-6).map
    lm, _, why = _parse("p_region", model.to_json(), robot.error_jacobian)
    assert lm == model and why == ""
    scara = load_cell_file(CELLS / "scara_assembly.yaml")
    other = CellRobot(CellDatabase.create(tmp_path / "scara.db", scara.spec))
    for jacobian in (None, other.error_jacobian):
        lm, _, why = _parse("p_region", model.to_json(), jacobian)
        assert lm is None and "a kinematic map of robot" in why and "remap the region" in why


def test_two_boards_fitted_together_share_the_robot(robot: CellRobot) -> None:
    """The later board's map refits the first's readings with its own (`joint.fit_joint`):
    one delta, each board its shift and turn, the later one the flange's own turn; both
    put the vacuum where the true robot takes it, from looks read back as a map stores
    them."""
    rng = np.random.default_rng(15)
    true = _true_robot(robot, rng)
    jac = robot.error_jacobian
    _, v, pf, names, qs, deep = _looks(robot, true, rng, 0.0, "p")
    T_e_v = robot.T_e_tcf("camera")
    dp = Readings.of([jac.fk(q) for q in qs], v, pf, T_e_v, names, qs, depth=deep, jacobian=jac)
    da = _readings(robot, true, rng, 0.0, "a")
    p_m = {f: robot.T_m_frame(f)[:3, 3] for f in names}
    back = readings_of(looks_json(qs, v, names, deep, p_m, T_e_v, dp.z0), jac.fk, jac)
    assert np.allclose(back.r, dp.r) and np.allclose(back.K, dp.K)
    origins = (np.mean(dp.p, axis=0), np.mean(da.p, axis=0))
    first, this = fit_joint(back, da, jac, RIDGES[0], EPS, "camera", origins, False, None)
    assert first.kinematic == this.kinematic and first.flange_turn == 0.0
    for lm, board in ((first, "p"), (this, "a")):
        worst = _misses(robot, true, lm, "vacuum", board).max()
        assert worst < TWO_BOARD_TOL, (board, worst / MM)

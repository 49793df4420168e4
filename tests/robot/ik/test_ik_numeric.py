"""Numeric IK on example-robot-data's Panda: success rate, accuracy, limits, failures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from robline.cell.spec import JointSpec
from robline.errors import IKError, UnreachableError
from robline.geometry import pose_error
from robline.robot.ik import make_solver
from robline.robot.ik.numeric import NumericIK
from robline.robot.ik.scara import ScaraIK
from robline.robot.model import RobotModel, build_robot, load_example_robot

SCARA_URDF = Path(__file__).resolve().parents[3] / "cells" / "scara" / "scara.urdf"

#: FK(IK(T)) = T within these [m], [rad] (the project's contract)
POS_TOL = 1e-9
ANG_TOL = 1e-9
#: the success rate the project requires on random reachable poses
MIN_SUCCESS = 0.995
N_POSES = 1000
SEED = 11
#: the configurations of one pose from different seeds with a rest posture agree to [rad]
SELF_MOTION_TOL = 1e-8
#: how well the reported distance of an unreachable pose must match the true one [m]
DISTANCE_TOL = 0.01


def panda(flange: str) -> RobotModel:
    joints = [JointSpec(f"panda_joint{i}", None, None, 2.0, 10.0, 100.0) for i in range(1, 8)]
    return load_example_robot("panda", flange, joints=joints)


@pytest.fixture(scope="module")
def tcp() -> RobotModel:
    return panda("panda_hand_tcp")


def _success_rate(robot: RobotModel, n: int, seed: int) -> float:
    ik = NumericIK(robot, rng=np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1000)
    ok = 0
    for _ in range(n):
        T = robot.fk(robot.random_configuration(rng)).copy()
        try:
            sol = ik.solve(T)  # default seed: the middle of the joint ranges
        except UnreachableError:
            continue
        assert robot.within_limits(sol.q, tol=0.0)
        dp, da = pose_error(robot.fk(sol.q), T)
        assert dp <= POS_TOL and da <= ANG_TOL, (dp, da)
        assert sol.position_error <= POS_TOL and sol.angle_error <= ANG_TOL
        assert sol.iterations >= 1
        ok += 1
    return ok / n


def test_panda_tcp_random_reachable_poses(tcp: RobotModel) -> None:
    assert _success_rate(tcp, N_POSES, SEED) >= MIN_SUCCESS


def test_panda_link8_random_reachable_poses() -> None:
    assert _success_rate(panda("panda_link8"), N_POSES // 2, SEED + 1) >= MIN_SUCCESS


def test_fingers_are_locked(tcp: RobotModel) -> None:
    assert tcp.nq == 7
    assert all(n.startswith("panda_joint") for n in tcp.limits.names)


def test_seed_at_the_solution_returns_it_at_once(tcp: RobotModel) -> None:
    rng = np.random.default_rng(SEED + 2)
    ik = NumericIK(tcp)
    for _ in range(50):
        q = tcp.random_configuration(rng)
        sol = ik.solve(tcp.fk(q).copy(), seed=q)
        np.testing.assert_array_equal(sol.q, q)
        assert sol.iterations == 1


def test_seed_near_the_solution_stays_near(tcp: RobotModel) -> None:
    rng = np.random.default_rng(SEED + 3)
    ik = NumericIK(tcp)
    for _ in range(50):
        q = tcp.random_configuration(rng)
        seed = np.clip(q + rng.normal(0.0, 0.01, size=7), tcp.lower, tcp.upper)
        sol = ik.solve(tcp.fk(q).copy(), seed=seed)
        assert np.abs(sol.q - q).max() < 0.1


def test_same_rng_seed_same_answers(tcp: RobotModel) -> None:
    """Restarts draw from the solver's generator only: equal seeds give equal runs."""
    rng = np.random.default_rng(SEED + 4)
    Ts = [tcp.fk(tcp.random_configuration(rng)).copy() for _ in range(100)]
    a = NumericIK(tcp, rng=np.random.default_rng(3))
    b = NumericIK(tcp, rng=np.random.default_rng(3))
    restarts = 0
    for T in Ts:
        sa, sb = a.solve(T), b.solve(T)
        np.testing.assert_array_equal(sa.q, sb.q)
        assert sa.iterations == sb.iterations
        restarts += sa.iterations > 30
    assert restarts > 0  # some poses needed random restarts, so the test means something


def test_unreachable_pose_reports_how_far(tcp: RobotModel) -> None:
    """A pose 2 m from the shoulder: distance = 2 m - the arm's reach from the shoulder."""
    shoulder = tcp.frame_pose(np.zeros(7), "panda_link2")[:3, 3]
    rng = np.random.default_rng(SEED + 5)
    reach = max(
        float(np.linalg.norm(tcp.fk(tcp.random_configuration(rng))[:3, 3] - shoulder))
        for _ in range(20000)
    )
    T = np.eye(4)
    T[:3, 3] = shoulder + np.array([2.0, 0.0, 0.0])
    ik = NumericIK(tcp, rng=np.random.default_rng(SEED), max_restarts=20)
    with pytest.raises(UnreachableError) as exc:
        ik.solve(T)
    assert exc.value.distance == pytest.approx(2.0 - reach, abs=DISTANCE_TOL)
    assert f"{exc.value.distance * 1e3:.6g} mm" in str(exc.value)
    assert "°" in str(exc.value) and exc.value.angle >= 0.0


def test_non_rigid_target_is_named(tcp: RobotModel) -> None:
    T = np.eye(4)
    T[:3, :3] *= 1.1
    T[:3, 3] = (0.4, 0.0, 0.4)
    with pytest.raises(IKError, match="not a rigid transform"):
        NumericIK(tcp).solve(T)
    T[:3, :3] = np.diag([1.0, 1.0, -1.0])  # a reflection
    with pytest.raises(IKError, match="not a rigid transform"):
        NumericIK(tcp).solve(T)


def test_branch_requests_are_refused(tcp: RobotModel) -> None:
    from robline.robot.ik import Configuration

    T = tcp.fk((tcp.lower + tcp.upper) / 2).copy()
    with pytest.raises(IKError, match="cannot select a branch"):
        NumericIK(tcp).solve(T, configuration=Configuration(elbow="up"))
    NumericIK(tcp).solve(T, configuration=Configuration())  # "any" is fine


def test_parameters_are_checked(tcp: RobotModel) -> None:
    with pytest.raises(ValueError):
        NumericIK(tcp, max_iterations=0)
    with pytest.raises(ValueError):
        NumericIK(tcp, max_restarts=-1)


def test_make_solver_choices(tcp: RobotModel) -> None:
    assert isinstance(make_solver(tcp), NumericIK)
    assert isinstance(make_solver(build_robot(SCARA_URDF, "tool0")), ScaraIK)
    assert isinstance(make_solver(build_robot(SCARA_URDF, "tool0"), "numeric"), NumericIK)


def test_numeric_solver_also_solves_the_scara() -> None:
    scara = build_robot(SCARA_URDF, "tool0")
    ik = NumericIK(scara, rng=np.random.default_rng(SEED))
    rng = np.random.default_rng(SEED + 6)
    for _ in range(100):
        T = scara.fk(scara.random_configuration(rng)).copy()
        sol = ik.solve(T)
        dp, da = pose_error(scara.fk(sol.q), T)
        assert dp <= POS_TOL and da <= ANG_TOL
        assert scara.within_limits(sol.q, tol=0.0)
    assert math.isfinite(ik.solve(scara.fk(np.zeros(4)).copy()).q.sum())


def test_every_solve_is_deterministic_for_its_inputs(tcp: RobotModel) -> None:
    """A solve's restarts do not depend on the solves before it (check and run agree)."""
    rng = np.random.default_rng(SEED + 4)
    Ts = [tcp.fk(tcp.random_configuration(rng)).copy() for _ in range(100)]
    ik = NumericIK(tcp)
    first = [ik.solve(T) for T in Ts]
    hard = [i for i, s in enumerate(first) if s.iterations > 30]  # needed random restarts
    assert hard
    for i in reversed(hard):  # the same poses again, after other solves, in another order
        again = ik.solve(Ts[i])
        np.testing.assert_array_equal(again.q, first[i].q)
        assert again.iterations == first[i].iterations
    fresh = NumericIK(tcp)  # and a solver that solved nothing before
    for i in hard:
        np.testing.assert_array_equal(fresh.solve(Ts[i]).q, first[i].q)


def test_unreachable_report_is_deterministic_too(tcp: RobotModel) -> None:
    T = np.eye(4)
    T[:3, 3] = (2.0, 0.0, 0.5)
    ik = NumericIK(tcp, max_restarts=3)
    messages = []
    for _ in range(2):
        with pytest.raises(UnreachableError) as exc:
            ik.solve(T)
        messages.append((str(exc.value), exc.value.distance))
        ik.solve(tcp.fk(np.zeros(7)).copy())  # another solve in between
    assert messages[0] == messages[1]


def test_the_rng_is_drawn_once_at_construction(tcp: RobotModel) -> None:
    rng = np.random.default_rng(7)
    ik = NumericIK(tcp, rng=rng, max_restarts=2)
    state = rng.bit_generator.state
    T = np.eye(4)
    T[:3, 3] = (2.0, 0.0, 0.5)
    with pytest.raises(UnreachableError):  # every restart drawn, and the distance starts
        ik.solve(T)
    assert rng.bit_generator.state == state  # solves never touch the caller's generator
    other = NumericIK(tcp, rng=np.random.default_rng(8))
    assert other.seed != ik.seed


def test_malformed_input_is_an_ik_error_and_a_value_error(tcp: RobotModel) -> None:
    from robline.errors import IKInputError, RoblineError

    assert issubclass(IKInputError, IKError) and issubclass(IKInputError, ValueError)
    with pytest.raises(IKInputError, match="4x4"):
        NumericIK(tcp).solve(np.eye(3))
    with pytest.raises(IKInputError, match="max_iterations"):
        NumericIK(tcp, max_iterations=0)
    with pytest.raises(RoblineError, match="unknown IK solver kind"):
        make_solver(tcp, "magic")
    with pytest.raises(IKInputError, match=r"\(N, 4, 4\)"):  # not N silent failures
        NumericIK(tcp).solve_batch(np.zeros((2, 3, 3)))


def test_a_rest_posture_makes_the_self_motion_a_function_of_the_pose() -> None:
    """Seven joints, six constraints: without a rest posture the configuration the descent
    ends on depends on the seed; with one, every seed near the arm's posture gives the same
    configuration (the nearest to rest in all joints but the last), within the limits."""
    robot = panda("panda_link8")
    rest = np.radians([0.0, -30.0, 0.0, -120.0, 0.0, 90.0, 45.0])
    free, held = NumericIK(robot), NumericIK(robot, rest=rest)
    rng = np.random.default_rng(SEED)
    for _ in range(5):
        goal = robot.fk(rest + rng.normal(0.0, 0.2, 7))
        seeds = [rest + rng.normal(0.0, 0.3, 7) for _ in range(4)]
        qs = np.array([held.solve(goal, s).q for s in seeds])
        assert np.ptp(qs, axis=0).max() < SELF_MOTION_TOL
        for q in qs:
            pos, ang = pose_error(robot.fk(q), goal)
            assert pos < POS_TOL and ang < ANG_TOL and robot.within_limits(q)
        # the nearest to rest along the self-motion: a step along it does not get nearer
        q = qs[0]
        others = np.array([free.solve(goal, s).q for s in seeds])
        assert np.ptp(others, axis=0).max() > 100 * SELF_MOTION_TOL  # the seed decides
        w = np.r_[np.ones(6), 0.0]
        assert all(
            np.sum(w * (q - rest) ** 2) <= np.sum(w * (o - rest) ** 2) + 1e-12 for o in others
        )

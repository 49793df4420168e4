"""Joint moves: limits at every sample, exact goal, synchronised minimum duration, scaling."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import ruckig

from robline.errors import TrajectoryError
from robline.trajectory import check_limits, plan_joint_move
from robline.trajectory import joint as joint_mod
from robline.trajectory import profile as prof_mod
from robline.trajectory.profile import sample_times, sample_with_at_time, time_rest_to_rest
from robline.trajectory.types import SAMPLE_DT

#: the last sample must equal the goal within this [rad|m]
GOAL_TOL = 1e-8
#: durations compared relative to this
DURATION_RTOL = 1e-9
#: a move at scale s replays the full-speed move at s within this [rad|m]
REPLAY_TOL = 1e-9
#: vectorised sampling against Ruckig's at_time [rad|m, /s, /s²]
AT_TIME_TOL = 1e-12
SCALES = (1.0, 0.6, 0.25)
PAIRS = 8
SEED = 11


@pytest.fixture(params=["scara", "ur5"])
def arm(request):
    return request.getfixturevalue(request.param)


def _pairs(arm, n=PAIRS, seed=SEED):
    rng = np.random.default_rng(seed)
    return [
        (arm.robot.random_configuration(rng), arm.robot.random_configuration(rng)) for _ in range(n)
    ]


def test_random_moves_within_limits_and_exact_goal(arm) -> None:
    for q0, q1 in _pairs(arm):
        for scale in SCALES:
            tr = plan_joint_move(q0, q1, arm.limits, scale=scale)
            assert check_limits(tr, arm.limits, scale) == []
            assert np.max(np.abs(tr.q[-1] - q1)) <= GOAL_TOL
            assert np.array_equal(tr.q[0], q0)
            assert tr.kind == "joint"
            assert np.all(tr.qd[[0, -1]] == 0.0) and np.all(tr.qdd[[0, -1]] == 0.0)
            gaps = np.diff(tr.t)
            assert np.allclose(gaps[:-1], SAMPLE_DT, rtol=0, atol=1e-12)
            assert 0.5 * SAMPLE_DT - 1e-12 <= gaps[-1] < 1.5 * SAMPLE_DT
            # stored velocities and accelerations are Ruckig's: within the limits too
            vel, acc = arm.limits.velocity * scale, arm.limits.acceleration * scale**2
            assert np.all(np.abs(tr.qd) <= vel * (1 + 1e-9))
            assert np.all(np.abs(tr.qdd) <= acc * (1 + 1e-9))


def test_final_time_is_ruckig_duration(ur5) -> None:
    q0, q1 = _pairs(ur5, 1)[0]
    tr = plan_joint_move(q0, q1, ur5.limits, dt=0.007)
    p = time_rest_to_rest(q0, q1, ur5.limits.velocity, ur5.limits.acceleration, ur5.limits.jerk)
    assert tr.duration == p.duration


def test_duration_is_synchronised_minimum(arm) -> None:
    """The move takes as long as its slowest joint would alone, and no longer."""
    for q0, q1 in _pairs(arm, 4, seed=3):
        tr = plan_joint_move(q0, q1, arm.limits)
        alone = []
        for j in range(len(q0)):
            qj = q0.copy()
            qj[j] = q1[j]
            alone.append(plan_joint_move(q0, qj, arm.limits).duration)
        assert tr.duration == pytest.approx(max(alone), rel=DURATION_RTOL)


def test_scale_replays_the_full_speed_move(ur5) -> None:
    """Limits × (s, s², s³): the same path, duration / s, q_s(t) = q_1(s t)."""
    q0, q1 = _pairs(ur5, 1, seed=5)[0]
    s = 0.5
    slow = plan_joint_move(q0, q1, ur5.limits, scale=s, dt=0.004)
    fast = plan_joint_move(q0, q1, ur5.limits, scale=1.0, dt=0.002)
    assert slow.duration == pytest.approx(fast.duration / s, rel=DURATION_RTOL)
    n = min(len(slow), len(fast)) - 1  # same sample instants up to the last interval
    assert np.allclose(slow.t[:n] * s, fast.t[:n], rtol=0, atol=1e-12)
    assert np.max(np.abs(slow.q[:n] - fast.q[:n])) <= REPLAY_TOL
    assert np.max(np.abs(slow.qd[:n] - fast.qd[:n] * s)) <= REPLAY_TOL


@pytest.mark.parametrize("name", ["scara", "ur5"])
def test_vectorised_sampling_equals_at_time(request, name) -> None:
    arm = request.getfixturevalue(name)
    q0, q1 = _pairs(arm, 1, seed=8)[0]
    lim = arm.limits
    cases = [
        (q0, q1, lim.velocity, lim.acceleration, lim.jerk),  # 4 / 6 DoFs
        (np.zeros(1), np.array([0.03]), np.array([0.05]), np.array([1.0]), np.array([18.0])),
    ]  # a line's 1-DoF path profile
    for case in cases:
        p = time_rest_to_rest(*case)
        t = sample_times(p.duration, 0.003)
        traj = prof_mod._objects(len(case[0]))[2]  # still holds this calculation
        for mine, ref in zip(p.sample(t), sample_with_at_time(traj, t)):
            assert np.max(np.abs(mine - ref)) <= AT_TIME_TOL


def test_plans_do_not_share_arrays(ur5) -> None:
    (a0, a1), (b0, b1) = _pairs(ur5, 2, seed=9)
    first = plan_joint_move(a0, a1, ur5.limits)
    kept = {
        f.name: getattr(first, f.name).copy()
        for f in dataclasses.fields(first)
        if isinstance(getattr(first, f.name), np.ndarray)
    }
    second = plan_joint_move(b0, b1, ur5.limits)
    for name, value in kept.items():
        assert np.array_equal(getattr(first, name), value)
        for other in (second.t, second.q, second.qd, second.qdd):
            assert not np.shares_memory(getattr(first, name), other)


def test_a_move_asked_again_is_the_same_move_in_new_arrays(ur5) -> None:
    (a0, a1), (b0, b1) = _pairs(ur5, 2, seed=13)
    first = plan_joint_move(a0, a1, ur5.limits, 0.5)
    first.q[1] += 1.0  # a caller's own edit does not reach the kept move
    again = plan_joint_move(a0, a1, ur5.limits, 0.5)
    fresh = joint_mod._memo().clear() or plan_joint_move(a0, a1, ur5.limits, 0.5)
    for name in ("t", "q", "qd", "qdd"):
        assert np.array_equal(getattr(again, name), getattr(fresh, name))
        assert not np.shares_memory(getattr(again, name), getattr(fresh, name))
    assert plan_joint_move(a0, a1, ur5.limits, 0.6).duration == pytest.approx(
        fresh.duration * 0.5 / 0.6, rel=DURATION_RTOL
    )  # another speed is another move
    for k in range(joint_mod.MOVES_KEPT + 5):  # the memo stays bounded
        plan_joint_move(b0, b1 + 1e-4 * k / joint_mod.MOVES_KEPT, ur5.limits)
    assert len(joint_mod._memo()) == joint_mod.MOVES_KEPT


def test_never_asks_ruckig_for_waypoints(ur5) -> None:
    q0, q1 = _pairs(ur5, 1)[0]
    plan_joint_move(q0, q1, ur5.limits)
    _, inp, _ = prof_mod._objects(6)
    assert list(inp.intermediate_positions) == []


def test_zero_length_move_is_one_sample(scara) -> None:
    q = np.array([0.1, 0.2, -0.05, 0.3])
    tr = plan_joint_move(q, q, scara.limits)
    assert len(tr) == 1 and tr.duration == 0.0 and np.array_equal(tr.goal, q)


@pytest.mark.parametrize(
    "scale, dt, match",
    [
        (0.0, SAMPLE_DT, "scale"),
        (1.5, SAMPLE_DT, "scale"),
        (float("nan"), SAMPLE_DT, "scale"),
        (1.0, 0.0, "dt"),
        (1.0, -0.004, "dt"),
    ],
)
def test_bad_scale_or_dt(scara, scale, dt, match) -> None:
    with pytest.raises(TrajectoryError, match=match):
        plan_joint_move(np.zeros(4), np.full(4, -0.05), scara.limits, scale=scale, dt=dt)


def test_bad_joint_values_name_the_problem(scara) -> None:
    with pytest.raises(TrajectoryError, match=r"joint 'elbow' is at 160 deg, outside"):
        plan_joint_move(np.zeros(4), np.radians([0, 160, 0, 0]) * [1, 1, 0, 1], scara.limits)
    with pytest.raises(TrajectoryError, match=r"joint 'quill' is at 50 mm"):
        plan_joint_move(np.array([0, 0, 0.05, 0]), np.zeros(4), scara.limits)
    with pytest.raises(TrajectoryError, match="has 3 joint values; the robot has 4"):
        plan_joint_move(np.zeros(3), np.zeros(4), scara.limits)
    with pytest.raises(TrajectoryError, match="not finite"):
        plan_joint_move(np.array([0, np.nan, 0, 0]), np.zeros(4), scara.limits)


def test_bad_rate_limit_is_named(scara) -> None:
    lim = dataclasses.replace(scara.limits, jerk=np.array([1.0, 0.0, 1.0, 1.0]))
    with pytest.raises(TrajectoryError, match=r"joint 'elbow' has jerk limit 0.0") as err:
        plan_joint_move(np.zeros(4), np.full(4, -0.05), lim)
    assert err.value.joint == "elbow"


def test_ruckig_errors_become_trajectory_errors(monkeypatch) -> None:
    class FailingRuckig:
        def calculate(self, inp, traj):
            return ruckig.Result.ErrorExecutionTimeCalculation

    real = prof_mod._objects

    def fake(dofs):
        _, inp, traj = real(dofs)
        return FailingRuckig(), inp, traj

    monkeypatch.setattr(prof_mod, "_objects", fake)
    with pytest.raises(TrajectoryError, match="ErrorExecutionTimeCalculation") as err:
        time_rest_to_rest(np.zeros(2), np.ones(2), np.ones(2), np.ones(2), np.ones(2))
    assert err.value.result == "ErrorExecutionTimeCalculation"


def test_ruckig_exception_becomes_trajectory_error() -> None:
    with pytest.raises(TrajectoryError, match="Ruckig refused the motion") as err:
        time_rest_to_rest(np.zeros(2), np.ones(2), np.array([-1.0, 1.0]), np.ones(2), np.ones(2))
    assert err.value.result == "RuckigError"


def test_ruckig_knife_edge_is_retried() -> None:
    """Ruckig 0.19 fails on 5 mm at v = 0.05, a = 1, j = 20 (a²/j = v, distance 2v·a/j);
    it is asked again with the limits lowered by 1e-9 of themselves."""
    p = time_rest_to_rest(
        np.zeros(1),
        np.array([0.005000000000000004]),
        np.array([0.05]),
        np.array([1.0]),
        np.array([20.0]),
    )
    assert p.duration == pytest.approx(0.2, rel=1e-8)
    assert np.max(np.abs(p.j)) <= 20.0

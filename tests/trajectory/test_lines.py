"""Many lines at once (robline.trajectory.lines): each line the batch finishes is, bit for
bit, the line `plan_line` plans alone, in arrays of its own."""

from __future__ import annotations

import numpy as np
import pytest

from robline.geometry import se3
from robline.trajectory.line import LineRequest, plan_line
from robline.trajectory.lines import plan_line_moves

LINES = 40  #: random lines per arm
SEED = 21


def _requests(arm, rng: np.random.Generator) -> list[LineRequest]:  # type: ignore[no-untyped-def]
    lo, hi = arm.limits.lower, arm.limits.upper
    out = []
    for _ in range(LINES):
        q0 = lo + (hi - lo) * rng.uniform(0.3, 0.7, len(lo))
        T0 = arm.robot.fk(q0) @ arm.T_e_tcf
        d = rng.normal(size=3)
        d *= rng.uniform(0.005, 0.06) / np.linalg.norm(d)  # 5 to 60 mm [m]
        turn = se3.rot_z(rng.uniform(-0.3, 0.3)) if rng.random() < 0.3 else np.eye(3)
        T1 = se3.pose(T0[:3, :3] @ turn, T0[:3, 3] + d)
        speed = float(rng.choice([0.02, 0.1, 0.5, 2.0]))  # [m/s]: the fastest exceed limits
        out.append(LineRequest(T0, T1, arm.T_e_tcf, q0, arm.limits, speed))
    return out


@pytest.mark.parametrize("name", ["scara", "ur5"])
def test_a_batched_line_is_the_line_planned_alone_bit_for_bit(request, name: str) -> None:  # type: ignore[no-untyped-def]
    arm = request.getfixturevalue(name)
    requests = _requests(arm, np.random.default_rng(SEED))
    batched = plan_line_moves(arm.solver, requests)
    finished = 0
    for r, got in zip(requests, batched):
        if got is None:
            continue
        alone = plan_line(arm.solver, r)
        for field in ("t", "q", "qd", "qdd"):
            np.testing.assert_array_equal(getattr(got, field), getattr(alone, field))
        finished += 1
    assert finished >= LINES // 3  # most are batched
    assert finished < LINES  # and some are left to be planned alone
    arrays = [a for got in batched if got is not None for a in (got.t, got.q, got.qd, got.qdd)]
    assert not any(
        np.shares_memory(a, b) for i, a in enumerate(arrays) for b in arrays[i + 1 :]
    )  # no two lines share memory

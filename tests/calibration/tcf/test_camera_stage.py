"""The camera_tcf stage in the virtual cell, against the truth (tests/helpers/stages.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.stages import Rig, scara_spec

from robline.calibration.base import apply_correction
from robline.calibration.registry import get_stage
from robline.calibration.tcf.camera_stage import plan_camera
from robline.errors import CalibrationError

#: a short run for CI: 3 repeats + 8 extras (the benchmark runs the defaults)
QUICK = {"repeats": 3, "extra": 8}
#: the calibration's own accuracy (robot errors off) from 20 configurations [m], [rad]
XY_TOL = 0.01e-3
THETA_TOL = math.radians(0.06)
NOISE_FREE_XY = 1e-6
NOISE_FREE_THETA = math.radians(0.001)


def theta_of(T: np.ndarray) -> float:
    return math.atan2(T[1, 0], T[0, 0])


def errors(rig: Rig, correction) -> tuple[float, float]:
    T_new, T_true = correction.changes["camera"], rig.true_T_e_tcf("camera")
    return (
        float(np.hypot(*(T_new[:2, 3] - T_true[:2, 3]))),
        abs(math.remainder(theta_of(T_new) - theta_of(T_true), 2 * math.pi)),
    )


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_camera_tcf_recovers_the_true_tcf_without_robot_errors(tmp_path, seed) -> None:
    rig = Rig(tmp_path, scara_spec(robot_errors=False), seed)
    c = get_stage("camera_tcf").run(QUICK, rig.context())
    dxy, dth = errors(rig, c)
    assert dxy < XY_TOL and dth < THETA_TOL, (dxy * 1e3, math.degrees(dth))
    assert c.result.lsq.n == 1 + 3 * 3 + 8 and len(c.result.readings) == 18
    assert len(c.result.closed_form.samples) == 3
    before = rig.db.head()
    rev = apply_correction(rig.db, c)
    assert rev == before + 1 and np.allclose(
        rig.db.resolve("flange", "camera"), c.changes["camera"]
    )
    entry = rig.db.history()[-1]
    assert entry.source == "calibration" and entry.data["stage"] == "camera_tcf"
    assert entry.changes[0].old is not None


def test_camera_tcf_is_exact_without_noise(tmp_path) -> None:
    spec = scara_spec(robot_errors=False, robot={"repeatability": 1e-9}, camera={"noise_sigma": 0})
    rig = Rig(tmp_path, spec, 4)
    c = get_stage("camera_tcf").run(
        {"repeats": 1, "extra": 0, "max_std": "unchecked"}, rig.context()
    )
    dxy, dth = errors(rig, c)
    assert dxy < NOISE_FREE_XY and dth < NOISE_FREE_THETA, (dxy * 1e6, math.degrees(dth) * 3600)


def test_a_second_run_centres_the_dot(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 0)
    stage = get_stage("camera_tcf")
    first = stage.run(QUICK, rig.context())
    apply_correction(rig.db, first)
    second = stage.run(QUICK, rig.context())
    v0 = [np.hypot(*c.result.readings[0].v) for c in (first, second)]
    assert v0[1] < 0.1e-3 < v0[0], [v * 1e3 for v in v0]  # mm off the image centre


def test_a_failed_gate_changes_nothing_and_says_by_how_much(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 0)
    head = rig.db.head()
    with pytest.raises(
        CalibrationError, match=r"gate max_std\.xy \(x\) 0\.\d+ mm > 0\.0001 mm \(by "
    ):
        get_stage("camera_tcf").run({**QUICK, "max_std": {"xy": 0.0001}}, rig.context())
    assert rig.db.head() == head


@pytest.mark.parametrize(
    "options, phrase",
    [
        ({"angle": 2}, "too small"),
        ({"move": 0.2}, "must lie in"),
        ({"move": 14}, "out of the view"),
        ({"tool": "vacuum"}, "not a camera"),
        ({"dot": "p_ref"}, "not a feature"),
        ({"repeat": 3}, "did you mean 'repeats'"),
        ({"speed": "300%"}, "percent"),
        ({"max_std": {"xy": "1 deg"}}, "angle"),
    ],
)
def test_bad_or_degenerate_set_ups_are_refused_before_motion(tmp_path, options, phrase) -> None:
    rig = Rig(tmp_path, scara_spec(), 0)
    with pytest.raises(CalibrationError, match=phrase):
        get_stage("camera_tcf").run(options, rig.context())
    assert rig.cell.log == [] and rig.db.head() == 1


def test_the_plan_keeps_the_dot_in_view_and_the_flange_turns_about_its_z(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 0)
    setup = plan_camera({}, rig.context(controller=False))
    hx = 149.5 * 0.05e-3 - setup.margin
    assert all(abs(c.predicted_v[0]) <= hx + 1e-9 for c in setup.configs)
    roles = [c.role for c in setup.configs]
    assert roles.count("1") == roles.count("3") == 10 and roles.count("extra") == 45
    c1, c3 = (next(c for c in setup.configs if c.role == r) for r in "13")
    R1, R3 = (rig.robot.robot.fk(c.q)[:3, :3] for c in (c1, c3))
    assert np.allclose(R1[:, 2], R3[:, 2], atol=1e-9)
    assert math.degrees(math.acos(np.clip(R1[:, 0] @ R3[:, 0], -1, 1))) == pytest.approx(120.0)


def test_every_move_is_collision_checked_before_the_first_motion(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 0)
    seen: list[str] = []

    def record(Q: np.ndarray, label: str) -> None:
        assert Q.ndim == 2 and Q.shape[1] == 4
        seen.append(label)

    context = rig.context(controller=False)
    context.check_path = record
    get_stage("camera_tcf").check(QUICK, context)
    assert seen[0] == "the move to the approach above the dot"
    assert seen[-1] == "the move to the retract above the dot" and len(seen) == 1 + 18 + 1

    def collide(Q: np.ndarray, label: str) -> None:
        if "configuration 3" in label:
            raise CalibrationError(f"{label}: collision at sample 5: camera with cal_plate")

    context = rig.context()
    context.check_path = collide
    with pytest.raises(CalibrationError, match="configuration 3: collision"):
        get_stage("camera_tcf").run(QUICK, context)
    assert rig.db.head() == 1 and rig.cell.log == []  # refused before the first motion

"""The placement prediction: the noise model and the circle probability against known
answers, and the shipped SCARA job predicted before anything moves (`robline check`)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers.stages import cell_spec

from robline.cell.db import CellDatabase
from robline.cli import main
from robline.job.runner import Job, start_joints
from robline.predict.noise import NOISE_ARM, Repeatability, plane_covariance
from robline.predict.placements import predict_placements
from robline.predict.yields import within_circle
from robline.task import parse_task

MC_DRAWS = 400_000  #: samples of the Monte Carlo check of the circle probability
MC_SIGMAS = 4.0  #: ... which must agree within this many of its standard errors


def test_a_point_below_the_flange_doubles_the_variance_at_the_noise_arm() -> None:
    noise = Repeatability.stated(0.03e-3)
    assert noise.sigma_p == pytest.approx(1e-5) and noise.sigma_r == pytest.approx(1e-5 / NOISE_ARM)
    C = plane_covariance(noise, np.array([0.0, 0.0, -NOISE_ARM]))
    np.testing.assert_allclose(C, 2e-10 * np.eye(2), rtol=1e-12)
    C = plane_covariance(noise, np.array([0.3, 0.0, 0.0]))  # along x: only y feels a yaw
    np.testing.assert_allclose(C, np.diag([1e-10, 2e-10]), rtol=1e-12)


def test_the_circle_probability() -> None:
    s = 0.01
    for t in (0.005, 0.01, 0.03):  # isotropic: Rayleigh
        assert within_circle(s * s * np.eye(2), t) == pytest.approx(
            1 - math.exp(-t * t / (2 * s * s))
        )
    C = np.array([[4.0, 1.5], [1.5, 1.0]]) * 1e-4
    rng = np.random.default_rng(7)
    e = rng.multivariate_normal(np.zeros(2), C, size=MC_DRAWS)
    for t in (0.01, 0.02, 0.04):
        p = float(np.mean(np.hypot(e[:, 0], e[:, 1]) <= t))
        assert abs(within_circle(C, t) - p) < MC_SIGMAS * math.sqrt(p * (1 - p) / MC_DRAWS)
    assert within_circle(np.diag([0.0, 1e-4]), 0.01) == pytest.approx(math.erf(1 / math.sqrt(2)))


@pytest.fixture(scope="module")
def predicted(tmp_path_factory):
    out = {}
    for task in ("assembly", "assembly_uncalibrated"):
        script = parse_task(f"tasks/{task}.yaml")
        db = CellDatabase.create(
            tmp_path_factory.mktemp(task) / "c.db", cell_spec("scara_assembly").spec
        )
        job = Job(script, db)
        q0 = start_joints(job)
        out[task] = predict_placements(job, job.plan(q0), q0)
        db.close()
    return out


def test_the_calibrated_job_is_predicted_from_its_plan(predicted) -> None:
    ps = predicted["assembly"]
    assert [p.part for p in ps] == ["chip1", "chip2", "cylinder3", "block4", "block5", "block6"]
    for p in ps:
        assert [t.name for t in p.terms] == ["pick", "place", "location", "map"]
        # the cup's own arrivals dominate: the repeatability's 0.025 mm band at the part
        assert 0.010e-3 < p.sigma_x < 0.020e-3 and 0.010e-3 < p.sigma_y < 0.020e-3
        assert p.r95 == pytest.approx(
            2.45 * math.hypot(p.sigma_x, p.sigma_y) / math.sqrt(2), rel=0.05
        )
        assert p.p_within is not None and not p.why
    by = {p.part: p.p_within for p in ps}
    assert min(by, key=lambda k: by[k]) == "cylinder3"  # the tightest hole, +-0.0381 mm
    assert 0.9 < by["cylinder3"] < 0.999 and by["chip1"] > 0.9999


def test_an_unmeasured_part_is_not_predicted_where_its_turn_matters(predicted) -> None:
    ps = {p.part: p for p in predicted["assembly_uncalibrated"]}
    assert "not measured" in ps["chip1"].why and ps["chip1"].p_within is None
    cyl = ps["cylinder3"]  # a round part: no angle tolerance, its position from the accuracy
    assert cyl.p_within is not None and cyl.p_within < 0.01
    assert {t.name for t in cyl.terms} >= {"part unmeasured", "hole unmapped"}


def test_check_prints_the_prediction_and_gates_on_min_yield(capsys) -> None:
    assert main(["check", "tasks/assembly.yaml"]) == 0
    out = capsys.readouterr().out
    assert "predicted placements" in out and "cylinder3" in out and "no-go" in out
    assert main(["check", "tasks/assembly.yaml", "--min-yield", "90%"]) == 0
    assert "go: the worst part" in capsys.readouterr().out
    assert main(["check", "tasks/assembly.yaml", "--min-yield", "0.999"]) == 2
    assert "below --min-yield 99.90 %: cylinder3" in capsys.readouterr().err
    assert main(["check", "tasks/assembly.yaml", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [p["part"] for p in data["predictions"]][2] == "cylinder3"
    assert set(data["predictions"][0]["terms"]) == {"pick", "place", "location", "map"}
    assert main(["check", "tasks/assembly.yaml", "--min-yield", "120%"]) == 2
    assert "--min-yield is a yield" in capsys.readouterr().err

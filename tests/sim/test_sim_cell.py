"""The virtual cell as a controller: execution, stop, noise, and exact pick and place when ideal."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
from helpers.sim import CELL_FILES, PARTS, Nominal, linear, sim_of, spec_of

from robline.cell.db import CellDatabase
from robline.cell.export import export_cell
from robline.errors import ControllerError
from robline.geometry import MM, inv, pose_error, trans
from robline.sim import VirtualCell, placement_report
from robline.sim.score import flange_now
from robline.sim.truth import Truth

#: nominal IK reproduces a pose within 1e-9 m / rad; two solves (pick, place) stack [m | rad]
IK_TOL = 2e-9
#: sample size and relative tolerance of the repeatability check (std of a std: 1/sqrt(2n) = 1.6 %)
NOISE_SAMPLES = 2000
NOISE_STD_REL_TOL = 0.08


@pytest.fixture
def ideal() -> tuple[VirtualCell, Nominal]:
    spec, sim = spec_of("scara"), sim_of("scara")
    return VirtualCell(spec, sim, truth=Truth.ideal(spec, sim)), Nominal(spec)


def test_starts_at_the_cells_home_or_the_middle_of_the_limits_or_at_q0() -> None:
    spec, sim = spec_of("scara"), sim_of("scara")
    cell = VirtualCell(spec, sim, seed=1)
    assert cell.joints() == pytest.approx([0.0, np.pi / 2, 0.0, 0.0])  # robot.home
    unparked = dataclasses.replace(spec, robot=dataclasses.replace(spec.robot, home={}))
    assert VirtualCell(unparked, sim, seed=1).joints() == pytest.approx([0.0, 0.0, -0.1, 0.0])
    q0 = np.array([0.2, 0.4, -0.05, 0.0])
    assert np.array_equal(VirtualCell(spec, sim, seed=1, q0=q0).joints(), q0)
    with pytest.raises(ControllerError, match="limits of joint 'quill'"):
        VirtualCell(spec, sim, seed=1, q0=np.array([0.0, 0.0, 0.1, 0.0]))


def test_execute_checks_its_start_and_the_limits_and_logs_and_times() -> None:
    cell = VirtualCell(spec_of("scara"), sim_of("scara"), seed=1)
    q0 = cell.joints()
    q1 = q0 + np.array([0.3, -0.2, -0.02, 0.5])
    with pytest.raises(ControllerError, match=r"starts .* away"):
        cell.execute(linear(q0 + 1e-6, q1))
    with pytest.raises(ControllerError, match="limits of joint 'shoulder'"):
        cell.execute(linear(q0, q0 + np.array([3.0, 0, 0, 0])))
    result = cell.execute(linear(q0, q1, duration=1.5))
    assert np.array_equal(result.q, q1) and np.array_equal(cell.joints(), q1)
    assert result.duration == 1.5 and cell.clock == 1.5 and not result.stopped
    cell.wait(0.25)
    assert cell.clock == 1.75
    assert len(cell.log) == 1 and cell.log[0].samples == 51 and cell.log[0].t0 == 0.0


def test_stop_ends_the_motion_at_the_current_sample() -> None:
    cell = VirtualCell(spec_of("scara"), sim_of("scara"), seed=1)
    q0 = cell.joints()
    traj = linear(q0, q0 + np.array([0.5, 0.5, -0.05, 0.5]), duration=2.0)

    def hook(t: float, q: np.ndarray) -> None:
        if t >= 0.4:
            cell.stop()

    cell.on_sample = hook
    result = cell.execute(traj)
    assert result.stopped and result.events
    assert np.array_equal(result.q, traj.q[10]) and result.duration == pytest.approx(0.4)
    assert cell.log[-1].samples == 11 and cell.log[-1].stopped
    again = cell.execute(linear(cell.joints(), q0))  # stopped: nothing moves
    assert again.stopped and again.duration == 0.0 and np.array_equal(cell.joints(), traj.q[10])
    cell.on_sample = None
    cell.resume()
    assert not cell.execute(linear(cell.joints(), q0)).stopped
    assert np.array_equal(cell.joints(), q0)


def test_repeatability_noise_has_the_stated_std() -> None:
    spec = spec_of("scara")
    cell = VirtualCell(spec, sim_of("scara"), seed=4)
    truth = cell.truth
    sigma_p, sigma_r = truth.noise
    assert sigma_p == pytest.approx(spec.robot.repeatability / 3)
    qa, qb = cell.joints(), cell.joints() + np.array([0.1, 0.1, -0.01, 0.1])
    exact = truth.robot.fk(qb)
    dp, dr = [], []
    for _ in range(NOISE_SAMPLES):
        cell.execute(linear(cell.joints(), qb, n=2))
        T = flange_now(cell)
        dp.append(T[:3, 3] - exact[:3, 3])
        R = exact[:3, :3].T @ T[:3, :3]
        dr.append(exact[:3, :3] @ np.array([R[2, 1], R[0, 2], R[1, 0]]))  # small angles, base axes
        cell.execute(linear(qb, qa, n=2))
    dp, dr = np.array(dp), np.array(dr)
    assert dp.std(axis=0) == pytest.approx([sigma_p] * 3, rel=NOISE_STD_REL_TOL)
    assert dr.std(axis=0) == pytest.approx([sigma_r] * 3, rel=NOISE_STD_REL_TOL)
    assert np.abs(dp.mean(axis=0)).max() <= 4 * sigma_p / np.sqrt(NOISE_SAMPLES)
    # a hold does not move the robot and draws no noise
    before = flange_now(cell)
    cell.execute(linear(qa, qa, n=5))
    assert np.array_equal(flange_now(cell), before)


def test_the_same_seed_replays_the_same_run() -> None:
    spec, sim = spec_of("ur5"), sim_of("ur5")
    runs = []
    for seed in (3, 3, 4):
        cell = VirtualCell(spec, sim, seed=seed)
        q = cell.joints()
        for k in range(5):
            cell.execute(linear(cell.joints(), q + 0.05 * (k + 1)))
        runs.append(flange_now(cell))
    assert np.array_equal(runs[0], runs[1]) and not np.array_equal(runs[0], runs[2])


def test_the_section_seed_is_used_when_none_is_given() -> None:
    spec, sim = spec_of("scara"), {**sim_of("scara"), "seed": 17}
    a, b = VirtualCell(spec, sim), VirtualCell(spec, sim, seed=17)
    assert np.array_equal(a.truth.robot.offsets, b.truth.robot.offsets)


def test_ideal_cell_picks_with_the_nominal_grip_and_places_every_part_exactly(ideal) -> None:
    cell, nom = ideal
    for part, hole in PARTS.items():
        nom.move(cell, nom.T_m_tcf_on(f"{part}_grip", z_offset=20 * MM))
        nom.move(cell, nom.T_m_tcf_on(f"{part}_grip"))
        event = cell.set_vacuum("vacuum", True)
        assert event.part == part and event.message == ""
        T_tcf_part = cell.true_state.parts[part].T_tcf_part
        expected = (
            inv(nom.poses[f"{part}_grip"] @ np.diag([1.0, -1.0, -1.0, 1.0])) @ nom.poses[part]
        )
        dp, da = pose_error(T_tcf_part, expected)
        assert dp <= IK_TOL and da <= IK_TOL
        nom.move(cell, nom.T_m_tcf_on(f"{part}_grip", z_offset=20 * MM))
        nom.move(cell, nom.place_pose(part, hole) @ trans(0, 0, -20 * MM))
        nom.move(cell, nom.place_pose(part, hole))
        event = cell.set_vacuum("vacuum", False)
        assert event.part == part and event.message == "", event
    report = placement_report(cell)
    assert [p.hole for p in report] == list(PARTS.values())
    for p in report:
        assert p.placed and p.met and p.support == p.hole, p
        assert p.position_error <= IK_TOL and abs(p.angle_error) <= IK_TOL, p


def test_vacuum_on_over_nothing_is_reported(ideal) -> None:
    cell, nom = ideal
    nom.move(cell, nom.T_m_tcf_on("p_ref", T_frame_x=trans(100 * MM, 130 * MM, 0)))
    event = cell.set_vacuum("vacuum", True)
    assert event.part is None and event.message.startswith("nothing under the cup"), event
    assert "nearest part" in event.message
    assert cell.set_vacuum("vacuum", False).message == "nothing held"
    with pytest.raises(ControllerError, match="not a vacuum tool"):
        cell.set_vacuum("camera", True)


def test_a_part_picked_too_far_above_is_not_taken(ideal) -> None:
    cell, nom = ideal
    nom.move(cell, nom.T_m_tcf_on("block4_grip", z_offset=6 * MM))
    event = cell.set_vacuum("vacuum", True)
    assert event.part is None and "above its top face by 6.00 mm" in event.message, event


def _pick(cell: VirtualCell, nom: Nominal, part: str) -> None:
    nom.move(cell, nom.T_m_tcf_on(f"{part}_grip"))
    assert cell.set_vacuum("vacuum", True).part == part


def test_a_drop_a_collision_and_a_fall_are_reported() -> None:
    spec, sim = spec_of("scara"), sim_of("scara")
    cell, nom = VirtualCell(spec, sim, truth=Truth.ideal(spec, sim)), Nominal(spec)
    _pick(cell, nom, "block4")
    nom.move(cell, nom.place_pose("block4", "hole4") @ trans(0, 0, -10 * MM))
    event = cell.set_vacuum("vacuum", False)
    assert "dropped 10.00 mm onto 'hole4'" in event.message, event
    assert placement_report(cell)[3].met  # it fell straight: still in the hole
    _pick(cell, nom, "chip1")
    nom.move(cell, nom.place_pose("chip1", "chip2"))  # onto chip2, still on the part board
    event = cell.set_vacuum("vacuum", False)
    assert "collision with 'chip2'" in event.message, event
    # without a table, a part released off the boards falls to the floor
    bare = copy.copy(spec)
    bare.frames = {n: f for n, f in spec.frames.items() if n != "table"}
    cell, nom = VirtualCell(bare, sim, truth=Truth.ideal(bare, sim)), Nominal(bare)
    _pick(cell, nom, "block5")
    nom.move(cell, nom.T_m_tcf_on("p_ref", z_offset=50 * MM, T_frame_x=trans(-60 * MM, 0, 0)))
    event = cell.set_vacuum("vacuum", False)
    assert "no support under it: it fell to the floor" in event.message, event
    assert cell.true_state.parts["block5"].support == "floor"
    assert not placement_report(cell)[4].met


def test_from_file_is_the_cell_files_own_virtual_cell(tmp_path) -> None:
    """The nominal values and the section of the file, poses as a fresh database of it
    stores them (to the bit); an export's virtual cell is that of the file it names."""
    spec = spec_of("scara")
    cell = VirtualCell.from_file(CELL_FILES["scara"], seed=3)
    with CellDatabase.create(tmp_path / "a.db", spec) as db:
        rev1 = db.spec(revision=1)
        for name, f in rev1.frames.items():
            assert np.array_equal(cell.spec.frames[name].T, f.T), name
        old_way = VirtualCell(rev1, sim_of("scara"), seed=3)  # what the CLI used to draw
        T = db.frame("vacuum").T.copy()
        T[2, 3] += 1 * MM
        db.set_frame("vacuum", T, "calibrated")
        out = tmp_path / "exported.yaml"
        out.write_text(export_cell(db.spec(), tmp_path, db.virtual_cell()))
    for name in cell.truth.poses:
        assert np.array_equal(cell.truth.poses[name], old_way.truth.poses[name]), name
    again = VirtualCell.from_file(out, seed=3)  # the export's own values are not its truth
    for name in cell.truth.poses:
        assert np.array_equal(cell.truth.poses[name], again.truth.poses[name]), name
    assert cell.seed == again.seed == 3 and VirtualCell.from_file(CELL_FILES["scara"]).seed == 0

"""No edit silently lost: a write computed from an older revision is refused when a later
revision changed the same frames, and applied over changes of other frames (rebased); the
rollback reports its own revision."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.stages import Rig, scara_spec

from robline.calibration.base import apply_correction
from robline.calibration.registry import get_stage
from robline.cell.db import CellDatabase
from robline.errors import ConflictError
from robline.geometry import trans


def test_a_calibration_does_not_undo_a_concurrent_edit(tmp_path) -> None:
    """The issue's case: tcf_z measures, a second connection sets the vacuum's x, then the
    correction comes: refused, the edit kept, the database otherwise as it was."""
    rig = Rig(tmp_path, scara_spec(), 1)
    base = rig.db.head()
    c = get_stage("tcf_z").run({"tool": "vacuum", "camera": "none"}, rig.context())
    assert "vacuum" in c.changes
    other = CellDatabase.open(rig.db.path)
    edited = other.frame("vacuum").T @ trans(0.1e-3, 0.0, 0.0)
    edit = other.set_frame("vacuum", edited, "a hand edit while the stage measured")
    other.close()
    with pytest.raises(ConflictError, match=rf"'vacuum' at revision {edit} \(manual") as info:
        apply_correction(rig.db, c, base)
    assert info.value.base == base and info.value.changed[0][3] == "vacuum"
    assert rig.db.head() == edit and np.allclose(rig.db.frame("vacuum").T, edited)


def test_a_change_of_other_frames_is_kept_and_the_write_rebased(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 2)
    base = rig.db.head()
    c = get_stage("tcf_z").run({"tool": "vacuum", "camera": "none"}, rig.context())
    moved = rig.db.frame("tablet").T @ trans(0.0, 0.2e-3, 0.0)
    other = CellDatabase.open(rig.db.path)
    other.set_frame("tablet", moved, "the tablet moved")
    other.close()
    rev = apply_correction(rig.db, c, base)
    assert np.allclose(rig.db.frame("tablet").T, moved)
    assert np.allclose(rig.db.frame("vacuum").T, c.changes["vacuum"])
    assert rig.db.history()[-1].id == rev and rig.db.history()[-1].data["base"] == base


def test_a_set_from_an_old_read_is_refused(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 3)
    snap = rig.db.snapshot()
    T = snap.frame("cal_dot").T
    rig.db.set_frame("cal_dot", T @ trans(1e-4, 0, 0), "first")
    with pytest.raises(ConflictError, match="computed from revision"):
        rig.db.set_frame("cal_dot", T @ trans(0, 1e-4, 0), "second", base=snap.revision)
    assert rig.db.set_frame("cal_dot", T, "third", base=rig.db.head()) == snap.revision + 2


def test_the_rollback_reports_its_own_revision(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 4)
    first = rig.db.head()
    rig.db.set_frame("cal_dot", rig.db.frame("cal_dot").T @ trans(1e-4, 0, 0), "moved")
    rev = rig.db.rollback(first, "back")
    rig.db.set_frame("tablet", rig.db.frame("tablet").T @ trans(1e-4, 0, 0), "another writer")
    changed = rig.db.changes(rev)
    assert [c.frame for c in changed] == ["cal_dot"]
    assert np.allclose(changed[0].new, rig.db.frame("cal_dot", first).T)
    assert math.isclose(float(np.linalg.norm(changed[0].old[:3, 3] - changed[0].new[:3, 3])), 1e-4)

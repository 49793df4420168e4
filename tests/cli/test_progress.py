"""A stage tells of each move (done, planned, its name); the terminal's bar shows them."""

from __future__ import annotations

import io
import sys

from helpers.stages import Rig, scara_spec

from robline.calibration.registry import get_stage
from robline.cli.progress import MoveBars, move_bars


def test_a_stage_tells_of_each_move(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 2)
    seen: list[tuple[int, int | None, str]] = []
    ctx = rig.context()
    ctx.progress = lambda done, total, what: seen.append((done, total, what))
    get_stage("camera_tcf").run({"repeats": 2, "extra": 2}, ctx)
    assert [d for d, _, _ in seen] == list(range(1, len(seen) + 1))
    total = seen[0][1]
    assert total is not None and len(seen) <= total and seen[-1][2].startswith("the retract")


def test_the_bar_counts_moves_on_a_terminal_and_nothing_elsewhere(monkeypatch) -> None:
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with move_bars("tcf_z") as none:
        assert none is None  # not a terminal: nothing extra (a log, CI)
    bars = MoveBars("tcf_z")
    for k in (1, 2, 3):
        bars(k, 4, f"configuration {k}")
    bars.close()
    assert "tcf_z" in err.getvalue() and "3/4" in err.getvalue()

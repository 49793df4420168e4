"""`robline view`'s page in a real browser: headless Chromium opens it from disk, draws the
robot and the cell, scrubs the timeline to two times that look different, and logs no
error and asks the network for nothing."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.browser import Opened, opened, wait_until

BACKGROUND = np.array([0xF7, 0xF5, 0xF4])  #: the page's background, BGR (#f4f5f7)
DIFFERENT = 40  #: a pixel differs from another by more than this (sum over B, G, R)
MIN_DRAWN = 0.10  #: at least this share of the robot's box is not background ...
MIN_CHANGED = 0.02  #: ... and of it changes between two times of the job


def _crop(img: np.ndarray, box: list[float]) -> np.ndarray:
    h, w = img.shape[:2]
    x0, y0 = max(int(box[0]), 0), max(int(box[1]), 0)
    x1, y1 = min(int(box[2]) + 1, w), min(int(box[3]) + 1, h)
    assert x1 - x0 > 20 and y1 - y0 > 20, f"the robot's box {box} is not on the page"
    return img[y0:y1, x0:x1].astype(int)


def _drawn(img: np.ndarray) -> float:
    return float((np.abs(img - BACKGROUND).sum(axis=2) > DIFFERENT).mean())


def _scrub(o: Opened, t: float) -> None:
    """Move the timeline's slider to `t` [s] as a user drags it (an input event)."""
    o.page.eval_on_selector(
        "#scrub",
        "(el, t) => { el.value = String(t); el.dispatchEvent(new Event('input')); }",
        t,
    )


@pytest.mark.parametrize("run", ["scara_run", "ur5_run"])
def test_the_page_draws_the_cell_and_plays_the_job(run: str, request) -> None:
    recorded = request.getfixturevalue(run)
    with opened(recorded.page) as o:
        page = o.page
        duration = page.evaluate("roblineView.duration")
        assert duration > 60.0  # the whole job, calibration included
        shot = o.screenshot()
        assert _drawn(shot[:700].astype(int)) > MIN_DRAWN, "the view is blank"
        box0 = page.evaluate("roblineView.robotBox()")
        assert _drawn(_crop(shot, box0)) > MIN_DRAWN, "the robot is not drawn where it stands"

        # the steps and the marks: six picks and six places on the timeline
        assert page.locator("#marks .pick").count() == 6
        assert page.locator("#marks .place").count() == 6
        assert page.locator("#steps div").count() > 10

        # two times of the job: the robot elsewhere, the label another step's
        images, labels, boxes = [], [], []
        for share in (0.30, 0.93):
            _scrub(o, share * duration)
            assert abs(page.evaluate("roblineView.time") - share * duration) < 0.01
            images.append(o.screenshot())
            labels.append(page.inner_text("#label"))
            boxes.append(page.evaluate("roblineView.robotBox()"))
        union = [min(b[0] for b in boxes), min(b[1] for b in boxes)]
        union += [max(b[2] for b in boxes), max(b[3] for b in boxes)]
        a, b = (_crop(img, union) for img in images)
        changed = float((np.abs(a - b).sum(axis=2) > DIFFERENT).mean())
        assert changed > MIN_CHANGED, f"scrubbing changed {changed:.1%} of the robot's region"
        assert labels[0] != labels[1] and all(s.startswith("step ") for s in labels)

        # a name on hover
        where = page.evaluate("roblineView.centreOf('fixture a_board')")
        page.mouse.move(where[0], where[1])
        assert page.locator("#tip").is_visible()
        assert page.inner_text("#tip") != ""

        # play runs the clock on
        _scrub(o, 0.5 * duration)
        page.click("#play")
        wait_until(page, f"roblineView.time > {0.5 * duration + 0.5}", 20.0)
        page.click("#play")

        assert o.errors == [], f"the page logged errors: {o.errors}"
        assert o.requests == [recorded.page.resolve().as_uri()], (
            f"the page asked for more than itself: {o.requests}"
        )

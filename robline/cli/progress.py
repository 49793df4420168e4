"""Progress of a stage's moves on a terminal: a tqdm bar on standard error, one per stage,
gone when the stage ends; nothing when standard error is not a terminal (a log, CI), where
the stage's own result lines say what it did."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from robline.calibration.base import Progress


class MoveBars:
    """The callback a stage is given (`StageContext.progress`): a new bar when a stage's
    first move is done, its label the stage, the current move beside it."""

    def __init__(self, label: str = "calibrating") -> None:
        self.label = label
        self._bar: Any = None

    def __call__(self, done: int, total: int | None, what: str) -> None:
        from tqdm import tqdm

        if self._bar is None or done == 1:
            self.close()
            self._bar = tqdm(
                desc=self.label,
                total=total,
                unit="move",
                file=sys.stderr,
                leave=False,
                dynamic_ncols=True,
                mininterval=0.0,  # a move takes long enough: each one shown
            )
        if total is not None and self._bar.total != total:
            self._bar.total = total
        self._bar.set_postfix_str(what[:48], refresh=False)
        self._bar.update(done - self._bar.n)

    def close(self) -> None:
        """Take the bar off the terminal."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


@contextmanager
def move_bars(label: str) -> Iterator[MoveBars | None]:
    """A `MoveBars` while the block runs, when standard error is a terminal (else None: a
    `Progress` or nothing); its bar is taken off at the end, however the block ends."""
    bars = MoveBars(label) if sys.stderr.isatty() else None
    try:
        yield bars
    finally:
        if bars is not None:
            bars.close()


__all__ = ["MoveBars", "Progress", "move_bars"]

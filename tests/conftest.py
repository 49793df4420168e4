"""Every test may name the repository's own cells and tasks from files it writes in its
temporary folders (robline.cell.paths: outside their project otherwise); the tests of that
confinement clear the setting."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from robline.cell.paths import ALLOW_ENV

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _allow_the_repository(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ALLOW_ENV, os.pathsep.join(str(ROOT / d) for d in ("cells", "tasks")))

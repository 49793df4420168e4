"""The local maps' arrows of a calibrated run's database: the map predicts what the camera
saw at every feature (eq. 3) to micrometres where the robot's error is millimetres, and its
field covers each board and is drawn at a magnification one can read."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest

from robline.cell.db import CellDatabase
from robline.view.maps import FIELD_GRID, auto_magnify, nice_factor
from robline.view.scene import build_scene

SEEN_MIN = 0.5e-3  #: [m] the robot's error the camera saw at a feature, at least (SCARA)
AGREE = 0.05e-3  #: [m] the map's prediction of a look and what the camera saw, at most
AGREE_MEAN = 0.01e-3  #: [m] ... on average over the features


@pytest.fixture(scope="module")
def scene(scara_run):
    with CellDatabase.open(scara_run.db) as db:
        return build_scene(db, map_magnify=1.0)


def _by_feature(scene, kind: str) -> dict[str, np.ndarray]:
    return {
        a.label.split(" ")[0] + a.label.split("(")[1].split(",")[0]: a.vector
        for a in scene.arrows
        if a.kind == kind
    }


def test_the_map_predicts_what_the_camera_saw(scene) -> None:
    seen, mapped = _by_feature(scene, "seen"), _by_feature(scene, "map")
    assert set(seen) == set(mapped) and len(seen) == 19  # 11 features on p, 8 on a
    miss = np.array([np.linalg.norm(seen[f] - mapped[f]) for f in seen])
    assert min(np.linalg.norm(v) for v in seen.values()) > SEEN_MIN
    assert miss.max() < AGREE and miss.mean() < AGREE_MEAN, miss


def test_the_field_covers_each_board(scene, scara_run) -> None:
    field = [a for a in scene.arrows if a.kind == "field"]
    regions: dict[str, list] = defaultdict(list)
    for a in field:
        regions[a.label.split(" of ")[1].split(" at ")[0]].append(a)
    nx, ny = FIELD_GRID
    assert set(regions) == {"p_region", "a_region"}
    with CellDatabase.open(scara_run.db) as db:
        for region, arrows in regions.items():
            assert len(arrows) >= 0.8 * nx * ny  # the arm reaches (nearly) all of the board
            T = np.linalg.inv(db.resolve("world", region))
            size = db.frame(region).attrs["size"]
            for a in arrows:
                x, y = (T @ np.append(a.start, 1.0))[:2]
                assert 0 <= x <= size[0] and 0 <= y <= size[1]
    assert max(a.value for a in field) > SEEN_MIN


def test_the_magnification_is_a_round_factor(scene, scara_run) -> None:
    assert [nice_factor(x) for x in (0.3, 1.0, 1.9, 2.0, 7.3, 10.4, 49.0)] == [
        1,
        1,
        1,
        2,
        5,
        10,
        20,
    ]
    with CellDatabase.open(scara_run.db) as db:
        k = auto_magnify(scene.arrows, db.snapshot())
        shown = build_scene(db)
    assert shown.map_magnify == k and 2.0 <= k <= 50.0
    longest = max(np.linalg.norm(a.vector) for a in shown.arrows)
    assert longest == pytest.approx(k * max(a.value for a in scene.arrows), rel=1e-9)

"""The page file: self-contained (the vendored three.js, the viewer and the data inline,
a Content-Security-Policy that forbids every fetch), its data read back whole, and the
vendored bundle the version viewer/package.json pins."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from helpers.stages import cell_spec

from robline.cell.db import CellDatabase
from robline.errors import RoblineError
from robline.view.page import CSP, page_html, scene_data
from robline.view.scene import build_scene

ROOT = Path(__file__).resolve().parents[2]
VENDOR = ROOT / "robline" / "view" / "vendor"


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    db = CellDatabase.create(
        tmp_path_factory.mktemp("page") / "c.db", cell_spec("ur5_assembly").spec
    )
    with db:
        return build_scene(db, title="a </script><b>title</b> & more")


def _data_of(html: str) -> dict:
    m = re.search(r'<script id="robline-data" type="application/json">(.*?)</script>', html, re.S)
    assert m is not None
    return json.loads(m.group(1))


def test_the_page_holds_everything_and_fetches_nothing(scene) -> None:
    data = scene_data(scene, None, ["world", "vacuum"])
    html = page_html(data)
    assert _data_of(html) == json.loads(json.dumps(data))  # the data whole, '<' escaped
    assert f'content="{CSP}"' in html and "default-src 'none'" in CSP
    assert (
        "<title>a &lt;/script&gt;&lt;b&gt;title&lt;/b&gt; &amp; more - robline view</title>" in html
    )
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", html)  # nothing loaded
    assert html.count("<script") == 3
    meshes = [v for v in data["visuals"] if v["shape"]["kind"] == "mesh"]
    assert len(meshes) >= 6  # the UR5's links from its URDF's meshes
    shown = [f["name"] for f in data["frames"] if f["shown"]]
    assert shown == ["world", "vacuum"]


def test_an_unknown_frame_is_refused(scene) -> None:
    with pytest.raises(RoblineError, match="no frame 'nowhere'"):
        scene_data(scene, None, ["world", "nowhere"])


def test_the_vendored_three_is_the_pinned_one() -> None:
    pinned = json.loads((ROOT / "viewer" / "package.json").read_text())["dependencies"]["three"]
    lock = json.loads((ROOT / "viewer" / "package-lock.json").read_text())
    assert lock["packages"]["node_modules/three"]["version"] == pinned
    assert (VENDOR / "THREE_VERSION").read_text().strip() == pinned
    head = (VENDOR / "three.min.js").read_text()[:200]
    assert f"three.js {pinned} " in head and "var RoblineThree=" in head
    assert "MIT" in (VENDOR / "LICENSE.three").read_text()

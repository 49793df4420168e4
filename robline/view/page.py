"""The viewer page: one self-contained HTML file that opens from disk in any browser.

The page holds three scripts and its data, inline: the vendored three.js bundle
(`vendor/three.min.js`, built by `viewer/build.sh` from the npm registry's `three`), the
viewer (`viewer.js`, robline's own code on three.js) and the scene and motion as JSON
(`scene_data`; big arrays as base64 little-endian float32 / uint32). Its
Content-Security-Policy forbids every fetch: nothing is loaded at view time.
"""

from __future__ import annotations

import base64
import json
import os
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from robline.errors import RoblineError
from robline.view.drawables import Shape
from robline.view.motion import Motion
from robline.view.scene import Scene

__all__ = ["FORMAT", "page_html", "scene_data", "write_page"]

FORMAT = "robline view 1"
CSP = (
    "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data: blob:"
)


def _b64(a: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def _T(T: np.ndarray) -> list[float]:
    """A pose, row-major, rounded to 0.1 um / 1e-9 (as three's Matrix4.set takes it)."""
    return [round(float(v), 9) for v in np.asarray(T, dtype=float).reshape(16)]


def _shape(s: Shape) -> dict[str, Any]:
    out: dict[str, Any] = {"kind": s.kind, "size": [float(v) for v in s.size]}
    if s.kind == "mesh":
        assert s.vertices is not None and s.triangles is not None
        out["positions"] = _b64(s.vertices, "<f4")
        out["index"] = _b64(s.triangles, "<u4")
    return out


def scene_data(scene: Scene, motion: Motion | None, shown: list[str]) -> dict[str, Any]:
    """The page's data: the scene, the motion (None: the cell at rest), and the frames
    drawn from the start (`shown`, names; the others are there to turn on)."""
    known = {f.name for f in scene.frames}
    missing = [n for n in shown if n not in known]
    if missing:
        raise RoblineError(
            f"--frames: no frame {', '.join(map(repr, missing))} in cell {scene.cell!r}"
        )
    data: dict[str, Any] = {
        "format": FORMAT,
        "title": scene.title,
        "cell": scene.cell,
        "robot": scene.robot.name,
        "revision": scene.revision,
        "magnify": scene.magnify,
        "map_magnify": scene.map_magnify,
        "placement_magnify": scene.placement_magnify,
        "visuals": [
            {
                "name": v.name,
                "kind": v.kind,
                "parent": v.parent,
                "T": _T(v.T),
                "shape": _shape(v.shape),
                "color": list(v.color),
            }
            for v in scene.visuals
        ],
        "frames": [
            {
                "name": f.name,
                "kind": f.kind,
                "parent": f.parent,
                "T": _T(f.T),
                "shown": f.name in shown,
            }
            for f in scene.frames
        ],
        "corrections": [
            {
                "name": c.name,
                "kind": c.kind,
                "parent": c.parent,
                "T_nominal": _T(c.T_nominal),
                "T_shown": _T(c.T_shown),
                "shift_mm": c.shift * 1e3,
                "turn_deg": float(np.degrees(c.turn)),
                "revision": c.revision,
            }
            for c in scene.corrections
        ],
        "arrows": [
            {
                "start": [float(v) for v in a.start],
                "vector": [float(v) for v in a.vector],
                "kind": a.kind,
                "label": a.label,
            }
            for a in scene.arrows
        ],
        "placements": [
            {
                "hole": p.hole,
                "part": p.part,
                "T": _T(p.T_world_hole),
                "dx": p.dx,
                "dy": p.dy,
                "tolerance": p.tolerance,
                "met": p.met,
                "placed": p.placed,
            }
            for p in scene.placements
        ],
        "parts": {p: _T(T) for p, T in scene.parts.items()},
        "motion": None,
    }
    if motion is not None:
        data["motion"] = {
            "frames": len(motion.t),
            "t": _b64(motion.t, "<f8"),
            "joints": motion.joints,
            "poses": _b64(motion.poses, "<f4"),
            "steps": [
                {"index": s.index, "label": s.label, "start": s.start, "end": s.end}
                for s in motion.steps
            ],
            "marks": [{"kind": m.kind, "time": m.time, "label": m.label} for m in motion.marks],
            "parts": {
                p: [{"start": ph.start, "T": _T(ph.T), "joint": ph.joint} for ph in phases]
                for p, phases in motion.parts.items()
            },
        }
    return data


def _asset(name: str) -> str:
    return (resources.files("robline.view") / name).read_text(encoding="utf-8")


def page_html(data: dict[str, Any]) -> str:
    """The whole page (module docstring) around `data` (`scene_data`)."""
    # inside <script> the JSON must not close the element: every '<' (only ever inside a
    # string here) is written as its escape
    payload = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")
    title = str(data["title"]).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    parts = {
        "CSP": CSP,
        "TITLE": title,
        "THREE": _asset("vendor/three.min.js"),
        "VIEWER": _asset("viewer.js"),
        "DATA": payload,
    }
    # one pass over the template: nothing inserted is searched again
    return re.sub(r"\{\{([A-Z]+)\}\}", lambda m: parts[m.group(1)], _asset("page.html"))


def write_page(path: str | os.PathLike[str], data: dict[str, Any]) -> Path:
    """Write the page atomically (a temporary file renamed into place); its path."""
    out = Path(path)
    tmp = out.with_name(f".{out.name}.tmp")
    try:
        tmp.write_text(page_html(data), encoding="utf-8")
        os.replace(tmp, out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise RoblineError(f"cannot write {out}: {exc}") from exc
    return out

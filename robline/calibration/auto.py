"""`calibrate: auto`: the calibration sequence a task needs, derived from what it uses.

Every tool the task moves, every part it picks, every region its targets lie in
(docs/calibration.md, calibrate: auto; the paper's order): the TCF Z distances (`tcf_z`, the vacuum
tool touching off and the camera focusing), the camera TCF (`camera_tcf`: every later measurement is
the camera's), each vacuum tool that carries a stylus on the tablet (`tablet_tcf`), the local map of
every region a target lies in (`local_map`), then each picked part that carries at least two
fiducials, located as delivered (`rigid_body`, 2-D, through its region's map). With `skip_unchanged:
true`, a stage whose output (a tool's TCF, a region's model) was last written by that same stage
and by nothing since is left out: its inputs have not changed since its last accepted run. A
part's location is never unchanged: parts are delivered again with every batch, so `rigid_body`
always runs.

Nothing the task needs is left out without a word: a picked part with fewer than two
fiducials, or a vacuum tool with no stylus or no tablet to calibrate its TCF on, is an error
naming what is missing; `as_placed: [PART, ...]` takes the parts named where the database
puts them (fixtured parts, located by hand).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from robline.cell.db import CellDatabase
from robline.errors import CalibrationError, PlanError
from robline.geometry.footprint import in_footprint
from robline.task import steps as st


def _region_of(db: CellDatabase, target: str) -> str | None:
    frames = db.frames()
    for name, rec in frames.items():
        size = rec.attrs.get("size")
        if rec.kind == "region" and size is not None:
            T = db.resolve(name, target)
            if in_footprint(T, (float(size[0]), float(size[1]))):
                return name
    return None


def _last_stage(db: CellDatabase, frame: str) -> str | None:
    """The stage of the newest revision that changed `frame` (or its model), or None."""
    revs = db.history(frame)
    if not revs:
        return None
    data = revs[-1].data or {}
    return data.get("stage") if revs[-1].source == "calibration" else None


def derive(
    script: st.TaskScript,
    db: CellDatabase,
    skip_unchanged: bool = False,
    as_placed: tuple[str, ...] = (),
) -> list[tuple[str, dict[str, Any]]]:
    """(stage, options) in the order to run them (module docstring); `as_placed`: parts
    not to locate. CalibrationError naming what is missing for a stage the task needs."""
    tools = db.tools()
    used = {script.tool}
    picked: list[str] = []
    targets: list[str] = []
    for s in script.steps:
        tool = getattr(s, "tool", None)
        if tool:
            used.add(tool)
        if isinstance(s, st.Pick):
            picked.append(s.part)
            targets.append(s.part)
        elif isinstance(s, st.Place):
            targets.append(s.at)
        elif isinstance(s, st.Move):
            targets.append(s.target.split("/")[-1])
    cams = [n for n, t in tools.items() if t.kind == "camera"]
    vacs = sorted(n for n in used if n in tools and tools[n].kind == "vacuum")
    if not cams:
        raise CalibrationError("calibrate auto: the cell has no camera to measure with")
    cam = cams[0]
    frames = db.frames()
    devices = [n for n, f in frames.items() if f.attrs.get("device") == "tablet"]
    out: list[tuple[str, dict[str, Any]]] = []
    if vacs:
        out.append(("tcf_z", {"tool": vacs[0], "camera": cam}))
    out.append(("camera_tcf", {"tool": cam}))
    for v in vacs:
        probes = [
            n for n, t in tools.items() if t.kind == "probe" and t.params.get("mounted_on") == v
        ]
        if not probes or not devices:
            missing = "carries no stylus probe" if not probes else "has no tablet to use"
            raise CalibrationError(
                f"calibrate auto: the task uses the vacuum tool {v!r}, whose TCF x, y only "
                f"tablet_tcf measures, and {v!r} {missing}"
                + (
                    " (a probe tool with `mounted_on: " + v + "`)"
                    if not probes
                    else " (a reference frame with `device: tablet`)"
                )
                + "; add it to the cell, or write the stages yourself"
            )
        out.append(("tablet_tcf", {"tool": v}))
    regions: list[str] = []
    for t in targets:
        r = _region_of(db, t)
        if r is not None and r not in regions:
            regions.append(r)
    out += [("local_map", {"region": r}) for r in regions]
    unknown = [p for p in as_placed if p not in picked]
    if unknown:
        raise CalibrationError(
            f"calibrate auto: as_placed names {unknown[0]!r}, which the task does not pick "
            f"(it picks: {', '.join(dict.fromkeys(picked)) or 'nothing'})"
        )
    for part in dict.fromkeys(picked):
        if part in as_placed:
            continue
        fids = [n for n, f in frames.items() if f.kind == "feature" and f.parent == part]
        if len(fids) < 2:
            raise CalibrationError(
                f"calibrate auto: part {part!r} cannot be located as delivered: rigid_body "
                f"needs two fiducials on it (features with `parent: {part}`), it has "
                f"{len(fids)}{' (' + ', '.join(fids) + ')' if fids else ''}; add them to the "
                f"cell, or take it where the database puts it with `as_placed: [{part}]`"
            )
        out.append(("rigid_body", {"frame": part, "mode": "2d"}))
    if skip_unchanged:
        # a part's location is never unchanged: parts are delivered again with every batch
        out = [
            (s, o) for s, o in out if s == "rigid_body" or _last_stage(db, st.subject_of(o)) != s
        ]
    return out


def expand(script: st.TaskScript, db: CellDatabase) -> st.TaskScript:
    """The script with each `calibrate: auto` step replaced by the stages it needs, each
    at the auto step's place in the file."""
    steps: list[st.Step] = []
    for s in script.steps:
        if isinstance(s, st.Calibrate) and s.stage == "auto":
            unknown = set(s.options) - {"skip_unchanged", "as_placed"}
            if unknown:
                raise PlanError(
                    f"calibrate auto: unknown option {sorted(unknown)[0]!r} (auto "
                    "takes skip_unchanged, as_placed)",
                    s.mark,
                )
            skip = s.options.get("skip_unchanged", False)
            if not isinstance(skip, bool):
                raise PlanError("calibrate auto: skip_unchanged must be true or false", s.mark)
            placed = s.options.get("as_placed", [])
            if not isinstance(placed, list) or not all(isinstance(p, str) for p in placed):
                raise PlanError(
                    f"calibrate auto: as_placed must be a list of part names, found {placed!r}",
                    s.mark,
                )
            try:
                derived = derive(script, db, skip, tuple(placed))
            except CalibrationError as exc:
                raise PlanError(str(exc), s.mark) from exc
            steps += [dataclasses.replace(s, stage=stage, options=opts) for stage, opts in derived]
        else:
            steps.append(s)
    return dataclasses.replace(script, steps=tuple(steps))


__all__ = ["derive", "expand"]

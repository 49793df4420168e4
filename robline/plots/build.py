"""Every figure of a database and a run report, written to a folder (`robline plot`)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robline.calibration.local_map.result import LocalMapResult
from robline.calibration.registry import result_of
from robline.calibration.tcf.camera_result import CameraTcfResult
from robline.calibration.tcf.tablet_result import TabletTcfResult
from robline.cell.db import CellDatabase
from robline.errors import RoblineError
from robline.plots.figures import map_figure, placements_figure, table3_figure, tcf_figure, write
from robline.plots.montecarlo import twin_errors_figure, twin_parts, twin_yield_figure


def calibration_figures(db: CellDatabase, folder: Path) -> list[Path]:
    """One figure per calibration revision whose result has one (the TCF stages' repeats,
    the local maps), named `rev<N>_<stage>_<frame>`."""
    out: list[Path] = []
    for rev in db.history():
        if rev.source != "calibration":
            continue
        r = result_of(rev.data)
        name = f"rev{rev.id}_{rev.data.get('stage', 'stage')}"
        if isinstance(r, (CameraTcfResult, TabletTcfResult)):
            title = (
                f"revision {rev.id}: {r.stage} of {r.tool!r} ({len(r.closed_form.samples)} repeats)"
            )
            out += write(tcf_figure(r, title), folder, f"{name}_{r.tool}")
        elif isinstance(r, LocalMapResult):
            where = {f: tuple(db.resolve(r.region, f, rev.id)[:2, 3]) for f in r.features}
            title = f"revision {rev.id}: local map of {r.region} ({len(r.readings)} looks)"
            out += write(map_figure(r, where, title), folder, f"{name}_{r.region}")
    return out


def report_figures(report: Mapping[str, Any], folder: Path) -> list[Path]:
    """Table III and the placements of a `robline run --report` file's contents."""
    out: list[Path] = []
    task = report.get("task", "the task")
    if report.get("robot_errors"):
        title = f"{task}: the robot's error at the targets (Table III)"
        out += write(table3_figure(report["robot_errors"], title), folder, "table3")
    if any(p.get("placed") for p in report.get("placements") or []):
        title = f"{task}: placements against their tolerances"
        out += write(placements_figure(report["placements"], title), folder, "placements")
    return out


def twin_figures(records: list[dict[str, Any]], folder: Path) -> list[Path]:
    """A Monte Carlo's figures (`robline.plots.montecarlo`): `twin_errors`, `twin_yield`."""
    by_way = twin_parts(records)
    n = len({r["seed"] for r in records})
    what = f"{n} virtual cells, ways {', '.join(by_way)}"
    out = write(twin_errors_figure(by_way, f"placement errors over {what}"), folder, "twin_errors")
    out += write(twin_yield_figure(records, by_way, f"yields over {what}"), folder, "twin_yield")
    return out


def read_report(path: Path) -> dict[str, Any]:
    """A run report (JSON); RoblineError if it is not one."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RoblineError(f"{path}: cannot read the run report: {exc}") from exc
    if not isinstance(data, dict) or "placements" not in data:
        raise RoblineError(f"{path}: not a report of `robline run --report`")
    return data


__all__ = ["calibration_figures", "read_report", "report_figures", "twin_figures"]

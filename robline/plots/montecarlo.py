"""Figures of a Monte Carlo of a job over many virtual cells (`robline plot --twin`): each
part's placement error distribution against its hole's tolerance, and the yields.

The input is the run records of `robline twin --json` (its `records`) or of
`benchmarks/assembly_montecarlo.py --json` (a list): one record per way and seed, `way`,
`seed`, `status`, and `parts`, each with `part`, `hole`, `placed`, `met`,
`position_error` [m], `angle_error` [rad], `tolerance` [m] or null. A
part never placed, or of a run that failed, counts as missed. The yield of a part is its
share of runs within tolerance; a run's yield is the share of runs with every part within.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from robline.errors import RoblineError
from robline.plots.figures import TO_MM

__all__ = ["PartRuns", "read_twin", "twin_errors_figure", "twin_parts", "twin_yield_figure"]


@dataclass(frozen=True)
class PartRuns:
    """One part under one way: its hole and tolerance [m], the runs, how many met it, and
    the position errors of the placed ones [m]."""

    way: str
    part: str
    hole: str
    tolerance: float | None
    runs: int
    met: int
    errors: np.ndarray

    @property
    def rate(self) -> float:
        """[%] of the runs within tolerance."""
        return 100.0 * self.met / self.runs if self.runs else math.nan


def read_twin(path: Path) -> list[dict[str, Any]]:
    """A Monte Carlo's run records (module docstring); RoblineError if it is not one."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RoblineError(f"{path}: cannot read the Monte Carlo's records: {exc}") from exc
    if isinstance(data, dict) and "records" in data:  # robline twin --json
        data = data["records"]
    ok = (
        isinstance(data, list)
        and data
        and all(isinstance(r, dict) and {"way", "seed", "parts"} <= set(r) for r in data)
    )
    if not ok:
        raise RoblineError(
            f"{path}: not a Monte Carlo's run records (robline twin --json, or a list of "
            "{way, seed, status, parts})"
        )
    return list(data)


def twin_parts(records: Sequence[Mapping[str, Any]]) -> dict[str, list[PartRuns]]:
    """Per way (in the order met), each part's runs (in the order of its first record)."""
    ways = list(dict.fromkeys(str(r["way"]) for r in records))
    holes: dict[str, tuple[str, float | None]] = {}
    for r in records:
        for p in r.get("parts") or []:
            holes.setdefault(str(p["part"]), (str(p["hole"]), p.get("tolerance")))
    out: dict[str, list[PartRuns]] = {}
    for way in ways:
        runs = [r for r in records if r["way"] == way]
        rows = []
        for part, (hole, tol) in holes.items():
            got = [p for r in runs for p in r.get("parts") or [] if p["part"] == part]
            placed = [float(p["position_error"]) for p in got if p.get("placed")]
            met = sum(bool(p.get("met")) for p in got)
            rows.append(PartRuns(way, part, hole, tol, len(runs), met, np.array(placed)))
        out[way] = rows
    return out


def twin_errors_figure(by_way: Mapping[str, Sequence[PartRuns]], title: str) -> Figure:
    """One axes per part: the position error's distribution of each way (histogram,
    log-spaced bins over the placed runs) against the hole's tolerance [mm]."""
    parts = next(iter(by_way.values()))
    n = len(parts)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.3 * cols, 3.2 * rows), squeeze=False)
    every = np.concatenate([p.errors for ps in by_way.values() for p in ps]) * TO_MM
    every = every[every > 0]
    lo = float(every.min()) if every.size else 1e-4
    hi = float(every.max()) if every.size else 1.0
    bins = np.geomspace(lo * 0.9, hi * 1.1, 30)
    for k, part in enumerate(parts):
        ax = axes[k // cols][k % cols]
        for c, (way, ps) in enumerate(by_way.items()):
            p = ps[k]
            label = f"{way}: {p.rate:.1f} % within"
            ax.hist(
                p.errors * TO_MM, bins=bins, histtype="step", lw=1.4, color=f"C{c}", label=label
            )
        if part.tolerance is not None:
            ax.axvline(part.tolerance * TO_MM, color="k", ls="--", lw=1, label="tolerance")
        ax.set_xscale("log")
        ax.set(xlabel="position error [mm]", ylabel="runs", title=f"{part.part} in {part.hole}")
        ax.legend(fontsize=7)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _job_yield(records: Sequence[Mapping[str, Any]], way: str) -> tuple[float, int]:
    runs = [r for r in records if r["way"] == way]
    ok = sum(
        1
        for r in runs
        if r.get("status", "ok") == "ok"
        and r.get("parts")
        and all(p.get("met") for p in r["parts"])
    )
    return (100.0 * ok / len(runs) if runs else math.nan), len(runs)


def twin_yield_figure(
    records: Sequence[Mapping[str, Any]], by_way: Mapping[str, Sequence[PartRuns]], title: str
) -> Figure:
    """Each part's yield per way [%], and per way the share of all placements within
    tolerance and of runs with every part within."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [3, 1.4]})
    parts = [p.part for p in next(iter(by_way.values()))]
    x = np.arange(len(parts))
    w = 0.8 / max(len(by_way), 1)
    for c, (way, ps) in enumerate(by_way.items()):
        ax.bar(x + (c - (len(by_way) - 1) / 2) * w, [p.rate for p in ps], w, label=way)
    ax.set_xticks(x, parts, fontsize=8)
    ax.set(ylabel="runs within tolerance [%]", ylim=(0, 105), title="each part")
    ax.legend(fontsize=8)
    ways = list(by_way)
    place = [
        100.0 * sum(p.met for p in ps) / max(sum(p.runs for p in ps), 1) for ps in by_way.values()
    ]
    job = [_job_yield(records, way)[0] for way in ways]
    xx = np.arange(len(ways))
    bx.bar(xx - 0.2, place, 0.4, label="placements")
    bx.bar(xx + 0.2, job, 0.4, label="whole runs")
    n_runs = _job_yield(records, ways[0])[1] if ways else 0
    bx.set_xticks(xx, ways)
    bx.set(ylabel="within tolerance [%]", ylim=(0, 105), title=f"yield ({n_runs} runs a way)")
    bx.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig

"""What `robline twin` reports of its cells: each part's yield with its confidence
interval and its error distribution against tolerance, the whole runs' yield, the robot
and computer times, and the cells that did not complete (grouped by reason).

A yield is the share of runs (cells) within tolerance; a part not placed (its run
failed, stopped or raised) counts as missed. The interval is Wilson's score interval at
95 % (`Z95`): sound at 0 % and 100 %, where the normal approximation collapses.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robline.cli.twin_run import WAYS, CellRecord

__all__ = ["Z95", "PartStats", "WayStats", "failures", "part_stats", "way_stats", "wilson"]

Z95 = 1.959964  #: the normal quantile of a two-sided 95 % interval


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson's score interval [%] of k successes in n trials (NaN, NaN with none)."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    d = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return 100.0 * max(0.0, centre - half), 100.0 * min(1.0, centre + half)


@dataclass(frozen=True)
class PartStats:
    """One part under one way: its hole and position tolerance [m], the runs, how many
    placed it and met its tolerance, the yield [%] with its 95 % interval, the position
    error of the placed ones [m]: mean, standard deviation (ddof 0), p95, max (NaN: none),
    and the standard deviations of its x and y in the hole's axes [m]."""

    way: str
    part: str
    hole: str
    tolerance: float | None
    runs: int
    placed: int
    met: int
    low: float
    high: float
    mean: float
    std: float
    p95: float
    max: float
    std_x: float = math.nan
    std_y: float = math.nan

    @property
    def rate(self) -> float:
        """[%] of the runs within tolerance."""
        return 100.0 * self.met / self.runs if self.runs else math.nan


@dataclass(frozen=True)
class WayStats:
    """One way over its cells: runs, completed runs, placements and those met, runs with
    every part met (with its 95 % interval), and the means over completed runs of the
    calibration robot time, the rest of the job's robot time and the computer time [s]."""

    way: str
    runs: int
    completed: int
    placements: int
    placements_met: int
    runs_met: int
    runs_low: float
    runs_high: float
    calibration_s: float
    assembly_s: float
    compute_s: float

    @property
    def placement_rate(self) -> float:
        return 100.0 * self.placements_met / self.placements if self.placements else math.nan

    @property
    def run_rate(self) -> float:
        return 100.0 * self.runs_met / self.runs if self.runs else math.nan


def _parts(records: Sequence[CellRecord]) -> list[tuple[str, str, float | None]]:
    """(part, hole, tolerance) of every part placed in any run, in first-seen order."""
    seen: dict[str, tuple[str, str, float | None]] = {}
    for r in records:
        for p in r.parts:
            seen.setdefault(p.part, (p.part, p.hole, p.tolerance))
    return list(seen.values())


def part_stats(records: Sequence[CellRecord]) -> list[PartStats]:
    """Each part under each way (ways in `WAYS` order, parts in first-seen order)."""
    parts = _parts(records)
    out = []
    for way in (w for w in WAYS if any(r.way == w for r in records)):
        runs = [r for r in records if r.way == way]
        for part, hole, tol in parts:
            got = [p for r in runs for p in r.parts if p.part == part]
            err = np.array([p.position_error for p in got if p.placed])
            xy = np.array([(p.dx, p.dy) for p in got if p.placed]).reshape(-1, 2)
            met = sum(p.met for p in got)
            d = (
                (
                    float(err.mean()),
                    float(err.std()),
                    float(np.percentile(err, 95)),
                    float(err.max()),
                )
                if err.size
                else (math.nan,) * 4
            )
            out.append(
                PartStats(
                    way,
                    part,
                    hole,
                    tol,
                    len(runs),
                    err.size,
                    met,
                    *wilson(met, len(runs)),
                    *d,
                    *(xy.std(axis=0).tolist() if len(xy) else (math.nan, math.nan)),
                )
            )
    return out


def way_stats(records: Sequence[CellRecord]) -> list[WayStats]:
    """Each way's totals (`WayStats`), in `WAYS` order."""
    n_parts = len(_parts(records))
    out = []
    for way in (w for w in WAYS if any(r.way == w for r in records)):
        runs = [r for r in records if r.way == way]
        done = [r for r in runs if r.status == "ok"]
        met = sum(1 for r in done if len(r.parts) == n_parts and all(p.met for p in r.parts))

        def mean(xs: list[float]) -> float:
            return float(np.mean(xs)) if xs else math.nan

        out.append(
            WayStats(
                way,
                len(runs),
                len(done),
                n_parts * len(runs),
                sum(p.met for r in runs for p in r.parts),
                met,
                *wilson(met, len(runs)),
                mean([r.calibration_s for r in done]),
                mean([r.executed_s - r.calibration_s for r in done]),
                mean([r.wall_s for r in runs]),
            )
        )
    return out


def failures(records: Sequence[CellRecord]) -> list[str]:
    """The runs that did not complete, grouped by way, status and reason (numbers blanked
    so that like reasons group), each group with its seeds and one reason whole."""
    groups: dict[tuple[str, str, str], list[CellRecord]] = {}
    for r in records:
        if r.status != "ok":
            first = r.reason.splitlines()[0] if r.reason else ""
            key = (r.way, r.status, re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", first))
            groups.setdefault(key, []).append(r)
    out = []
    for (way, status, _), rs in sorted(groups.items(), key=lambda kv: (kv[0][0], -len(kv[1]))):
        seeds = ", ".join(str(r.seed) for r in rs[:12]) + (", ..." if len(rs) > 12 else "")
        first = rs[0].reason.splitlines()[0] if rs[0].reason else ""
        out.append(
            f"{way}: {status}: {len(rs)} cell(s) (seeds {seeds}); seed {rs[0].seed}: {first}"
        )
    return out

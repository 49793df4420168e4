"""Figures from a cell database's calibration records and a run report (module
`robline.plots`). Every function returns a matplotlib `Figure` (not shown, not saved);
`write` saves one as PNG and SVG. Lengths in mm, angles in deg on every axis."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse

from robline.calibration.local_map.result import LocalMapResult
from robline.calibration.tcf.camera_result import CameraTcfResult
from robline.calibration.tcf.tablet_result import TabletTcfResult

TO_MM, TO_DEG = 1e3, 180.0 / math.pi  #: SI -> mm, rad -> deg
#: the formats every figure is written in
FORMATS = ("png", "svg")


def _ellipse(centre: Sequence[float], cov: np.ndarray, k: float, **style: Any) -> Ellipse:
    """The k-sigma ellipse of a 2 x 2 covariance about `centre` (its principal axes)."""
    w, v = np.linalg.eigh(np.asarray(cov, dtype=float))
    w = np.clip(w, 0.0, None)
    angle = math.degrees(math.atan2(v[1, 1], v[0, 1]))  # the major axis (larger eigenvalue)
    return Ellipse(
        (float(centre[0]), float(centre[1])),
        2 * k * math.sqrt(w[1]),
        2 * k * math.sqrt(w[0]),
        angle=angle,
        **style,
    )


def tcf_figure(r: CameraTcfResult | TabletTcfResult, title: str) -> Figure:
    """The TCF stage's repeats (the paper's Table I for the camera, II for the tablet): each
    repeat's closed-form x, y about their mean with the fit's 1 and 2 sigma ellipses (the
    fit's full x, y covariance where the record keeps it, else its standard uncertainties),
    the deviations' histogram, (camera) theta's, and the fit's residual at each
    configuration where the record keeps them."""
    s = np.asarray(r.closed_form.samples, dtype=float)
    angle = isinstance(r, CameraTcfResult)
    cov = getattr(r.lsq, "covariance", None)
    residuals = getattr(r.lsq, "residuals", None)
    n = 2 + int(angle) + int(bool(residuals))
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.8))
    um = TO_MM * 1e3
    d = (s[:, :2] - s[:, :2].mean(axis=0)) * um  # [um]
    ax = axes[0]
    ax.scatter(d[:, 0], d[:, 1], s=18, label="repeats (closed form)")
    if cov is not None:
        C = np.asarray(cov, dtype=float)[:2, :2] * um**2
    else:
        C = np.diag(np.square(np.asarray(r.lsq.std[:2], dtype=float) * um))
    fit = (np.array([r.lsq.x, r.lsq.y]) - s[:, :2].mean(axis=0)) * um
    what = "covariance" if cov is not None else "std"
    for k, style in ((1, "-"), (2, "--")):
        e = _ellipse(
            fit, C, k, fill=False, ls=style, lw=1, color="C3", label=f"fit, {k} sigma ({what})"
        )
        ax.add_patch(e)
    ax.plot([fit[0]], [fit[1]], "x", color="C3")
    ax.set(xlabel="x - mean [um]", ylabel="y - mean [um]", title="x, y of each repeat")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    ax = axes[1]
    ax.hist([d[:, 0], d[:, 1]], bins=max(3, len(d) // 2), label=["x", "y"])
    ax.set(xlabel="deviation from the mean [um]", ylabel="repeats", title="scatter")
    ax.legend(fontsize=7)
    if angle:
        th = (s[:, 2] - s[:, 2].mean()) * TO_DEG
        axes[2].hist(th, bins=max(3, len(th) // 2), color="C2")
        axes[2].set(xlabel="theta - mean [deg]", ylabel="repeats", title="theta")
    if residuals:
        res = np.asarray(residuals, dtype=float) * um
        ax = axes[-1]
        cfg = np.arange(1, len(res) + 1)
        ax.plot(cfg, res[:, 0], ".", label="u")
        ax.plot(cfg, res[:, 1], ".", label="v")
        ax.axhline(0.0, color="k", lw=0.6)
        rms = r.lsq.residual_rms * um
        ax.set(
            xlabel="configuration",
            ylabel="reading - fit [um]",
            title=f"the fit's residuals ({rms:.2f} um RMS)",
        )
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def map_figure(r: LocalMapResult, where: Mapping[str, tuple[float, float]], title: str) -> Figure:
    """A local map: the robot's error as the camera saw it at each feature (the mean miss of
    its looks, arrows scaled to be seen, `where` the features' x, y in the region [m]) and
    each feature's RMS miss under the chosen model, held-out features marked."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.2))
    seen: dict[str, list[np.ndarray]] = {}
    for rd in r.readings:
        if rd.depth == 0.0:  # in focus: the miss in the image is the robot's error there
            seen.setdefault(rd.feature, []).append(np.subtract(rd.v, rd.offset))
    names = [f for f in r.features if f in seen and f in where]
    if names:
        xy = np.array([where[f] for f in names]) * TO_MM
        uv = np.array([np.mean(seen[f], axis=0) for f in names]) * TO_MM
        span = float(np.ptp(xy, axis=0).max()) or 1.0
        big = float(np.abs(uv).max()) or 1.0
        scale = 0.15 * span / big  # the largest arrow 15 % of the board
        ax.quiver(
            xy[:, 0],
            xy[:, 1],
            uv[:, 0] * scale,
            uv[:, 1] * scale,
            angles="xy",
            scale_units="xy",
            scale=1.0,
            color="C0",
        )
        for f, (x, y) in zip(names, xy):
            ax.annotate(f, (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_title(f"the robot's error seen at each feature (largest {big * 1e3:.0f} um)")
    ax.set(xlabel="x in the region [mm]", ylabel="y in the region [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    feats = list(r.per_feature_rms)
    vals = [r.per_feature_rms[f] * TO_MM * 1e3 for f in feats]
    colors = ["C3" if f in r.holdout else "C0" for f in feats]
    bx.bar(feats, vals, color=colors)
    bx.set(
        xlabel="feature (red: held out)",
        ylabel="RMS miss under the map [um]",
        title=f"{r.model}: misses per feature",
    )
    bx.tick_params(axis="x", labelrotation=60, labelsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def table3_figure(rows: Sequence[Mapping[str, Any]], title: str) -> Figure:
    """The paper's Table III as bars: the robot's position error at each target (the camera
    commanded onto it, no noise), compensation off against on [mm]."""
    names = [str(r["target"]) for r in rows]
    off = [math.hypot(*r["off_mm_mm_deg"][:2]) for r in rows]
    on = [math.hypot(*r["on_mm_mm_deg"][:2]) for r in rows]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(names) + 2), 4))
    x = np.arange(len(names))
    ax.bar(x - 0.2, off, 0.4, label="compensation off")
    ax.bar(x + 0.2, on, 0.4, label="compensation on")
    ax.set_xticks(x, names, rotation=45, ha="right", fontsize=8)
    ax.set(ylabel="position error [mm]", title=title)
    if min(on + off, default=1.0) > 0:  # millimetres off, micrometres on: both seen
        ax.set_yscale("log")
    ax.legend()
    fig.tight_layout()
    return fig


def placements_figure(rows: Sequence[Mapping[str, Any]], title: str) -> Figure:
    """Each placed part's position error against its hole's tolerance [mm]."""
    rows = [r for r in rows if r.get("placed")]
    names = [f"{r['part']}\n{r['hole']}" for r in rows]
    err = [float(r["position_error_mm"]) for r in rows]
    tol = [float(r["tolerance_mm"]) if r.get("tolerance_mm") is not None else np.nan for r in rows]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(names) + 2), 4))
    x = np.arange(len(names))
    colors = ["C2" if r.get("met") else "C3" for r in rows]
    ax.bar(x, err, 0.6, color=colors, label="error (green: within tolerance)")
    ax.scatter(x, tol, marker="_", s=900, color="k", label="tolerance", zorder=3)
    ax.set_xticks(x, names, fontsize=8)
    ax.set(ylabel="position error [mm]", title=title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def write(fig: Figure, folder: Path, name: str) -> list[Path]:
    """Save `fig` as `folder/name.png` and `.svg` and close it; the files."""
    out = []
    for fmt in FORMATS:
        path = folder / f"{name}.{fmt}"
        fig.savefig(path, dpi=110)
        out.append(path)
    plt.close(fig)
    return out


__all__ = [
    "FORMATS",
    "map_figure",
    "placements_figure",
    "table3_figure",
    "tcf_figure",
    "write",
]

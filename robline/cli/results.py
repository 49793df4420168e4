"""How the CLI shows a calibration: the paper's tables and each stage's result, rendered by
the result's type (`robline.calibration.registry.RESULTS`), and one line per revision for
`robline db history`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robline.calibration.local_map.result import LeanScore, LocalMapResult
from robline.calibration.local_map.select import LEAN_NAMES
from robline.calibration.registry import result_of
from robline.calibration.results import StageResult
from robline.calibration.rigid.result import RigidBodyResult
from robline.calibration.summaries import summary
from robline.calibration.tcf.camera_result import CameraTcfResult
from robline.calibration.tcf.pose_result import CameraPoseResult
from robline.calibration.tcf.tablet_result import TabletTcfResult
from robline.calibration.tcf.z_result import TcfZResult
from robline.cli.format import table
from robline.geometry.se3 import matrix_to_rpy

TO_MM, TO_DEG = 1e3, 180.0 / math.pi  #: SI -> mm, rad -> deg (robline.geometry.MM is 1e-3)


def _times(r: StageResult) -> str:
    return f"robot motion {r.motion_time:.1f} s, computing {r.compute_time:.2f} s"


def tcf_report(r: CameraTcfResult | TabletTcfResult) -> list[str]:
    """The paper's table (each repeat x, y[, theta], then mean and population standard
    deviation: Table I for the camera, II for the tablet), the least-squares fit with its
    uncertainties, old -> new, gates, times."""
    cf = r.closed_form
    samples = np.asarray(cf.samples, dtype=float)
    angle = isinstance(r, CameraTcfResult)
    heads = ["test", "X [mm]", "Y [mm]"] + (["theta [deg]"] if angle else [])

    def row(label: str, v: Any) -> list[str]:
        out = [label, f"{v[0] * TO_MM:.6f}", f"{v[1] * TO_MM:.6f}"]
        return out + ([f"{v[2] * TO_DEG:.6f}"] if angle else [])

    rows = [row(str(i + 1), s) for i, s in enumerate(samples)]
    rows.append(row("average", cf.mean))
    rows.append(row("std (pop.)", cf.std))
    lsq = r.lsq
    fit = [lsq.x, lsq.y] + ([r.lsq.theta] if isinstance(r, CameraTcfResult) else [])
    rows.append(row(f"fit ({lsq.n} cfg)", fit))
    rows.append(row("fit std", lsq.std))
    what = "camera" if angle else "tool"
    lines = [
        (
            f"{r.stage} {what} TCF of {r.tool!r}: closed form per repeat (paper eqs. "
            f"{'5-11' if angle else '12-23'}) and the least-squares fit over every configuration"
        ),
        table(heads, rows, right=list(range(1, len(heads)))),
    ]
    old, new = r.old, r.new
    lines.append(
        f"new ({r.method}): x {new[0] * TO_MM:.4f} y {new[1] * TO_MM:.4f} mm"
        + (f" theta {new[2] * TO_DEG:.4f} deg" if angle else "")
        + f"   was x {old[0] * TO_MM:.4f} y {old[1] * TO_MM:.4f} mm"
        + (f" theta {old[2] * TO_DEG:.4f} deg" if angle else "")
        + f"   (moved {r.change[0] * TO_MM:.4f} mm"
        + (f", {r.change[1] * TO_DEG:.4f} deg)" if angle else ")")
    )
    lines.append(
        f"fit residual {lsq.residual_rms * TO_MM:.4f} mm RMS; gates passed: " + "; ".join(r.gates)
    )
    lines.append(_times(r))
    return lines


def pose_report(r: CameraPoseResult) -> list[str]:
    """camera_tcf with method pose: the whole camera TCF, old -> new, its uncertainties,
    the focus, gates, times."""
    new, old = np.asarray(r.new), np.asarray(r.old)

    def row(label: str, T: np.ndarray) -> list[str]:
        rpy = matrix_to_rpy(T[:3, :3])
        return [label, *(f"{v * TO_MM:.4f}" for v in T[:3, 3])] + [f"{a * TO_DEG:.4f}" for a in rpy]

    heads = ["", "x [mm]", "y [mm]", "z [mm]", "roll [deg]", "pitch [deg]", "yaw [deg]"]
    n_read = sum(len(v.read) for v in r.readings)
    std = r.std
    return [
        (
            f"camera_tcf (pose) camera TCF of {r.tool!r}: {len(r.readings)} tilted views of the "
            f"{len(r.dots)} dots of {r.pattern!r} ({n_read} read), weighted least squares; z from "
            "the dots' blur against their depth"
        ),
        table(heads, [row("new", new), row("was", old)], right=list(range(1, 7))),
        (
            f"moved {r.change[0] * TO_MM:.4f} mm, {r.change[1] * TO_DEG:.4f} deg; fit std x "
            f"{std[0] * TO_MM:.4f} y {std[1] * TO_MM:.4f} mm theta {std[2] * TO_DEG:.4f} deg tilt "
            f"{std[3] * TO_DEG:.4f} deg; residual {r.residual_rms * TO_MM:.4f} mm RMS; focus "
            f"{r.focus[0] * TO_MM:+.4f} mm along the view (mismatch {r.focus[1]:.3f} px²)"
        ),
        "gates passed: " + "; ".join(r.gates),
        _times(r),
    ]


def z_report(r: TcfZResult) -> list[str]:
    """The tcf_z stage's result: the touch-offs, the focus scan, old -> new z."""
    lines = []
    h = r.touch_heights
    if h:
        lines.append(
            f"touch-offs of {r.tool!r} on {r.at!r}: flange height Z_LJF1 "
            f"{np.mean(h) * TO_MM:.4f} mm, population std {np.std(h) * TO_MM:.4f} mm over "
            f"{len(h)} touches"
        )
    old, new = r.z_vac
    lines.append(
        f"Z of {r.tool!r}: {old * TO_MM:.4f} -> {new * TO_MM:.4f} mm "
        f"({(new - old) * TO_MM:+.4f} mm){'' if h else ' (given)'}"
    )
    if r.camera and r.z_cam is not None and r.z_ljf2 is not None:
        lines.append(
            f"focus scan of {r.camera!r}: {len(r.focus_curve_px2)} heights, best focus "
            f"{(r.focus_centre or 0.0) * TO_MM:+.4f} mm from the database's object plane "
            f"(mirror mismatch {r.focus_mismatch or 0.0:.3f} px²); Z_LJF2 "
            f"{r.z_ljf2 * TO_MM:.4f} mm"
        )
        old, new = r.z_cam
        lines.append(
            f"Z of {r.camera!r} (Z_vac + Z_LJF2 - Z_LJF1): {old * TO_MM:.4f} -> "
            f"{new * TO_MM:.4f} mm ({(new - old) * TO_MM:+.4f} mm)"
        )
    lines.append(_times(r))
    return lines


def rigid_report(r: RigidBodyResult) -> list[str]:
    """The rigid_body stage's result: each feature's deviation and residual, the motion."""
    rows = []
    for name, d in r.deviations.items():
        res = r.residuals.get(name, [None, None, None])
        rows.append(
            [name]
            + [f"{v * TO_MM:+.4f}" if v is not None else "-" for v in (d.dx, d.dy, d.dz)]
            + [f"{x * TO_MM:+.4f}" if x is not None else "-" for x in res]
        )
    T = np.asarray(r.T_F_Fp)
    return [
        (
            f"rigid body of {r.frame!r} ({r.mode}): deviations measured in each feature's axes, "
            "and what the rigid motion leaves of them"
        ),
        table(
            ["feature", "dx [mm]", "dy [mm]", "dz [mm]", "res x", "res y", "res z"],
            rows,
            right=list(range(1, 7)),
        ),
        (
            f"T_F_F': xyz {' '.join(f'{v * TO_MM:+.4f}' for v in T[:3, 3])} mm, turn "
            f"{r.angle * TO_DEG:.4f} deg ({r.method}, {r.iterations} iterations); "
            f"residual {r.residual_rms * TO_MM:.4f} mm RMS"
        ),
        _times(r),
    ]


def _mm(v: float | None) -> str:
    return "-" if v is None else f"{v * TO_MM:.4f}"


def map_report(r: LocalMapResult) -> list[str]:
    """The local_map stage's result: every candidate's leave-one-feature-out score, the
    chosen model, the held-out misses, each feature's miss, the camera's correction, the
    tilt and lean terms, the motion."""
    rows = [
        [
            sc.model + (" *" if sc.model == r.model else ""),
            str(sc.parameters),
            _mm(sc.loo_rms),
            _mm(None if sc.loo_se is None else math.sqrt(sc.loo_se)),
            sc.why[:50],
        ]
        for sc in r.scores
    ]
    held = r.held_out
    feats = [
        [f, _mm(v), "held out" if f in r.holdout else ""] for f, v in r.per_feature_rms.items()
    ]
    lines = [
        f"local map of {r.region!r} with {r.camera!r}: {len(r.readings)} looks at "
        f"{len(r.features)} features, yaws {', '.join(f'{t * TO_DEG:g}' for t in r.turns)} "
        f"deg, {r.repeats} sweeps"
        + (f"; skipped {len(r.skipped)} unreachable looks" if r.skipped else ""),
        table(
            ["model", "params", "LOO RMS [mm]", "sqrt(SE) [mm]", "not scored"],
            rows,
            right=[1, 2, 3],
        ),
        f"chosen {r.model} (the simplest within one standard error of the best); fit "
        f"RMS {_mm(None if r.fit is None else r.fit.rms)} mm"
        + (
            f"; held-out {held.n} looks: mean {_mm(held.mean)}, worst {_mm(held.worst)}, "
            f"RMS {_mm(held.rms)} mm"
            if held is not None
            else ""
        ),
        table(["feature", "RMS miss [mm]", ""], feats, right=[1]),
    ]
    if r.lever_from is not None and r.turn is not None:
        lines.append(
            f"the camera's lever is shared from the map of {r.lever_from!r} (a camera's, not "
            f"a region's); this board is turned {r.turn * TO_DEG:+.4f} deg relative to that one"
        )
    if r.tcf:
        lines.append(
            "camera correction in this region: "
            + "; ".join(
                f"{k} lever x {v[0] * TO_MM:+.4f} y {v[1] * TO_MM:+.4f} mm"
                + (
                    f", yaw {math.degrees(v[2]):+.4f} deg (from the looks at offsets)"
                    if len(v) > 2
                    else ", yaw not fitted (no looks at offsets)"
                )
                for k, v in r.tcf.items()
            )
        )
    kin = r.kinematic
    if kin is not None:
        lines.append(
            f"kinematic: {kin.parameters} parameters of the robot (each joint's offset, "
            f"placement shift and tilts), {kin.dof:.1f} effective (ridge {kin.ridge:.1e}, "
            "chosen by leave-one-out); their twist carries the quill's tilt and the lean"
            + (
                f"; fitted with {kin.joint_with!r}'s looks, whose map now shares them"
                if kin.joint_with
                else ""
            )
        )
    tilt = r.tilt
    if kin is None:
        lines.append(
            f"quill tilt ({'constant' if tilt.degree == 0 else 'affine'}, from raised features "
            f"{', '.join(tilt.raised)}): {tilt.min * 1e3:.3f}..{tilt.max * 1e3:.3f} mrad "
            f"over the looks, i.e. {tilt.mean * 0.020 * TO_MM:.4f} mm sideways per 20 mm of "
            f"height above the board"
            if tilt is not None
            else "no tilt term: no feature raised above the board (a part located by its top face "
            "carries its height times the quill's tilt)"
        )
    lean = r.lean
    if kin is None:
        lines.append(
            f"lean ({'constant' if lean.degree == 0 else 'affine'}, from defocused looks at "
            f"{len(lean.features)} features): {lean.min * 1e3:.3f}..{lean.max * 1e3:.3f} "
            f"mrad over the looks, i.e. {lean.mean * 0.016 * TO_MM:.4f} mm sideways for a point "
            f"16 mm nearer the flange than the camera's TCF (a held 4 mm part's origin)"
            + _lean_choice(lean.scores)
            if lean is not None
            else "no lean term: no defocused looks (a held part's origin at another lever than the "
            "camera's TCF carries the difference times the flange's lean)"
        )
    if r.camera_tilt is not None:
        lines.append(
            f"the camera's optical axis tilted {math.hypot(*r.camera_tilt) * 1e3:.3f} mrad from "
            "the flange's Z (told from the lean by the looks' yaws; the camera works in focus)"
        )
    lines.append(
        f"largest correction {_mm(r.change[0])} mm, {r.change[1] * TO_DEG:.4f} deg; gates "
        "passed: " + "; ".join(r.gates)
    )
    lines.append(_times(r))
    return lines


def _lean_choice(scores: list[LeanScore]) -> str:
    """How the lean's degree was chosen (`robline.calibration.local_map.select`)."""
    got = [
        f"{LEAN_NAMES[sc.degree]} {sc.loo_rms * TO_MM:.4f} mm RMS"
        for sc in scores
        if sc.loo_rms is not None
    ]
    if not got:
        return ""
    return (
        "; its degree chosen by leave-one-out over the defocused looks ("
        + ", ".join(got)
        + "; the simplest within one standard error)"
    )


def report(result: StageResult) -> list[str]:
    """The lines `robline calibrate` prints for a stage's result, chosen by its type."""
    if isinstance(result, (CameraTcfResult, TabletTcfResult)):
        return tcf_report(result)
    if isinstance(result, CameraPoseResult):
        return pose_report(result)
    if isinstance(result, TcfZResult):
        return z_report(result)
    if isinstance(result, RigidBodyResult):
        return rigid_report(result)
    if isinstance(result, LocalMapResult):
        return map_report(result)
    return [f"{result.stage}: {_times(result)}"]


def calibration_summary(data: Any) -> str:
    """One line for `robline db history`: a calibration revision's result (its recorded
    data), or "" if it is not one this robline reads."""
    result = result_of(data)
    return "" if result is None else summary(result)


__all__ = [
    "calibration_summary",
    "map_report",
    "pose_report",
    "report",
    "rigid_report",
    "summary",
    "tcf_report",
    "z_report",
]

"""How `robline check` and `robline run` show a plan: the calibrate steps' planned robot time,
each part's predicted error, and the JSON report's plain values (a stage's result is shown
by `robline.cli.results`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from robline.cli.format import table

TO_MM, TO_DEG = 1e3, 180.0 / math.pi  #: SI -> mm, rad -> deg (robline.geometry.MM is 1e-3)


def calibration_lines(plan: Any, design: Any = None) -> list[str]:
    """`robline check`'s table of the calibrate steps with their planned robot time (the
    stage's moves timed at the database's cell: `robline.calibration.base.RobotClock`),
    what a design filled in (`robline.predict.design.Design`), and the goals it served."""
    from robline.task.steps import Calibrate

    filled = {} if design is None else {d.index: d.options for d in design.steps}
    rows = []
    for sp in plan.steps:
        step = sp.planned.step
        if not isinstance(step, Calibrate):
            continue
        fill = filled.get(sp.planned.index + 1)
        shown = "" if not fill else ", ".join(f"{k} {v}" for k, v in fill.items())
        rows.append([str(sp.planned.index + 1), step.stage, step.subject, f"{sp.duration:.2f}"])
        if design is not None:
            rows[-1].append(shown or "-")
    if not rows:
        return []
    heads = ["step", "stage", "of", "planned [s]"] + (["designed"] if design else [])
    lines = [
        (
            "calibration (each stage's moves planned at the database's cell; a stage that "
            "adapts to what it measures moves a little differently):"
        ),
        table(heads, rows, right=[0, 3]),
        (
            f"calibration {plan.calibration_time:.2f} s of the planned cycle time "
            f"{plan.duration:.2f} s"
        ),
    ]
    if design is not None:
        held = [g for g in design.parts if g.held_by_ceiling]
        lines.append(
            f"designed for a predicted yield of {100 * design.target:.2f} % per part"
            + (
                ": "
                + "; ".join(
                    f"{g.part} at most {100 * g.ceiling:.2f} % with any calibration (the "
                    f"pick and place), designed for {100 * g.goal:.2f} %"
                    for g in held
                )
                if held
                else ""
            )
            + ("" if design.reached else "; NOT reached by the densest design tried")
        )
    return lines


def prediction_lines(predictions: Sequence[Any], min_yield: float | None = None) -> list[str]:
    """`robline check`'s table of predicted placements (`robline.predict.PartPrediction`)
    and its go / no-go line."""
    rows = []
    for p in predictions:
        rows.append(
            [
                p.part,
                p.hole,
                f"{p.sigma_x * TO_MM:.4f}",
                f"{p.sigma_y * TO_MM:.4f}",
                f"{p.r95 * TO_MM:.4f}",
                "-" if p.tolerance is None else f"{p.tolerance * TO_MM:.4f}",
                f"{p.sigma_angle * TO_DEG:.4f}",
                "-" if p.tolerance_angle is None else f"{p.tolerance_angle * TO_DEG:.2f}",
                "-" if p.p_within is None else f"{100 * p.p_within:.2f}",
                p.why or max(p.terms, key=lambda t: float(np.trace(t.covariance))).name,
            ]
        )
    heads = ["part", "hole", "sx [mm]", "sy [mm]", "r95 [mm]", "tol [mm]", "s ang [deg]"]
    heads += ["tol [deg]", "yield %", "largest term"]
    head = (
        "predicted placements (the robot's stated repeatability and the calibration the task "
        "plans; sx, sy in the hole's axes, r95 the radius holding 95 %):"
    )
    lines = [head, table(heads, rows, right=list(range(2, 9)))]
    known = [p.p_within for p in predictions if p.p_within is not None]
    if len(known) < len(predictions):
        lines.append("no-go: some placements cannot be predicted (see their notes)")
    elif known:
        worst = min(known)
        bar = 0.99 if min_yield is None else min_yield
        verdict = "go" if worst >= bar else "no-go"
        lines.append(
            f"{verdict}: the worst part's predicted yield {100 * worst:.2f} % against "
            f"{100 * bar:.2f} %"
            + (" (--min-yield)" if min_yield is not None else "")
            + f"; all {len(known)} parts at once {100 * math.prod(known):.2f} %"
        )
    return lines


def plain_json(x: Any) -> Any:
    """`x` with numpy arrays and scalars as lists and Python numbers (for `json.dumps`)."""
    if isinstance(x, dict):
        return {k: plain_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain_json(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


__all__ = ["calibration_lines", "plain_json", "prediction_lines"]

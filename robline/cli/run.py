"""`robline check` and `robline run`: a task script planned, checked and run on the virtual cell."""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from robline.cell.db import CellDatabase
from robline.cell.loader import CellFile, load_cell_file
from robline.cell.spec import CellSpec
from robline.cli import reports
from robline.cli.commands import help_of
from robline.cli.format import shown_path, table, terminal_width
from robline.cli.progress import move_bars
from robline.cli.reports import plain_json
from robline.control.controller import Controller
from robline.errors import DatabaseError, PlanError, RoblineError, TaskFileError
from robline.geometry import DEG, MM
from robline.job.runner import Job, Plan, RunResult, start_joints
from robline.task import parse_task
from robline.task.steps import Calibrate, TaskScript
from robline.trajectory.csvio import sidecar, write_trajectory
from robline.trajectory.timeline import resample
from robline.trajectory.types import SAMPLE_DT

if TYPE_CHECKING:  # the scoring's records, for the annotations only
    from robline.predict.design import Design
    from robline.predict.placements import PartPrediction
    from robline.sim import Placement, TargetDeviation


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `robline check` and `robline run`."""
    p = sub.add_parser(
        "check",
        help=help_of("check"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Parse a task script, resolve every name against the cell "
        "database, plan every motion (IK within joint limits, approach and retract "
        "points, straight lines without a branch flip, Ruckig timing) and check "
        "every sample for collisions. Every problem is printed as "
        "file:line:col: message; exit status 2 if there is any. Then, for a task that "
        "places parts, each placement's predicted error against its tolerance, from the "
        "robot's stated repeatability and the calibration the task plans (robline.predict): "
        "its standard deviations in the hole's axes, the radius holding 95 %% of it, the "
        "turn's, the probability of meeting the tolerance, and a go / no-go line.",
        epilog="example:\n  robline check tasks/assembly.yaml",
    )
    p.add_argument("task", help="the task script (YAML)")
    p.add_argument("--db", help="check against this database (default: the task's cell or db)")
    p.add_argument("--json", action="store_true", help="print the plan summary as JSON")
    p.add_argument(
        "--min-yield",
        metavar="P",
        help="fail (exit 2) when any part's predicted yield is below P (e.g. 99.5%% or 0.995)",
    )
    p.set_defaults(run=_check)

    p = sub.add_parser(
        "run",
        help=help_of("run"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Check the whole task first (nothing moves if any step fails), "
        "then run it step by step on the virtual cell, planning each step against "
        "the database just before it runs. Ends with each part's placement error "
        "against its hole's tolerance, measured from the virtual cell's truth. "
        "Exit status 0 only if every step ran and every tolerance was met.",
        epilog="examples:\n  robline run tasks/assembly.yaml\n"
        "  robline run tasks/assembly.yaml --seed 3 --report run.json "
        "--trajectory run.csv",
    )
    p.add_argument("task", help="the task script (YAML)")
    p.add_argument(
        "--db",
        help="use (or create from the task's cell file) this database; "
        "default: the task's db, or a fresh database of its cell for this run",
    )
    p.add_argument(
        "--seed",
        type=int,
        help="seed of the virtual cell's error model (default: the cell's simulation.seed)",
    )
    add_sim_option(p)
    p.add_argument(
        "--report",
        help="write the JSON report here (also when the check fails: ok false and the problems)",
    )
    p.add_argument(
        "--trajectory",
        metavar="FILE.csv",
        help="write the whole executed job here, calibration moves included, sampled at the "
        "controller's period, with a JSON file beside it that says what the columns are",
    )
    p.add_argument(
        "--period",
        type=float,
        default=SAMPLE_DT * 1e3,
        metavar="MS",
        help=f"the trajectory file's sampling period [ms] (default {SAMPLE_DT * 1e3:g}: 125 Hz)",
    )
    p.set_defaults(run=_run)


SIM_HELP = (
    "the cell file whose virtual cell to run on (default: the one the database records: "
    "the cell file it was made from)"
)


def add_sim_option(p: argparse.ArgumentParser) -> None:
    """The `--sim CELL_FILE` option of the commands that run on the virtual cell."""
    p.add_argument("--sim", metavar="CELL_FILE", help=SIM_HELP)


def checked_cell(path: str | os.PathLike[str]) -> CellFile:
    """A cell file loaded and the `simulation:` section of its virtual cell checked (its own,
    or, for a file whose `virtual_cell:` names another, that file's), errors at
    file:line:col."""
    from robline.sim import check_simulation

    cell = load_cell_file(path)
    check_simulation(load_cell_file(cell.virtual_cell) if cell.names_virtual_cell else cell)
    return cell


def virtual_cell_file(sim: str | None, recorded: Path | None) -> CellFile:
    """The cell file whose virtual cell to run on, loaded and checked (`checked_cell`): the
    `--sim` option's if given, else the one the database records. RoblineError, one line
    naming the file and --sim, if there is none or it cannot be read."""
    path = Path(sim) if sim is not None else recorded
    if path is None:
        raise RoblineError(
            "the database records no virtual cell file: pass --sim CELL_FILE (the cell file "
            "whose virtual cell to run on); nothing was run"
        )
    why = "" if path.is_file() and os.access(path, os.R_OK) else "no such cell file"
    if why and path.exists():
        why = "the cell file cannot be read"
    if why and sim is not None:
        raise RoblineError(
            f"--sim {sim}: {why} (--sim names the cell file whose virtual cell to run on); "
            "nothing was run"
        )
    if why:
        raise RoblineError(
            f"the database's virtual cell file {path}: {why} (moved or deleted?); pass --sim "
            "CELL_FILE to name the cell file whose virtual cell to run on; nothing was run"
        )
    return checked_cell(path)


def same_cell(db_spec: CellSpec, sim: CellFile) -> None:
    """RoblineError unless the virtual cell's file describes the database's cell: the same
    name, tools and frames (their values may differ: that is what calibration learns)."""
    spec = sim.spec
    if spec.name != db_spec.name:
        raise RoblineError(
            f"the virtual cell file {sim.path} (--sim) is the cell {spec.name!r}, the database "
            f"holds {db_spec.name!r}; nothing was run"
        )
    for what, mine, theirs in (
        ("tools", set(spec.tools), set(db_spec.tools)),
        ("frames", set(spec.frames), set(db_spec.frames)),
    ):
        if mine != theirs:
            diff = ", ".join(
                [f"no {n!r}" for n in sorted(theirs - mine)]
                + [f"{n!r} too" for n in sorted(mine - theirs)]
            )
            raise RoblineError(
                f"the virtual cell file {sim.path} (--sim): its {what} are not the database's "
                f"({diff}); nothing was run"
            )


@contextmanager
def database_of(
    script: TaskScript, db: str | None, create: bool = True
) -> Iterator[tuple[CellDatabase, str]]:
    """The database a task runs against, and a note saying which it is. With `create` False
    (robline check), a database that does not exist yet is built in a temporary file."""
    if db is not None and Path(db).exists():
        with CellDatabase.open(db) as cell:
            yield cell, f"database {db}"
        return
    if db is None and script.db is not None:
        with CellDatabase.open(script.db) as cell:
            yield cell, f"database {script.db}"
        return
    if script.cell is None:
        raise DatabaseError(f"{db} does not exist and the task names no cell file to build it from")
    cell_file = checked_cell(script.cell)
    spec, reason = cell_file.spec, f"robline run {script.source}"
    if db is not None and create:
        with CellDatabase.create(
            db, spec, reason=reason, virtual_cell=cell_file.virtual_cell
        ) as cell:
            yield cell, f"new database {db} from {script.cell}"
        return
    with tempfile.TemporaryDirectory(prefix="robline-") as tmp:
        path = os.path.join(tmp, f"{spec.name}.db")
        with CellDatabase.create(
            path, spec, reason=reason, virtual_cell=cell_file.virtual_cell
        ) as cell:
            yield cell, f"a fresh database of {shown_path(script.cell)} (pass --db to keep it)"


def _print_errors(errors: list[PlanError]) -> None:
    def key(e: PlanError) -> tuple[str, int, int]:
        m = e.mark
        return (m.file, m.line, m.col) if m is not None else ("", 0, 0)

    for e in sorted(errors, key=key):
        print(str(e), file=sys.stderr)


def _plan_summary(plan: Plan) -> str:
    from robline.compensation.regions import summary

    prof = plan.profile
    spent = ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in prof.items() if v > 0)
    n = sum(len(s.timed) for s in plan.steps)
    targets = [c for s in plan.steps for c in s.planned.targets]
    return (
        f"{len(plan.steps)} steps, {n} motions and actions, planned cycle time "
        f"{plan.duration:.2f} s ({spent}); {summary(targets)}"
    )


def _check(args: argparse.Namespace) -> int:
    if not args.json:
        return _check_plan(args)
    try:  # with --json a problem of any kind is JSON too
        return _check_plan(args)
    except TaskFileError as exc:
        errors = str(exc).splitlines()
    except RoblineError as exc:
        errors = [str(exc)]
    print(json.dumps({"task": args.task, "ok": False, "errors": errors}, indent=2))
    print("\n".join(errors), file=sys.stderr)
    return 2


def _check_plan(args: argparse.Namespace) -> int:
    script = parse_task(args.task) if args.json else parse_or_report(args.task)
    if script is None:
        return 2
    min_yield = _fraction(args.min_yield) if args.min_yield is not None else None
    with database_of(script, args.db, create=False) as (db, note):
        job = Job(script, db)
        t0 = time.perf_counter()
        q0 = start_joints(job)
        job, design = designed(job, q0)
        plan = job.plan(q0)
        elapsed = time.perf_counter() - t0
        predictions = _predictions(job, plan, q0) if plan.ok else []
    if args.json:
        print(
            json.dumps(
                {
                    "task": script.name,
                    "ok": plan.ok,
                    "errors": [str(e) for e in plan.errors],
                    "planned_cycle_time_s": plan.duration,
                    "calibration_time_s": plan.calibration_time,
                    "calibration": calibration_json(plan, design),
                    "planning_time_s": elapsed,
                    "profile_s": plan.profile,
                    "targets": [
                        {
                            "step": sp.planned.index + 1,
                            "target": c.target,
                            "region": c.region,
                            "model_revision": c.revision,
                            "delta_mm_mm_deg": [  # as the run report's robot errors
                                c.delta[0] / MM,
                                c.delta[1] / MM,
                                c.delta[2] / DEG,
                            ],
                            "note": c.note,
                        }
                        for sp in plan.steps
                        for c in sp.planned.targets
                    ],
                    "predictions": [_prediction_json(p) for p in predictions],
                },
                indent=2,
            )
        )
    if not plan.ok:
        _print_errors(plan.errors)
        print(f"{args.task}: {len(plan.errors)} problem(s); nothing would move", file=sys.stderr)
        return 2
    if not args.json:
        print(
            f"{args.task}: ok against {note}: {_plan_summary(plan)}; checked in "
            f"{elapsed * 1e3:.0f} ms"
        )
        cal = reports.calibration_lines(plan, design)
        if cal:
            print("\n" + "\n".join(cal))
        if predictions:
            print("\n" + "\n".join(reports.prediction_lines(predictions, min_yield)))
    low = [p for p in predictions if min_yield is not None and (p.p_within or 0.0) < min_yield]
    if low:
        names = ", ".join(f"{p.part} {100 * (p.p_within or 0.0):.2f} %" for p in low)
        print(
            f"{args.task}: predicted yield below --min-yield {100 * (min_yield or 0):.2f} %: "
            f"{names}",
            file=sys.stderr,
        )
        return 2
    return 0


def _fraction(text: str) -> float:
    """A yield given as '99.5%' or 0.995, as a fraction in [0, 1]."""
    raw = str(text).strip()
    try:
        value = float(raw[:-1]) / 100.0 if raw.endswith("%") else float(raw)
    except ValueError:
        value = math.nan
    if not 0.0 <= value <= 1.0:
        raise RoblineError(f"--min-yield is a yield like 99.5% or 0.995, found {text!r}")
    return value


def designed(job: Job, q0: Any) -> tuple[Job, Design | None]:
    """`job` with its `target_yield` calibrate steps designed (`robline.predict.design`)."""
    if not job.script.asks_design:
        return job, None
    from robline.predict.design import designed_job

    return designed_job(job, q0)


def calibration_json(plan: Plan, design: Design | None) -> list[dict[str, Any]]:
    """Each calibrate step's planned robot time, and what a design filled in."""
    filled = {} if design is None else {d.index: d.options for d in design.steps}
    return [
        {
            "step": sp.planned.index + 1,
            "stage": sp.planned.step.stage,
            "options": plain_json(sp.planned.step.options),
            "designed": filled.get(sp.planned.index + 1),
            "planned_s": sp.duration,
        }
        for sp in plan.steps
        if isinstance(sp.planned.step, Calibrate)
    ]


def _predictions(job: Job, plan: Plan, q0: Any) -> list[PartPrediction]:
    from robline.predict.placements import predict_placements

    return predict_placements(job, plan, q0)


def _prediction_json(p: PartPrediction) -> dict[str, Any]:
    return {
        "part": p.part,
        "hole": p.hole,
        "step": p.step,
        "sigma_x_mm": p.sigma_x / MM,
        "sigma_y_mm": p.sigma_y / MM,
        "r95_mm": p.r95 / MM,
        "sigma_angle_deg": p.sigma_angle / DEG,
        "tolerance_mm": None if p.tolerance is None else p.tolerance / MM,
        "tolerance_deg": None if p.tolerance_angle is None else p.tolerance_angle / DEG,
        "p_within": p.p_within,
        "terms": {t.name: [v / MM for v in t.sigma] for t in p.terms},
        "why": p.why,
    }


def parse_or_report(path: str) -> TaskScript | None:
    try:
        return parse_task(path)
    except TaskFileError as exc:
        print(str(exc), file=sys.stderr)
        return None


@contextmanager
def _signals(job: Job, controller: Controller) -> Iterator[None]:
    """Ctrl-C and SIGTERM stop the virtual robot at the next sample and the job after it."""

    def handler(signum: int, _frame: FrameType | None) -> None:
        job.stop(signal.Signals(signum).name)
        controller.stop()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _run(args: argparse.Namespace) -> int:
    from robline.sim import VirtualCell, placement_report, robot_errors

    if args.seed is not None and args.seed < 0:
        raise RoblineError(f"--seed is a whole number >= 0, found {args.seed}")
    if (
        args.trajectory
        and args.report
        and Path(args.report).resolve() == sidecar(Path(args.trajectory).resolve())
    ):
        raise RoblineError(
            f"--report {args.report} is where the trajectory's description goes "
            f"({sidecar(args.trajectory)}): name the report otherwise; nothing was run"
        )
    if not (math.isfinite(args.period) and 0.1 <= args.period <= 1000.0):
        raise RoblineError(f"--period is a sampling period in [0.1, 1000] ms, found {args.period}")
    for option, path in (("--report", args.report), ("--trajectory", args.trajectory)):
        if path is not None and not os.access(Path(path).resolve().parent, os.W_OK):
            raise RoblineError(
                f"{option} {path}: cannot write there (no such folder, or no "
                "permission); nothing was run"
            )
    script = parse_or_report(args.task)
    if script is None:
        return 2
    sim = virtual_cell_file(args.sim, None) if args.sim is not None else None
    with database_of(script, args.db) as (db, note):
        if sim is None:
            sim = virtual_cell_file(None, db.virtual_cell())
        same_cell(db.spec(), sim)
        job = Job(script, db)
        q0 = start_joints(job)
        job, _ = designed(job, q0)  # `target_yield` steps designed before anything moves
        cell = VirtualCell.from_file(sim, seed=args.seed, q0=q0)
        args.seed = cell.seed
        print(
            f"robline run {args.task}: cell {db.spec().name} from {note}; virtual cell seed "
            f"{cell.seed} ({shown_path(sim.virtual_cell)})"
        )
        with _signals(job, cell), move_bars("calibrating") as bars:
            result = job.run(cell, progress=lambda msg: print(msg, flush=True), moves=bars)
        placements = placement_report(cell)
        errors = robot_errors(cell, job.robot, db.snapshot()) if result.plan.ok else []
        report = _report(script, result, placements, errors, args)
        db_path, head = db.path, db.head()
    if args.report:
        _write(args.report, json.dumps(report, indent=2) + "\n")
    if not result.plan.ok:
        _print_errors(result.plan.errors)
        print(f"{args.task}: {len(result.plan.errors)} problem(s); nothing moved", file=sys.stderr)
        if args.report:
            print(f"wrote {args.report}")
        return 2
    _print_run(result, placements, _placed_parts(script))
    if errors:
        print("\n" + "\n".join(table_iii_lines(errors)))
    if args.report:
        print(f"wrote {args.report}")
    if args.trajectory:
        if result.timeline.segments:
            limits = job.robot.robot.limits
            provenance = {
                "task": script.name,
                "task_file": script.source,
                "database": {"path": str(db_path), "revision_at_end": head, "note": note},
                "virtual_cell": {"file": str(sim.virtual_cell), "seed": cell.seed},
                "stopped": result.stopped,
            }
            try:
                side = write_trajectory(
                    args.trajectory,
                    result.timeline,
                    resample(result.timeline, args.period * 1e-3),
                    limits.names,
                    limits.kinds,
                    job.robot.robot.name,
                    provenance,
                )
            except OSError as exc:
                raise RoblineError(f"cannot write {args.trajectory}: {exc}") from exc
            print(f"wrote {args.trajectory} and {side}")
        else:
            print(f"--trajectory: nothing moved, {args.trajectory} not written", file=sys.stderr)
    met = all(p.met for p in placements if p.placed) and all(
        p.placed for p in placements if p.part in _placed_parts(script)
    )
    return 0 if result.ok and met else 1


def run_recorded(
    task: str,
    db: str | None,
    report: str,
    trajectory: str,
    seed: int | None = None,
    sim: str | None = None,
) -> int:
    """`robline run TASK --db DB --report R --trajectory T` (the same checks, output and
    exit status), for the commands that show a run (`robline view --run`)."""
    args = argparse.Namespace(
        task=task,
        db=db,
        seed=seed,
        sim=sim,
        report=report,
        trajectory=trajectory,
        period=SAMPLE_DT * 1e3,
    )
    return _run(args)


def _write(path: str, text: str) -> None:
    """Write `path` atomically (a temporary file renamed into place)."""
    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    except OSError as exc:
        raise RoblineError(f"cannot write {path}: {exc}") from exc
    finally:
        if tmp.exists():
            tmp.unlink()


def _mm_deg(e: tuple[float, float, float]) -> list[float]:
    return [e[0] / MM, e[1] / MM, e[2] / DEG]


def table_iii_lines(errors: list[TargetDeviation]) -> list[str]:
    """The paper's Table III: the robot's error at the targets in regions (the camera on
    each, `robline.sim.robot_table`), local compensation off and on (worst |Δ|, mean |Δ|,
    std of Δ), by region."""
    from robline.sim import table_iii

    rows = []
    for region, ways in table_iii(errors).items():
        for way in ("off", "on"):
            st = ways[way]
            for what, v in (("worst", st.worst), ("average", st.average), ("std", st.std)):
                rows.append(
                    [
                        region if way == "off" and what == "worst" else "",
                        way if what == "worst" else "",
                        what,
                        f"{v[0] / MM:.4f}",
                        f"{v[1] / MM:.4f}",
                        f"{v[2] / DEG:.4f}",
                    ]
                )
    n = len(errors)
    head = (
        f"robot error at {n} configurations (Table III): the camera commanded onto each "
        "target in a region, the true camera against the goal (none is a mapping feature), "
        "no repeatability noise:"
    )
    return [
        head,
        table(
            ["region", "compensation", "", "dX [mm]", "dY [mm]", "dtheta [deg]"],
            rows,
            right=[3, 4, 5],
        ),
    ]


def _placed_parts(script: TaskScript) -> set[str]:
    from robline.task.steps import Place

    return {s.part for s in script.steps if isinstance(s, Place)}


def _print_run(result: RunResult, placements: list[Placement], placed_parts: set[str]) -> None:
    print()
    if result.stopped:
        print(f"stopped: {result.stopped}")
    rows = [
        [
            r.index + 1,
            r.label,
            r.revision,
            f"{r.planned_s:.2f}",
            f"{r.executed_s:.2f}",
            "; ".join(r.events),
        ]
        for r in result.steps
    ]
    print(
        table(
            ["step", "what", "rev", "planned [s]", "executed [s]", "events"],
            rows,
            right=[0, 2, 3, 4],
            width=terminal_width(),  # whole in the calibrations below and in --report
        )
    )
    done = [c for r in result.steps for c in r.calibrations]
    if done:
        print("\ncalibrations (robline db history shows them again; --report has every sample):")
        from robline.calibration.summaries import summary as stage_summary

        for rev, stage_result in done:
            print(f"  rev {rev}: {stage_summary(stage_result)}")
    from robline.compensation.regions import summary

    targets = [c for r in result.steps for c in r.targets]
    if targets:
        print(f"\nlocal maps, as planned when each step ran: {summary(targets)}")
    placements = [p for p in placements if p.part in placed_parts]
    if not placements:
        return
    print()
    rows = []
    for p in placements:
        tol = f"{p.tolerance_position / MM:.4f}" if p.tolerance_position is not None else "-"
        tol_a = (
            f"{p.tolerance_orientation / DEG:.2f}" if p.tolerance_orientation is not None else "-"
        )
        rows.append(
            [
                p.part,
                p.hole,
                f"{p.position_error / MM:.4f}" if p.placed else "-",
                f"{p.angle_error / DEG:.3f}" if p.placed else "-",
                tol,
                tol_a,
                ("met" if p.met else "MISSED") if p.placed else "not placed",
                p.note,
            ]
        )
    print(
        table(
            [
                "part",
                "hole",
                "error [mm]",
                "error [deg]",
                "tol [mm]",
                "tol [deg]",
                "result",
                "note",
            ],
            rows,
            right=[2, 3, 4, 5],
            width=terminal_width(),
        )
    )
    placed = [p for p in placements if p.placed]
    print(f"\n{sum(p.met for p in placed)} of {len(placed)} placed parts within tolerance")


def _report(
    script: TaskScript,
    result: RunResult,
    placements: list[Placement],
    errors: list[TargetDeviation],
    args: argparse.Namespace,
) -> dict[str, Any]:
    return {
        "task": script.name,
        "source": script.source,
        "seed": args.seed,
        "ok": result.ok,
        "stopped": result.stopped,
        "problems": [str(e) for e in result.plan.errors],
        "planned_cycle_time_s": result.plan.duration,
        "executed_cycle_time_s": sum(r.executed_s for r in result.steps),
        "planning_profile_s": result.plan.profile,
        "steps": [
            {
                "index": r.index + 1,
                "label": r.label,
                "revision": r.revision,
                "planned_s": r.planned_s,
                "executed_s": r.executed_s,
                "events": r.events,
                "calibrations": [
                    {
                        "revision": rev,
                        "stage": stage_result.stage,
                        "data": plain_json(stage_result.to_data()),
                    }
                    for rev, stage_result in r.calibrations
                ],
            }
            for r in result.steps
        ],
        "placements": [
            {
                "part": p.part,
                "hole": p.hole,
                "placed": p.placed,
                "dx_mm": p.dx / MM,
                "dy_mm": p.dy / MM,
                "position_error_mm": p.position_error / MM,
                "angle_error_deg": p.angle_error / DEG,
                "tolerance_mm": None if p.tolerance_position is None else p.tolerance_position / MM,
                "tolerance_deg": None
                if p.tolerance_orientation is None
                else p.tolerance_orientation / DEG,
                "met": p.met,
                "note": p.note,
            }
            for p in placements
        ],
        "robot_errors": [
            {
                "target": r.target,
                "region": r.region,
                "off_mm_mm_deg": _mm_deg(r.off),
                "on_mm_mm_deg": _mm_deg(r.on),
            }
            for r in errors
        ],
    }

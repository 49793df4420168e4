"""`robline plot`: the figures of a cell's calibration and of a run, as PNG and SVG."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from robline.cli.commands import db_path, help_of
from robline.errors import RoblineError

EPILOG = """\
examples:
  robline run tasks/assembly.yaml --db scara.db --report run.json
  robline plot --db scara.db --report run.json -o figures
  robline plot --twin mc.json -o figures

Writes, as PNG and SVG: for each calibration revision its statistics (camera_tcf and
tablet_tcf: the repeats' x, y with the fit's 1 and 2 sigma ellipses and their histograms, as
the paper's Tables I and II; local_map: the robot's error seen at each feature and the misses
under the map), and from a run report the paper's Table III (compensation off against on)
and the placements against their tolerances; from a Monte Carlo's run records (--twin:
benchmarks/assembly_montecarlo.py --json) each part's error distribution per way against
its tolerance, and the yields (each part's, all placements', whole runs').
"""


def add_commands(sub: Any) -> None:
    """Register `robline plot` (`robline.cli.commands.db_path` finds the database)."""
    p = sub.add_parser(
        "plot",
        help=help_of("plot"),
        description="Figures of a cell database's calibrations and of a run report, "
        "written with matplotlib into a folder.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EPILOG,
    )
    p.add_argument("--db", help="the cell database (its calibration revisions)")
    p.add_argument("--report", help="a `robline run --report` file (Table III, placements)")
    p.add_argument(
        "--twin",
        metavar="MC.json",
        help="a Monte Carlo's run records: error distributions against tolerance, yields",
    )
    p.add_argument("-o", "--output", required=True, help="the folder to write into")
    p.set_defaults(run=_plot)


def _plot(args: argparse.Namespace) -> int:
    from robline.cell.db import CellDatabase
    from robline.plots.build import calibration_figures, read_report, report_figures, twin_figures
    from robline.plots.montecarlo import read_twin

    folder = Path(args.output)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RoblineError(f"cannot write into {folder}: {exc.strerror or exc}") from exc
    files: list[Path] = []
    twin = read_twin(Path(args.twin)) if args.twin else None  # read before anything is drawn
    if args.db or not (args.report or args.twin):
        with CellDatabase.open(db_path(args)) as db:
            files += calibration_figures(db, folder)
    if args.report:
        files += report_figures(read_report(Path(args.report)), folder)
    if twin is not None:
        files += twin_figures(twin, folder)
    for f in files:
        print(f"wrote {f}")
    if not files:
        print("robline plot: nothing to draw (no calibration revision, no report)")
    return 0


__all__ = ["add_commands"]

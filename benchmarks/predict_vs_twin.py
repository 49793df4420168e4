"""The placement prediction (`robline check`) beside a `robline twin --json` measurement
(issue 18's first bar): per part, the predicted and measured standard deviations along the
hole's x and y, their ratio, and the predicted and measured yields.

    .venv/bin/python benchmarks/predict_vs_twin.py TWIN.json [--task tasks/assembly.yaml]

The prediction is made as `robline check` makes it, on a fresh database of the task's cell
(before anything moves); the measurement is the twin's way `on`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robline.cli.twin import beside_lines, predicted_placements  # noqa: E402
from robline.cli.twin_run import CellRecord, PartResult, cell_file, script_of  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("twin")
    ap.add_argument("--task", default=None, help="default: the twin file's task")
    args = ap.parse_args()
    data = json.loads(Path(args.twin).read_text())
    task = str(Path(args.task or data["task"]).resolve())
    records = [
        CellRecord(**{**r, "parts": [PartResult(**p) for p in r["parts"]]}) for r in data["records"]
    ]
    script = script_of(task, "on")
    predictions = predicted_placements(script, cell_file(script.cell).spec)
    seeds = sorted({r.seed for r in records})
    print(f"{len(seeds)} cells (seeds {seeds[0]}-{seeds[-1]}) of {Path(task).name}")
    print("\n".join(beside_lines(records, predictions)))


if __name__ == "__main__":
    main()

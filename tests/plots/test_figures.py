"""`robline plot`: the figures written as PNG and SVG, not blank, with their axes (read back
by OpenCV and from the SVG), from a real calibration revision and a run report's rows."""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
from helpers.stages import Rig, scara_spec

from robline.calibration.base import apply_correction
from robline.calibration.registry import get_stage
from robline.cli import main
from robline.plots.build import report_figures

#: a figure is not blank: its pixels' grey levels spread by at least this much
MIN_GREY_STD = 10.0


def axes_of(svg: Path) -> int:
    """How many axes an SVG figure of matplotlib's holds."""
    return len(set(re.findall(r'id="axes_(\d+)"', svg.read_text())))


def drawn(png: Path) -> bool:
    img = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
    return img is not None and img.shape[0] > 200 and float(img.std()) > MIN_GREY_STD


REPORT = {
    "task": "t",
    "robot_errors": [
        {
            "target": f"hole{k}",
            "region": "a_region",
            "off_mm_mm_deg": [0.4 * k, -0.3, 0.1],
            "on_mm_mm_deg": [0.004 * k, 0.002, 0.001],
        }
        for k in range(1, 7)
    ],
    "placements": [
        {
            "part": f"p{k}",
            "hole": f"hole{k}",
            "placed": True,
            "position_error_mm": 0.02 * k,
            "tolerance_mm": 0.1,
            "met": 0.02 * k <= 0.1,
        }
        for k in range(1, 7)
    ],
}


def test_plot_draws_a_calibration_revision(tmp_path, capsys) -> None:
    rig = Rig(tmp_path, scara_spec(), 3)
    c = get_stage("camera_tcf").run({"repeats": 4, "extra": 4}, rig.context())
    rev = apply_correction(rig.db, c)
    rig.db.close()
    out = tmp_path / "figs"
    assert main(["plot", "--db", str(tmp_path / "cell3.db"), "-o", str(out)]) == 0
    png, svg = out / f"rev{rev}_camera_tcf_camera.png", out / f"rev{rev}_camera_tcf_camera.svg"
    assert drawn(png) and axes_of(svg) == 3  # x, y with the ellipses; their histogram; theta
    assert f"wrote {png}" in capsys.readouterr().out


def test_a_run_report_gives_table_iii_and_the_placements(tmp_path) -> None:
    files = report_figures(REPORT, tmp_path)
    assert sorted(f.name for f in files) == [
        "placements.png",
        "placements.svg",
        "table3.png",
        "table3.svg",
    ]
    for name in ("table3", "placements"):
        assert drawn(tmp_path / f"{name}.png") and axes_of(tmp_path / f"{name}.svg") == 1


def test_a_report_that_is_not_one_is_refused(tmp_path, capsys) -> None:
    bad = tmp_path / "r.json"
    bad.write_text(json.dumps({"a": 1}))
    assert main(["plot", "--report", str(bad), "-o", str(tmp_path / "f")]) == 2
    assert "not a report of `robline run --report`" in capsys.readouterr().err
    assert not list((tmp_path / "f").glob("*.png"))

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
from robline.plots.montecarlo import twin_parts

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
    # x, y with the covariance ellipses; their histogram; theta; the fit's residuals
    assert drawn(png) and axes_of(svg) == 4
    assert "covariance" in svg.read_text() and "residuals" in svg.read_text()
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


def _mc_records() -> list[dict]:
    """Three seeds of two ways: 'on' misses block2 once, 'off' misses it always and never
    places part a on seed 2."""
    out = []
    for way in ("off", "on"):
        for seed in range(3):
            parts = []
            for k, part in enumerate(("a", "b")):
                err = 0.00002 * (k + 1) * (seed + 1) * (40 if way == "off" else 1)
                placed = not (way == "off" and seed == 2 and part == "a")
                parts.append(
                    {
                        "part": part,
                        "hole": f"hole_{part}",
                        "placed": placed,
                        "met": placed and err <= 0.0001,
                        "position_error": err,
                        "angle_error": 0.0,
                        "tolerance": 0.0001,
                    }
                )
            out.append({"way": way, "seed": seed, "status": "ok", "parts": parts})
    return out


def test_a_monte_carlo_gives_its_error_distributions_and_yields(tmp_path, capsys) -> None:
    records = _mc_records()
    by_way = twin_parts(records)
    assert [(p.part, p.runs, p.met, len(p.errors)) for p in by_way["on"]] == [
        ("a", 3, 3, 3),
        ("b", 3, 2, 3),  # 0.12 mm on seed 2 is over the 0.1 mm tolerance
    ]
    assert [(p.met, len(p.errors)) for p in by_way["off"]] == [(0, 2), (0, 3)]
    mc = tmp_path / "mc.json"
    mc.write_text(json.dumps(records))
    out = tmp_path / "figs"
    assert main(["plot", "--twin", str(mc), "-o", str(out)]) == 0
    assert drawn(out / "twin_errors.png") and axes_of(out / "twin_errors.svg") == 2  # a part each
    assert drawn(out / "twin_yield.png") and axes_of(out / "twin_yield.svg") == 2
    assert "66.7 % within" in (out / "twin_errors.svg").read_text()  # b under 'on'


def test_records_that_are_not_a_monte_carlos_are_refused(tmp_path, capsys) -> None:
    bad = tmp_path / "mc.json"
    bad.write_text(json.dumps([{"way": "on"}]))
    assert main(["plot", "--twin", str(bad), "-o", str(tmp_path / "f")]) == 2
    assert "not a Monte Carlo's run records" in capsys.readouterr().err
    assert not list((tmp_path / "f").glob("*.png"))

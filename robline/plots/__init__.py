"""Figures of a cell's calibration and of a run (matplotlib, written as PNG and SVG).

`calibration`: each calibration revision's statistics, by the result's type (the TCF stages'
repeats as the paper's Tables I and II draw them, the local map's field and misses).
`run`: a run report's Table III (the robot's error at the targets, compensation off against
on) and the placements against their tolerances. Nothing here reads the virtual cell's
truth: a report's placement errors are what the run wrote.
"""

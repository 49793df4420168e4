# yaml-language-server: $schema=../robline/schemas/task.schema.json
#
# The paper's six-part assembly (Red & Wang 1997, Fig. 12) on the UR5 cell:
# pick each part from the part board and place it in its hole on the assembly
# board, uncalibrated. Check it with `robline check tasks/ur5_assembly_uncalibrated.yaml`, run it with
# `robline run tasks/ur5_assembly_uncalibrated.yaml`. It misses the tight parts: the
# calibrated job is tasks/ur5_assembly.yaml.
#
# Units: a bare number is in mm (lengths), deg (angles), s (times), mm/s (line
# speeds); a string may carry its unit: "0.5 in", "500 ms", "0.1 m/s".
# Joint speeds are a percent of the cell's joint limits: "30%".
task: ur5_assembly_uncalibrated
description: Six parts from the part board into their holes on the assembly board (UR5)
cell: ../cells/ur5_assembly.yaml     # or  db: ../ur5.db  (an existing database); paths from this folder
tool: vacuum                         # the default tool of every step
speed: {joint: 50%, line: 50 mm/s}   # default speeds: joint moves (movej, home), straight lines (movel)

steps:
  - home                             # a joint move to the cell's robot.home

  # `pick: PART` expands into: joint move to `approach` (default 20 mm) above the
  # part's grip target (its first target, here chip1_grip), straight line down,
  # vacuum on, `dwell` (default 0.2 s), straight line up by `retract` (default 20 mm).
  - pick: chip1
  # `place` does the same at the target `at`, switching the vacuum off.
  - place: {part: chip1, at: hole1}

  - pick: chip2
  - place: {part: chip2, at: hole2}  # hole2 is turned 90 deg: the part turns with it

  # Every option can be given: slower, longer lines for the tight, tall cylinder
  # (hole3 tolerance 0.0381 mm; the cylinder is 20 mm tall).
  - pick: {part: cylinder3, grip: cylinder3_grip, approach: 30, retract: 30, speed: 20 mm/s}
  - place: {part: cylinder3, at: hole3, approach: 30, retract: 30, speed: 10 mm/s, dwell: 0.3}

  - pick: block4
  - place: {part: block4, at: hole4}

  - pick: block5
  - place: {part: block5, at: hole5}  # hole5 is turned 45 deg

  - pick: block6
  - place: {part: block6, at: hole6, speed: 20 mm/s}   # tolerance 0.0508 mm

  - home

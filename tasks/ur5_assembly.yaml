# yaml-language-server: $schema=../robline/schemas/task.schema.json
#
# The paper's six-part assembly (Red & Wang 1997, Fig. 12) on the UR5 cell, with its
# calibration first: the tools' Z by touch-off and focus, the camera and vacuum TCFs, the
# local maps of the robot's inaccuracy in both regions (the part board's with its gauge
# posts, for the quill's tilt), then each part located by its two fiducials as
# delivered; then pick each part and place it in its hole, every target pre-corrected by
# its region's map. `- calibrate: auto` derives the same sequence from the steps below
# (with the polynomial maps: it does not ask for the kinematic one).
# The same job uncalibrated: tasks/ur5_assembly_uncalibrated.yaml.
#   robline check tasks/ur5_assembly.yaml
#   robline run tasks/ur5_assembly.yaml
#
# Units: a bare number is in mm (lengths), deg (angles), s (times), mm/s (line
# speeds); a string may carry its unit: "0.5 in", "500 ms", "0.1 m/s".
# Joint speeds are a percent of the cell's joint limits: "30%".
task: ur5_assembly
description: Calibrate the tools, locate the parts, then the six-part assembly (UR5)
cell: ../cells/ur5_assembly.yaml     # or  db: ../ur5.db  (an existing database); paths from this folder
tool: vacuum                         # the default tool of every step
speed: {joint: 50%, line: 50 mm/s}   # default speeds: joint moves (movej, home), straight lines (movel)

steps:
  - home
  - calibrate: {stage: tcf_z, tool: vacuum, camera: camera}
  - calibrate: {stage: camera_tcf, tool: camera}
  - calibrate: {stage: tablet_tcf, tool: vacuum}
  - home
  # the robot's local inaccuracy in each region: the camera over the boards' mapping
  # features from three yaws; every later target in a region is pre-corrected
  # (models: all: the kinematic map among the candidates, the robot's own parameters)
  - calibrate: {stage: local_map, region: p_region, models: all}
  - calibrate: {stage: local_map, region: a_region, models: all}
  - home
  # each part as delivered (up to 2 mm and 5 deg off): its two fiducials, planar rigid
  # body, measured through the part board's map
  - calibrate: {stage: rigid_body, frame: chip1, mode: 2d}
  - calibrate: {stage: rigid_body, frame: chip2, mode: 2d}
  - calibrate: {stage: rigid_body, frame: cylinder3, mode: 2d}
  - calibrate: {stage: rigid_body, frame: block4, mode: 2d}
  - calibrate: {stage: rigid_body, frame: block5, mode: 2d}
  - calibrate: {stage: rigid_body, frame: block6, mode: 2d}

  - pick: chip1
  # `place` does the same at the target `at`, switching the vacuum off.
  - place: {part: chip1, at: hole1}

  - pick: chip2
  - place: {part: chip2, at: hole2}  # hole2 is turned 90 deg: the part turns with it

  # Every option can be given: slower, longer lines for the tight, tall cylinder
  # (hole3 tolerance 0.0381 mm; the cylinder is 20 mm tall).
  - pick: {part: cylinder3, grip: cylinder3_grip, approach: 30, retract: 30, speed: 20 mm/s}
  - place: {part: cylinder3, at: hole3, approach: 30, retract: 30, speed: 10 mm/s, dwell: 0.3}

  # a six-axis arm's joint moves between the boards swing low: the blocks come down from
  # 40 mm, clear of the parts already in their holes (the cylinder stands 20 mm tall)
  - pick: {part: block4, approach: 40, retract: 40}
  - place: {part: block4, at: hole4, approach: 40, retract: 40}

  - pick: {part: block5, approach: 40, retract: 40}
  - place: {part: block5, at: hole5, approach: 40, retract: 40}  # hole5 is turned 45 deg

  - pick: {part: block6, approach: 40, retract: 40}
  - place: {part: block6, at: hole6, approach: 40, retract: 40, speed: 20 mm/s}   # tolerance 0.0508 mm

  - home

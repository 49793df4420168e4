# yaml-language-server: $schema=../robline/schemas/task.schema.json
#
# The paper's six-part assembly (Red & Wang 1997, Fig. 12) on the Panda cell (seven axes),
# with its calibration first, as tasks/assembly.yaml on the SCARA and
# tasks/ur5_assembly.yaml on the UR5: the tools' Z by touch-off and focus, the camera and
# vacuum TCFs, the local maps of the robot's inaccuracy in both regions (the part
# board's with its gauge posts, for the arm's error growing with height), then each part
# located by its two fiducials as delivered; then pick each part and place it in its
# hole, every target pre-corrected by its region's map. The holes' tolerances are the
# paper's times 4, for a robot that repeats to +-0.1 mm (cells/panda_assembly.yaml).
#   robline check tasks/panda_assembly.yaml
#   robline run tasks/panda_assembly.yaml
#
# Units: a bare number is in mm (lengths), deg (angles), s (times), mm/s (line
# speeds); a string may carry its unit: "0.5 in", "500 ms", "0.1 m/s".
# Joint speeds are a percent of the cell's joint limits: "30%".
task: panda_assembly
description: Calibrate the tools, locate the parts, then the six-part assembly (Panda)
cell: ../cells/panda_assembly.yaml   # or  db: ../panda.db  (an existing database); paths from this folder
tool: vacuum                         # the default tool of every step
speed: {joint: 50%, line: 50 mm/s}   # default speeds: joint moves (movej, home), straight lines (movel)

steps:
  - home
  - calibrate: {stage: tcf_z, tool: vacuum, camera: camera}
  - calibrate: {stage: camera_tcf, tool: camera}
  - calibrate: {stage: tablet_tcf, tool: vacuum}
  - home
  # the robot's local inaccuracy in each region: the camera over the boards' mapping
  # features from three yaws (0, 60, 120 deg on the Panda: the stage turns the way the
  # arm behind the last joint moves least); every later target in a region is pre-corrected
  - calibrate: {stage: local_map, region: p_region}
  - calibrate: {stage: local_map, region: a_region}
  - home
  # each part as delivered (up to 2 mm and 5 deg off): its two fiducials, planar rigid
  # body, measured through the part board's map; 24 looks each, not 8: the Panda repeats
  # to +-0.1 mm, and a part's turn from two dots 7-10 mm apart needs the averaging
  # (benchmarks/README.md, Six-axis arms: 88.9 % of placements with 8 looks, 97.2 % with 24)
  - calibrate: {stage: rigid_body, frame: chip1, mode: 2d, looks: 24}
  - calibrate: {stage: rigid_body, frame: chip2, mode: 2d, looks: 24}
  - calibrate: {stage: rigid_body, frame: cylinder3, mode: 2d, looks: 24}
  - calibrate: {stage: rigid_body, frame: block4, mode: 2d, looks: 24}
  - calibrate: {stage: rigid_body, frame: block5, mode: 2d, looks: 24}
  - calibrate: {stage: rigid_body, frame: block6, mode: 2d, looks: 24}

  - pick: chip1
  # `place` does the same at the target `at`, switching the vacuum off.
  - place: {part: chip1, at: hole1}

  - pick: chip2
  - place: {part: chip2, at: hole2}  # hole2 is turned 90 deg: the part turns with it

  # Every option can be given: slower, longer lines for the tight, tall cylinder
  # (hole3 tolerance 0.0381 mm; the cylinder is 20 mm tall).
  - pick: {part: cylinder3, grip: cylinder3_grip, approach: 30, retract: 30, speed: 20 mm/s}
  - place: {part: cylinder3, at: hole3, approach: 30, retract: 30, speed: 10 mm/s, dwell: 0.3}

  # a seven-axis arm's joint moves between the boards swing low: the blocks come down from
  # 40 mm, clear of the parts already in their holes (the cylinder stands 20 mm tall)
  - pick: {part: block4, approach: 40, retract: 40}
  - place: {part: block4, at: hole4, approach: 40, retract: 40}

  - pick: {part: block5, approach: 40, retract: 40}
  - place: {part: block5, at: hole5, approach: 40, retract: 40}  # hole5 is turned 45 deg

  - pick: {part: block6, approach: 40, retract: 40}
  - place: {part: block6, at: hole6, approach: 40, retract: 40, speed: 20 mm/s}

  - home

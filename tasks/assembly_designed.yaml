# yaml-language-server: $schema=../robline/schemas/task.schema.json
#
# The paper's six-part assembly (tasks/assembly.yaml) with its calibration designed:
# `target_yield` asks robline to choose each stage's looks, sweeps and speed so that every
# part's predicted yield reaches 99.5 % (or, where the robot's repeatability at the pick
# and the place keeps a part below that, comes within 0.5 pp of the best any calibration
# could give it) at the least robot time. `robline check` prints the design, each
# calibration step's planned robot time and the prediction.
#   robline check tasks/assembly_designed.yaml
#   robline run tasks/assembly_designed.yaml
#   robline twin tasks/assembly_designed.yaml --cells 200 --seed-base 1000 --ways on oracle
#
task: assembly_designed
description: The six-part assembly (SCARA) with its calibration designed for a 99.5 % yield
cell: ../cells/scara_assembly.yaml   # or  db: ../scara.db  (an existing database); paths from this folder
tool: vacuum                         # the default tool of every step
speed: {joint: 50%, line: 50 mm/s}   # default speeds: joint moves (movej, home), straight lines (movel)
home: {shoulder: 0, elbow: 90, quill: 0, wrist: 0}   # deg; the quill (prismatic) in mm

steps:
  - home
  # every stage the steps below need (calibrate: auto), designed for the yield
  - calibrate: {stage: auto, target_yield: 99.5%}
  - home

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

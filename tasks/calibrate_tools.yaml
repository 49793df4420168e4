# yaml-language-server: $schema=../robline/schemas/task.schema.json
#
# Calibrate the SCARA cell's tools as the paper does (Red & Wang 1997): first the TCF Z
# distances (touch-off and focus), then the camera TCF on the calibration dot (Table I),
# then the vacuum gripper's TCF with the digitizing tablet and its stylus (Table II).
# Each stage plans its own moves from the live database, refuses a set-up it cannot see
# or reach before the robot moves, and writes its correction (with its statistics and raw
# samples: `robline db history`) only if its gates pass; every later step uses it.
#
#   robline check tasks/calibrate_tools.yaml
#   robline run tasks/calibrate_tools.yaml --db scara.db     (keep the database)
#   robline calibrate camera_tcf --db scara.db               (one stage, with its table)
task: calibrate_tools
description: TCF Z by touch-off and focus, the camera TCF on the dot, the vacuum TCF on the tablet
cell: ../cells/scara_assembly.yaml
tool: vacuum
home: {shoulder: 0, elbow: 90, quill: 0, wrist: 0}

steps:
  - home
  # the vacuum cup touches the calibration plate beside the dot 5 times; the camera
  # scans its focus over the dot: Z_cam = Z_vac + Z_LJF2 - Z_LJF1
  - calibrate: {stage: tcf_z, tool: vacuum, camera: camera, at: cal_dot, repeats: 5}
  # 10 repeats of the paper's three configurations and 30 more for the least-squares fit;
  # gates: the repeats' scatter, the change from the database, the fit's residual
  - calibrate: {stage: camera_tcf, tool: camera, repeats: 10, max_std: {xy: 0.02, theta: 0.2}}
  # the stylus on the vacuum tool, read by the tablet; the probe is turned 180 deg on its
  # interface halfway (a real cell asks the operator) to average its misalignment out
  - calibrate: {stage: tablet_tcf, tool: vacuum, repeats: 10, turn_probe: true}
  - home

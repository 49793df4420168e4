# UR5 assembly cell: the paper's layout (part board, assembly board, six parts)
# on a UR5 from example-robot-data. Lengths in mm, angles in deg, poses in the
# parent frame (xyz, then rpy = fixed-axis roll about X, pitch about Y, yaw about Z).
# Frames on boards have Z up; a tool's TCF has Z along its approach (down), so a
# tool placed on a target has its Z axis along the target's -Z.
cell: ur5_assembly
description: UR5 with a camera and a vacuum gripper, part board and assembly board (Red & Wang 1997 layout)

robot:
  name: ur5
  model: ur5                       # example-robot-data
  flange: tool0                    # the last joint frame e
  controller: urscript             # robline export writes URScript by default
  base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
  repeatability: 0.03
  pose_accuracy: 4.0               # [mm] absolute (ISO 9283 pose) accuracy, uncalibrated (the calibration gates scale with it)
  home: {shoulder_pan_joint: 0, shoulder_lift_joint: -90, elbow_joint: 90,   # where it is parked [deg]: tool down
         wrist_1_joint: -90, wrist_2_joint: -90, wrist_3_joint: 0}
  joints:                          # position [deg], velocity [deg/s], acceleration [deg/s^2], jerk [deg/s^3]
    shoulder_pan_joint:  {position: [-360, 360], velocity: 120, acceleration: 400, jerk: 4000}
    shoulder_lift_joint: {position: [-360, 360], velocity: 120, acceleration: 400, jerk: 4000}
    elbow_joint:         {position: [-180, 180], velocity: 150, acceleration: 500, jerk: 5000}
    wrist_1_joint:       {position: [-360, 360], velocity: 180, acceleration: 800, jerk: 8000}
    wrist_2_joint:       {position: [-360, 360], velocity: 180, acceleration: 800, jerk: 8000}
    wrist_3_joint:       {position: [-360, 360], velocity: 180, acceleration: 800, jerk: 8000}

tools:
  camera:
    kind: camera
    tcf: {xyz: [-46.357, -88.052, 180], rpy: [0, 0, -26.952]}   # at the object plane
    image: {width: 300, height: 240}                            # [px]
    pixel_size: [0.05, 0.05]                                    # [mm/px] at the object plane
    shape: {cylinder: {radius: 20, height: 90}}
  vacuum:
    kind: vacuum
    tcf: {xyz: [-54.090, -17.179, 150], rpy: [0, 0, 0]}
    cup_diameter: 8
    output: 1                      # the controller's digital output that switches the suction
  stylus:
    kind: probe
    mounted_on: vacuum               # the tablet probe on its interface on the vacuum tool
    tcf: {xyz: [0, 0, 5]}

frames:
  table:     {kind: fixture, xyz: [300, 0, -10], shape: {box: [1200, 1000, 20]}}
  p_region:  {kind: region, xyz: [350, -300, 0], size: [200, 150]}
  p_board:   {kind: fixture, parent: p_region, xyz: [100, 75, 6], shape: {box: [200, 150, 12]}}
  p_ref:     {kind: reference, parent: p_region, xyz: [10, 10, 12]}
  p1:        {kind: feature, parent: p_ref, xyz: [10, 10, 0]}
  p2:        {kind: feature, parent: p_ref, xyz: [170, 10, 0]}
  p3:        {kind: feature, parent: p_ref, xyz: [10, 120, 0]}
  # more mapping features for the local map of p_region (dots on the board, clear of
  # the parts and holes, at least 50 mm apart: one dot in the camera's view at a time)
  p4:        {kind: feature, parent: p_ref, xyz: [170, 120, 0]}
  p5:        {kind: feature, parent: p_ref, xyz: [65, 10, 0]}
  p6:        {kind: feature, parent: p_ref, xyz: [115, 10, 0]}
  p7:        {kind: feature, parent: p_ref, xyz: [65, 125, 0]}
  p8:        {kind: feature, parent: p_ref, xyz: [115, 125, 0]}
  # gauge posts 15 mm tall with a dot on top, for the local map's tilt term: an arm's
  # error changes with height (3.5 um per mm on the UR5's default seed), so a part located
  # by its top face (the cylinder is 20 mm tall) is seen up to 0.07 mm off unless the map
  # knows how. Three posts spanning the parts: the tilt is fitted affine over the board.
  p_post1:   {kind: fixture, parent: p_region, xyz: [20, 75, 19.5], shape: {cylinder: {radius: 4, height: 15}}}
  p_post2:   {kind: fixture, parent: p_region, xyz: [180, 75, 19.5], shape: {cylinder: {radius: 4, height: 15}}}
  p_post3:   {kind: fixture, parent: p_region, xyz: [100, 140, 19.5], shape: {cylinder: {radius: 4, height: 15}}}
  p9:        {kind: feature, parent: p_ref, xyz: [10, 65, 15]}    # on p_post1
  p10:       {kind: feature, parent: p_ref, xyz: [170, 65, 15]}   # on p_post2
  p11:       {kind: feature, parent: p_ref, xyz: [90, 130, 15]}   # on p_post3
  a_region:  {kind: region, xyz: [350, 150, 0], size: [200, 150]}
  a_board:   {kind: fixture, parent: a_region, xyz: [100, 75, 10], shape: {box: [200, 150, 20]}}
  a_ref:     {kind: reference, parent: a_region, xyz: [10, 10, 20]}
  a1:        {kind: feature, parent: a_ref, xyz: [10, 10, 0]}
  a2:        {kind: feature, parent: a_ref, xyz: [170, 10, 0]}
  a3:        {kind: feature, parent: a_ref, xyz: [10, 120, 0]}
  # more mapping features for the local map of a_region (dots on the board, clear of
  # the parts and holes, at least 50 mm apart: one dot in the camera's view at a time)
  a4:        {kind: feature, parent: a_ref, xyz: [170, 120, 0]}
  a5:        {kind: feature, parent: a_ref, xyz: [65, 10, 0]}
  a6:        {kind: feature, parent: a_ref, xyz: [115, 10, 0]}
  a7:        {kind: feature, parent: a_ref, xyz: [65, 125, 0]}
  a8:        {kind: feature, parent: a_ref, xyz: [115, 125, 0]}
  # fiducials: two dots on each part's top face along its X axis, for the rigid-body
  # location of the part as delivered (rigid_body, mode 2d); they move with the part
  chip1_f1: {kind: feature, parent: chip1, xyz: [-7, 0, 4]}
  chip1_f2: {kind: feature, parent: chip1, xyz: [7, 0, 4]}
  chip2_f1: {kind: feature, parent: chip2, xyz: [-9, 0, 4]}
  chip2_f2: {kind: feature, parent: chip2, xyz: [9, 0, 4]}
  cylinder3_f1: {kind: feature, parent: cylinder3, xyz: [-4, 0, 20]}
  cylinder3_f2: {kind: feature, parent: cylinder3, xyz: [4, 0, 20]}
  block4_f1: {kind: feature, parent: block4, xyz: [-5, 0, 15]}
  block4_f2: {kind: feature, parent: block4, xyz: [5, 0, 15]}
  block5_f1: {kind: feature, parent: block5, xyz: [-4, 0, 15]}
  block5_f2: {kind: feature, parent: block5, xyz: [4, 0, 15]}
  block6_f1: {kind: feature, parent: block6, xyz: [-3.5, 0, 15]}
  block6_f2: {kind: feature, parent: block6, xyz: [3.5, 0, 15]}
  # holes and pockets on the assembly board, each with the paper's tolerance
  hole1: {kind: target, parent: a_ref, xyz: [40, 40, 0], part: chip1, tolerance: {position: 0.127, orientation: 0.2}}
  hole2: {kind: target, parent: a_ref, xyz: [40, 80, 0], rpy: [0, 0, 90], part: chip2, tolerance: {position: 0.127, orientation: 0.2}}
  hole3: {kind: target, parent: a_ref, xyz: [90, 40, 0], part: cylinder3, tolerance: {position: 0.0381}}
  hole4: {kind: target, parent: a_ref, xyz: [90, 90, 0], part: block4, tolerance: {position: 0.1524, orientation: 0.2}}
  hole5: {kind: target, parent: a_ref, xyz: [140, 40, 0], rpy: [0, 0, 45], part: block5, tolerance: {position: 0.1016, orientation: 0.2}}
  hole6: {kind: target, parent: a_ref, xyz: [140, 90, 0], part: block6, tolerance: {position: 0.0508, orientation: 0.2}}
  # calibration devices
  cal_plate: {kind: fixture, xyz: [500, -50, 2], shape: {box: [60, 60, 4]}}
  cal_dot:   {kind: feature, parent: cal_plate, xyz: [0, 0, 2]}
  # a 4 x 3 grid of dots 2.5 mm apart on the plate, for the camera TCF as a whole pose
  # (camera_tcf with method: pose): its dots are the features under cal_grid
  cal_grid:  {kind: frame, parent: cal_plate, xyz: [-22.5, -20, 2]}
  cal_grid_01: {kind: feature, parent: cal_grid, xyz: [0, 0, 0]}
  cal_grid_02: {kind: feature, parent: cal_grid, xyz: [2.5, 0, 0]}
  cal_grid_03: {kind: feature, parent: cal_grid, xyz: [5, 0, 0]}
  cal_grid_04: {kind: feature, parent: cal_grid, xyz: [7.5, 0, 0]}
  cal_grid_05: {kind: feature, parent: cal_grid, xyz: [0, 2.5, 0]}
  cal_grid_06: {kind: feature, parent: cal_grid, xyz: [2.5, 2.5, 0]}
  cal_grid_07: {kind: feature, parent: cal_grid, xyz: [5, 2.5, 0]}
  cal_grid_08: {kind: feature, parent: cal_grid, xyz: [7.5, 2.5, 0]}
  cal_grid_09: {kind: feature, parent: cal_grid, xyz: [0, 5, 0]}
  cal_grid_10: {kind: feature, parent: cal_grid, xyz: [2.5, 5, 0]}
  cal_grid_11: {kind: feature, parent: cal_grid, xyz: [5, 5, 0]}
  cal_grid_12: {kind: feature, parent: cal_grid, xyz: [7.5, 5, 0]}
  tablet:    {kind: fixture, xyz: [500, 50, 5], shape: {box: [150, 150, 10]}}
  tablet_ref: {kind: reference, parent: tablet, xyz: [0, 0, 5], device: tablet}   # D: on the face, Z out of it

parts:                             # part frames at the bottom centre; grip targets on top
  chip1:
    parent: p_ref
    xyz: [40, 40, 0]
    shape: {box: [20, 8, 4]}
    targets: {chip1_grip: {xyz: [0, 0, 4]}}
  chip2:
    parent: p_ref
    xyz: [40, 80, 0]
    shape: {box: [25, 10, 4]}
    targets: {chip2_grip: {xyz: [0, 0, 4]}}
  cylinder3:
    parent: p_ref
    xyz: [90, 40, 0]
    shape: {cylinder: {radius: 6, height: 20}}
    targets: {cylinder3_grip: {xyz: [0, 0, 20]}}
  block4:
    parent: p_ref
    xyz: [90, 90, 0]
    shape: {box: [15, 15, 15]}
    targets: {block4_grip: {xyz: [0, 0, 15]}}
  block5:
    parent: p_ref
    xyz: [140, 40, 0]
    shape: {box: [12, 12, 15]}
    targets: {block5_grip: {xyz: [0, 0, 15]}}
  block6:
    parent: p_ref
    xyz: [140, 90, 0]
    shape: {box: [10, 10, 15]}
    targets: {block6_grip: {xyz: [0, 0, 15]}}

simulation:                        # the virtual cell's truth (robline/sim/schema.py): the nominal
                                   # cell above is what the planner knows; this is how the cell differs
  ideal: false                     # true: no errors, no noise (explicit per-item values still apply)
  seed: 0                          # used when robline run gets no --seed
  robot:                           # kinematic errors, Gaussian per joint (measured, robline.sim.survey, 300 truths:
                                   # |change of the TCF error| over 150 mm: mean 0.50, p95 1.08, max 2.2 mm;
                                   # per-board residual std x/y 0.14/0.18 mm, worst 0.40 mm; yaw std over
                                   # the 12 points 0.065 deg, constant part sigma 0.23 deg over truths;
                                   # raw |e_xy| mean 2.0 mm, e_z sigma 1.7 mm)
    joint_offset_sigma: 0.14       # [deg] revolute joint zero offsets
    prismatic_offset_sigma: 0.1    # [mm] (no prismatic joint on a UR5)
    link_length_sigma: 0.35        # [mm] each of x, y, z of each joint placement
    axis_tilt_sigma: 0.055         # [deg] each of the two tilts of each joint axis
    # repeatability: 0.025         # [mm] +-band = 3 sigma of the flange position per axis (default: robot.repeatability)
    # joint_offsets: {shoulder: 0.01}                      # explicit values [deg | mm] replace drawn ones
    # joint_placements: {elbow: {xyz: [0.2, 0, 0], rpy: [0, 0.01, 0]}}
  tools:                           # true TCFs: uniform within +-max, in the TCF's own axes
    xy_max: 0.3                    # [mm]
    z_max: 0.2                     # [mm]
    angle_max: 0.3                 # [deg] about the TCF Z (the flange Z)
    tilt_max: 0.3                  # [deg] each of the tilts about the TCF's X and Y (mounted askew)
    # camera: {xyz: [0.1, -0.2, 0], rpy: [0, 0, 0.15]}    # an explicit deviation
  parts:                           # parts as delivered: uniform within +-max, in-plane (z unchanged)
    xy_max: 2.0                    # [mm]
    angle_max: 5.0                 # [deg] about the part's Z
    # chip1: {xyz: [1.0, -0.5, 0], rpy: [0, 0, 3]}
  references:                      # board reference frames (p_ref, a_ref): boards placed by hand on
                                   # the table, uniform within +-max; what is on a board moves with it
    xy_max: 1.0                    # [mm]
    angle_max: 0.5                 # [deg] about the board's Z
    z_max: 0.3                     # [mm] in height
    # a_ref: {xyz: [0.5, -0.2, 0.1], rpy: [0, 0, 0.3]}
  vacuum:                          # pick and release rules (robline/sim/vacuum.py)
    contact_tolerance: 5.0         # [mm] cup height vs. the part's top face at pick (compensator half-stroke)
    max_tilt: 3.0                  # [deg] TCF Z vs. the part's -Z at pick
    capture_radius: 5.0            # [mm] a release this near a hole lands in it
    drop_tolerance: 2.0            # [mm] a release from higher is reported
    collision_margin: 0.01         # [mm] overlaps beyond this are reported as collisions
  camera:                          # the virtual camera's images (robline/sim/camera_sensor.py)
    # pixel_size_error: 0.0        # [-] true pixel size = nominal * (1 + this); a number or [x, y] (ideal: 0)
    dot_radius: 0.5                # [mm] radius of a feature dot (cal_dot, p1, ...)
    blur_sigma: 0.8                # [px] Gaussian optics blur in focus
    noise_sigma: 2.0               # [grey levels] additive pixel noise
    background: 40                 # [grey level 0..255] the plate
    foreground: 200                # [grey level 0..255] a dot
    depth_of_field: 2.0            # [mm] a dot this near the object plane is in focus
    defocus_blur: 1.0              # [px per mm] extra blur sigma per mm of |z| beyond the depth of field
    view_depth: 10.0               # [mm] a dot farther off the object plane is not imaged
  tablet:                          # the digitizing tablet and its stylus (robline/sim/tablet.py)
    resolution: "0.001 in"         # one count (0.0254 mm): readings are rounded to it
    accuracy: "0.01 in"            # largest |smooth distortion| of the readings over the active area (0.254 mm),
                                   # a degree-2 field drawn per seed, its maximum a fraction 0.5..1 of this (ideal: 0)
    noise_sigma: 0.0025            # [mm] reading jitter per axis (ideal: 0)
    reading_height: 5.0            # [mm] the stylus centre is read up to this above the face (and 1 mm below it)
    edge_margin: 5.0               # [mm] active area = the tablet fixture's footprint shrunk by this
    probe_misalignment: 0.05       # [mm] stylus centre off its tool's axis, uniform within +-this per axis (ideal: 0);
                                   # turning the probe 180 deg negates it. Explicit: tools: {stylus: {xyz: [x, y, 0]}}
  touch:                           # touch-off, the guarded move (robline/sim/touch.py)
    trip_noise: 0.002              # [mm] sigma of the height above the surface where the contact switch trips (ideal: 0)

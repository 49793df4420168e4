"""robline's tolerances, in one table: every slack, threshold and convergence limit that
decides a yes or a no, with its unit and what it guards. Modules import them from here;
none defines its own. Values are SI ([m], [rad]; [rad | m] for a joint value) unless said.

Where two checks look alike but are not the same, they have two names: the planner's joint
limit slack (`IK_LIMIT_TOL`) is ten times below the controller's (`CONTROLLER_LIMIT_TOL`),
so that whatever the planner accepts the controller accepts too.
"""

from __future__ import annotations

# --- geometry and files -------------------------------------------------------------------

#: |R^T R - I| and |det R - 1| for a matrix to count as a rotation (cell files, poses)
ROTATION_TOL = 1e-6
#: slack of the inside-a-region's-footprint test [m]
FOOTPRINT_TOL = 1e-9
#: |q| may differ from 1 by this much in a stored pose row of the database
QUAT_NORM_TOL = 1e-9
#: |last row of a stored pose - (0, 0, 0, 1)| allowed
BOTTOM_ROW_TOL = 1e-9

# --- robot: collision ---------------------------------------------------------------------

#: added to every pair's margin [m]: coal's collision-only GJK can stop at a distance of
#: ~1e-6 m for shapes that overlap by millimetres (seen: 13 mm, convex hulls, coal 3.0.3)
GJK_SLACK = 1e-5
#: a certified lower bound on two bodies' distance must clear their contact distance (margin
#: + GJK_SLACK) by this much [m] before the exact check is skipped: the batch kinematics and
#: the bounding volumes round differently from Pinocchio's placements (~1e-15 m), and a
#: bounding piece is kept when it comes this close to its body
COLLISION_BOUND_SLACK = 1e-7

# --- robot: inverse kinematics ------------------------------------------------------------

#: FK(IK(T)) must reproduce T within these [m], [rad]
IK_POSITION_TOL = 1e-9
IK_ANGLE_TOL = 1e-9
#: joint values up to this far outside a limit are clamped into it [rad | m]
IK_LIMIT_TOL = 1e-10
#: a rotation off orthonormal by more than this is named as the defect of a bad pose
POSE_DEFECT_TOL = 1e-12
#: a requested rotation further than this from a proper rotation is refused (SCARA and
#: numeric IK, straight lines)
POSE_RIGID_TOL = 1e-9
#: largest |R^T R - I| entry of a pose's rotation that the UR solver accepts as rigid
UR_RIGID_TOL = 1e-10
#: the SCARA's structure read from the model (unit vectors, rotation entries)
SCARA_STRUCTURE_TOL = 1e-9
#: the SCARA's closed form must reproduce Pinocchio's FK within this [m], [rad] when built
SCARA_SELF_CHECK_TOL = 1e-12
#: a SCARA wrist axis this far outside the reach annulus [m] is clamped onto it, not refused
SCARA_REACH_TOL = 1e-10
#: largest tilt of a SCARA target's Z from the vertical [rad]
SCARA_TILT_TOL = IK_ANGLE_TOL
#: a UR pose at most this far [m] beyond a reach boundary is clamped onto it
UR_REACH_TOL = 1e-10
#: |sin θ5| below which the UR wrist is singular (q6 taken from the seed)
UR_SINGULAR_TOL = 1e-12
#: angle [rad] within which UR axes count as parallel / perpendicular (structure check)
UR_AXIS_TOL = 1e-7
#: distance [m] within which two UR axes count as meeting (structure check)
UR_LINE_TOL = 1e-7
#: largest disagreement between the extracted UR chain and Pinocchio's FK [m, rad]
UR_MODEL_TOL = 1e-10
#: UR base / flange rotations within rounding (this) of identity are taken as identity (then
#: checked with the whole chain against Pinocchio within UR_MODEL_TOL)
UR_SNAP_TOL = 1e-14

# --- trajectories -------------------------------------------------------------------------

#: a sample may lie this far outside a joint's position range [rad | m]
TRAJECTORY_LIMIT_TOL = 1e-9
#: a segment must start within this of where the previous one ends [rad | m]
CONCAT_TOL = 1e-9
#: a straight line's start pose must equal FK(q0) T_e_tcf within these [m], [rad]
LINE_START_POSITION_TOL = 1e-6
LINE_START_ANGLE_TOL = 1e-6
#: a line's batch IK and a scalar solve of its last sample must agree within this [rad | m]
LINE_IK_AGREE_TOL = 1e-9
#: q0 must be reproduced by the IK of a line's start pose on a requested branch [rad | m]
LINE_START_Q_TOL = 1e-6

# --- planning -----------------------------------------------------------------------------

#: how near [m] a cup must be to a part's grip target for a hand-made `vacuum_on` to pick it
GRIP_TOL = 1e-3

# --- the virtual cell ---------------------------------------------------------------------

#: a trajectory must start this close to the commanded joints [rad | m]
CONTROLLER_START_TOL = 1e-9
#: the controller checks joint limits with this slack [rad | m]
CONTROLLER_LIMIT_TOL = 1e-9
#: a probe angle this near 0 or pi is taken as it [rad]
PROBE_ANGLE_TOL = 1e-9

# --- calibration --------------------------------------------------------------------------

#: slack of the camera stage's in-view checks [m]
VIEW_TOL = 1e-9
#: guards a division by a vanishing image direction component [-]
DIRECTION_TINY = 1e-12
#: slack of the tablet stage's active-area check [m]
TABLET_AREA_TOL = 1e-9
#: a probe's nominal offset from its tool's axis below this is taken as none [m]
PROBE_AXIS_TOL = 1e-6
#: smallest reciprocal condition number of a TCF fit's column-scaled Jacobian accepted
TCF_RCOND_MIN = 1e-9
#: a TCF fit's Gauss-Newton stops when no parameter step exceeds this [m | rad]
TCF_FIT_STEP_TOL = 1e-14
#: smallest singular value of the rigid-body design (rotations x feature spread) relative
#: to the largest
RIGID_RCOND_MIN = 1e-6
#: the rigid-body Gauss-Newton stops when the step is below this [m] (rotation x spread)
RIGID_FIT_STEP_TOL = 1e-13
#: largest tilt of a 2-D feature frame's Z from F's Z [rad]
RIGID_PLANAR_TOL = 1e-6
#: a local map's Gauss-Newton stops when the largest step is below this [m | rad]
MAP_FIT_STEP_TOL = 1e-15
#: the twin's oracle: its true-kinematics Newton stops when the point is this close [m] and
#: the yaw this close [rad] ...
ORACLE_CONVERGED = 1e-12
#: ... and accepts a solution no worse than these (robline's IK contract) [m], [rad]
ORACLE_ACCEPT_POSITION = 1e-9
ORACLE_ACCEPT_YAW = 1e-9
#: a joint value of the oracle's IK this far outside its limit is clipped onto it [rad | m]
ORACLE_LIMIT_TOL = 1e-10
#: a true frame pose differing from the nominal by more than this is written into the
#: oracle's database [m, -]
ORACLE_WRITE_TOL = 1e-12
#: robline view: a frame's own pose counts as moved by calibration beyond this shift [m] ...
VIEW_MOVED_SHIFT = 1e-7
#: ... or this turn [rad]
VIEW_MOVED_TURN = 1e-6
#: robline view: a suction switching on picks the part whose top is this near its TCF [m]
VIEW_GRIP_REACH = 0.010

#: the coverage band's extra width in the ellipse's normalised radius rho [-]: a pixel left
#: out of the supersampled band is at least this much beyond the half-sub-sample bound,
#: so rounding cannot put a sub-sample of it on the ramp (robline.sim.camera)
BAND_SLACK = 1e-9

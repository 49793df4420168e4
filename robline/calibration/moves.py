"""A stage's own robot moves: IK against the live database, Ruckig joint moves, motion time.

Stages plan every configuration before the first motion (so a set-up that cannot be
reached is refused with nothing moved) and run them as rest-to-rest joint moves at a
speed scale of the joint limits. A stop request ends the stage with an error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from robline.calibration.gates import RobotScale
from robline.errors import CalibrationError, RoblineError
from robline.geometry import se3
from robline.plan.targets import lift, tcf_on_target
from robline.trajectory.joint import plan_joint_move
from robline.trajectory.line import plan_line_move
from robline.trajectory.types import JointTrajectory

#: default speed scale of a stage's joint moves (of the cell's joint limits) [-]
SPEED_SCALE = 0.5
#: height of the approach and retract above the first configuration [m]
APPROACH = 20e-3
#: a guarded move (touch-off) starts this far above the nominal surface and is planned this
#: far below it [m], for the reference robot (both scale with the robot's accuracy,
#: `robline.calibration.gates.RobotScale`); its speed [m/s]
CLEARANCE = 5e-3
OVERTRAVEL = 3e-3
TOUCH_SPEED = 5e-3


def solve(robot: Any, T_m_tcf: np.ndarray, tool: str, seed: np.ndarray, what: str) -> np.ndarray:
    """Joints [rad | m] that put `tool`'s TCF (as the database has it) at `T_m_tcf`."""
    try:
        return np.asarray(robot.ik_tcf(T_m_tcf, tool, seed).q, dtype=float)
    except RoblineError as exc:
        raise CalibrationError(f"{what} cannot be reached: {exc}") from exc


def turn_about(T_m_point: np.ndarray, angle: float) -> np.ndarray:
    """The rigid motion turning by `angle` [rad] about the Z axis of `T_m_point` (a 4x4
    to pre-multiply a pose with): `T_m_point Rz(angle) T_m_point^-1`."""
    return T_m_point @ se3.pose(se3.rot_z(angle), (0.0, 0.0, 0.0)) @ se3.inv(T_m_point)


def _planned(
    context: Any, chain: list[tuple[np.ndarray, str]], scale: float, q0: np.ndarray
) -> Iterator[tuple[JointTrajectory, str]]:
    """Each joint move of `chain` from `q0`, planned, with its name."""
    q = np.asarray(q0, dtype=float)
    for goal, what in chain:
        try:
            traj = plan_joint_move(q, goal, context.robot.robot.limits, scale)
        except RoblineError as exc:
            raise CalibrationError(f"the move to {what} cannot be planned: {exc}") from exc
        yield traj, what
        q = np.asarray(goal, dtype=float)


def check_chain(
    context: Any, chain: list[tuple[np.ndarray, str]], scale: float, q0: np.ndarray | None = None
) -> None:
    """Plan the joint moves from `q0` (default `context.q`) through `chain` ((joints, what)
    in order) and check each for collisions with `context.check_path`, before anything
    moves; each move's duration is added to `context.clock` when there is one."""
    check, clock = context.check_path, getattr(context, "clock", None)
    if check is None and clock is None:
        return
    for traj, what in _planned(context, chain, scale, context.q if q0 is None else q0):
        if check is not None:
            check(traj.q, f"the move to {what}")
        if clock is not None:
            clock.add(traj.duration)


def count_chain(
    context: Any, chain: list[tuple[np.ndarray, str]], scale: float, q0: np.ndarray, times: int
) -> None:
    """Add to `context.clock` (if any) the planned time of `chain` run `times` more times
    from `q0` [rad | m] (a stage's repeats: the same moves again, checked once)."""
    clock = getattr(context, "clock", None)
    if clock is not None and times > 0:
        clock.add(times * sum(t.duration for t, _ in _planned(context, chain, scale, q0)))


def count_touch(
    context: Any,
    tool: str,
    T_top: np.ndarray,
    T_bottom: np.ndarray,
    q_top: np.ndarray,
    speed: float,
    scale: float,
    times: int = 1,
) -> None:
    """Add to `context.clock` (if any) `times` guarded moves of `tool` from `T_top` down
    towards `T_bottom` at `speed` [m/s], each tripping at the nominal surface (the
    clearance of `touch_depths` below the start), and the joint move back to `q_top`."""
    clock = getattr(context, "clock", None)
    if clock is None or times <= 0:
        return
    robot = context.robot
    clearance, overtravel = touch_depths(robot)
    try:
        line = plan_line_move(
            robot.solver, T_top, T_bottom, robot.T_e_tcf(tool), q_top, robot.robot.limits, speed
        )
    except RoblineError as exc:
        raise CalibrationError(f"a touch-off of {tool!r} cannot be planned: {exc}") from exc
    share = clearance / (clearance + overtravel)
    k = min(len(line.q) - 1, round(share * (len(line.q) - 1)))
    back = plan_joint_move(line.q[k], q_top, robot.robot.limits, scale).duration
    clock.add(times * (share * line.duration + back))


def lifted_route(
    context: Any,
    q: np.ndarray,
    T: np.ndarray,
    q_to: np.ndarray,
    T_to: np.ndarray,
    lift_ik: Callable[[np.ndarray, np.ndarray, str], np.ndarray],
    scale: float,
    what: str,
    lift_ik_to: Callable[[np.ndarray, np.ndarray, str], np.ndarray] | None = None,
) -> tuple[np.ndarray, ...]:
    """The joints to pass on the way from `q` (the tool at `T`) to `q_to` (`T_to`) [rad | m,
    m]: none if the direct move is clear (or `context.check_path` is None), else two
    configurations lifted by `APPROACH` above where it leaves and where it goes (a tool
    beside the one at work skims a tall part at its working height); `lift_ik(T, seed,
    what)` solves a lifted pose (`lift_ik_to` the one above `T_to`, when `q_to` holds
    another tool at `T_to`). A route that still collides is a CalibrationError naming it."""
    check, clock = context.check_path, getattr(context, "clock", None)
    if check is None:
        if clock is not None:
            clock.add(plan_joint_move(q, q_to, context.robot.robot.limits, scale).duration)
        return ()
    try:
        direct = plan_joint_move(q, q_to, context.robot.robot.limits, scale)
        check(direct.q, f"the move to {what}")
        if clock is not None:
            clock.add(direct.duration)
        return ()
    except RoblineError:
        up = (
            lift_ik(lift(T, APPROACH), q, f"the lift before {what}"),
            (lift_ik_to or lift_ik)(lift(T_to, APPROACH), q_to, f"the lift above {what}"),
        )
        check_chain(
            context,
            [
                (up[0], f"a lift on the way to {what}"),
                (up[1], f"a lift on the way to {what}"),
                (q_to, what),
            ],
            scale,
            q,
        )
        return up


class Mover:
    """Runs joint moves on a controller and adds up the motion and computing time [s];
    each move is checked with `check_path` (if given) before it runs."""

    def __init__(
        self,
        robot: Any,
        controller: Any,
        scale: float = SPEED_SCALE,
        check_path: Any = None,
        progress: Any = None,
        total: int | None = None,
    ) -> None:
        self.robot = robot
        self.controller = controller
        self.scale = scale
        self.check_path = check_path
        self.motion_time = 0.0  #: [s] the controller's time for the moves
        self.progress = progress  #: told of each move: (done, total, what), or None
        self.total = total  #: the moves planned, if known
        self.done = 0

    def go(self, q_goal: np.ndarray, what: str) -> np.ndarray:
        """Move to `q_goal`; the joints the controller then reports [rad | m]."""
        q0 = self.controller.joints()
        try:
            traj = plan_joint_move(q0, q_goal, self.robot.robot.limits, self.scale)
        except RoblineError as exc:
            raise CalibrationError(f"the move to {what} cannot be planned: {exc}") from exc
        if self.check_path is not None:
            self.check_path(traj.q, f"the move to {what}")
        result = self.controller.execute(traj)
        self.motion_time += result.duration
        if result.stopped:
            raise CalibrationError(f"stopped during the move to {what}: nothing was changed")
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, self.total, what)
        return self.controller.joints()


def touch_depths(robot: Any) -> tuple[float, float]:
    """`CLEARANCE` and `OVERTRAVEL` [m] scaled by `robot`'s accuracy (`RobotScale`): how far
    above and below the nominal surface a guarded move starts and is planned."""
    acc = RobotScale.of(robot).accuracy
    return CLEARANCE * acc, OVERTRAVEL * acc


def touch_span(robot: Any, T_on: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A guarded move's start and end poses of the TCF on the surface at `T_on` [m]: lifted
    by the clearance and lowered by the overtravel of `touch_depths`."""
    clearance, overtravel = touch_depths(robot)
    return lift(T_on, clearance), lift(T_on, -overtravel)


def flange_height(R_m_e: np.ndarray, T_e_tcf: np.ndarray, normal: np.ndarray) -> float:
    """The flange's height [m] above a surface, along its `normal`, when the TCF `T_e_tcf`
    lies on it with the flange turned `R_m_e` (the height a touch-off would trip at on a
    robot without error)."""
    return -float(normal @ (R_m_e @ T_e_tcf[:3, 3]))


#: how far above a frame `start_joints` puts the tool when a stage starts from a frame [m]
START_HEIGHT = 50e-3


def start_joints(robot: Any, name: str, tool: str | None, seed: np.ndarray) -> np.ndarray:
    """The joints a stage run on its own starts from [rad | m]: `name` "home" is the cell's
    `robot.home`; any other name is a frame of the cell, with `tool` (default: the cell's
    first tool that is not a probe) pointing down at it `START_HEIGHT` above. A name that is
    neither, or a start the arm cannot reach, is a CalibrationError."""
    if name == "home":
        if robot.home is None:
            raise CalibrationError(
                "--from home: the cell gives no `robot.home`; add one to the cell file, or "
                "name a frame to start above (--from cal_dot)"
            )
        return np.asarray(robot.home, dtype=float).copy()
    try:
        T_m_frame = robot.T_m_frame(name)
    except RoblineError as exc:
        raise CalibrationError(f"--from {name}: {exc}") from exc
    if tool is None:
        tool = next((n for n, t in robot.tools.items() if t.kind != "probe"), None)
        if tool is None:
            raise CalibrationError(f"--from {name}: the cell has no tool to start with")
    T = lift(tcf_on_target(T_m_frame), START_HEIGHT)
    return solve(robot, T, tool, seed, f"--from {name}: {tool} {START_HEIGHT * 1e3:g} mm above it")


def go_to_start(
    robot: Any, controller: Any, q_start: np.ndarray, check_path: Any, what: str
) -> None:
    """Move from where `controller` is to `q_start` (a collision-checked joint move at
    `SPEED_SCALE`; none if it is there already)."""
    if not np.allclose(controller.joints(), q_start, rtol=0.0, atol=1e-9):
        Mover(robot, controller, SPEED_SCALE, check_path).go(q_start, what)


#: the golden angle [rad]: successive extras' image positions spread evenly over a disc
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def check_turn(stage: str, angle: float, min_rotation: float) -> None:
    """Refuse a configuration 3 turned by less than `min_rotation` [rad] (degenerate)."""
    if abs(angle) < min_rotation:
        raise CalibrationError(
            f"{stage}: a turn of {math.degrees(angle):.3f}° is too small (at "
            f"least {math.degrees(min_rotation):.1f}°, by "
            f"{math.degrees(min_rotation - abs(angle)):.3f}°): turn farther"
        )


def extra_turns(extra: int, spread: float, angle: float) -> list[tuple[float, float, float]]:
    """The extras' turns (0 to `spread` [rad], the sign of `angle`) with a position on the
    unit disc for each: (turn [rad], r in [0, 1], direction phi [rad])."""
    return [
        (
            math.copysign(spread * (k + 0.5) / extra, angle),
            math.sqrt((k + 0.5) / extra),
            GOLDEN_ANGLE * k,
        )
        for k in range(extra)
    ]


def guarded_touch(
    mover: Mover,
    tool: str,
    T_top: np.ndarray,
    T_bottom: np.ndarray,
    speed: float,
    what: str,
    hint: str,
) -> np.ndarray:
    """A guarded straight line of `tool`'s TCF from `T_top` down to `T_bottom` at `speed`
    [m/s] until it touches (`Controller.touch`); the joints at the trip [rad | m]. A stop,
    no contact (`hint` says what to do) or a fault is a CalibrationError naming `what`."""
    robot, ctrl = mover.robot, mover.controller
    try:
        line = plan_line_move(
            robot.solver,
            T_top,
            T_bottom,
            robot.T_e_tcf(tool),
            ctrl.joints(),
            robot.robot.limits,
            speed,
        )
        hit = ctrl.touch(line, tool)
    except RoblineError as exc:
        raise CalibrationError(f"{what}: {exc}; nothing was changed") from exc
    mover.motion_time += hit.duration
    if hit.stopped:
        raise CalibrationError(f"stopped during {what}; nothing was changed")
    if not hit.contact:
        raise CalibrationError(
            f"{what} found no surface within the "
            f"{np.linalg.norm(T_top[:3, 3] - T_bottom[:3, 3]) * 1e3:.1f} mm "
            f"searched: {hint}; nothing was changed"
        )
    return np.asarray(hit.q, dtype=float)


def angle_of(R: np.ndarray) -> float:
    """The rotation about Z of a rotation whose Z axis is (anti)parallel to Z [rad]."""
    return math.atan2(float(R[1, 0]), float(R[0, 0]))


__all__ = [
    "APPROACH",
    "CLEARANCE",
    "GOLDEN_ANGLE",
    "OVERTRAVEL",
    "SPEED_SCALE",
    "START_HEIGHT",
    "TOUCH_SPEED",
    "Mover",
    "angle_of",
    "check_chain",
    "check_turn",
    "count_chain",
    "count_touch",
    "extra_turns",
    "flange_height",
    "go_to_start",
    "guarded_touch",
    "solve",
    "start_joints",
    "touch_depths",
    "touch_span",
    "turn_about",
]

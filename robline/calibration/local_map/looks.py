"""The local map stage's looks: where the camera goes for each reading and how it gets
there (`map_stage` plans them; units [m], [rad]).

A look at an offset puts the dot `offset` from the image centre, in directions spread over
the later sweeps (`_offset`); near the arm's reach the opposite, a turned or the centre
offset is taken (`_offset_look`). Every move between looks is collision-checked before the
first motion (`checked`): one that would collide goes through two configurations lifted by
the approach height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from robline.calibration.base import StageContext
from robline.calibration.moves import check_chain, lifted_route
from robline.errors import CalibrationError, RoblineError
from robline.geometry import se3
from robline.robot.ik import Configuration

STAGE = "local_map"


@dataclass(frozen=True)
class Look:
    """One planned look: the feature, the camera yaw [rad], the sweep (0-based), the joints
    [rad | m] and the camera TCF commanded [m] (planned where the database has the
    feature), and where the dot is wanted in the image, `offset` (X_v, Y_v) [m]."""

    feature: str
    turn: float
    repeat: int
    q: np.ndarray
    T_m_v: np.ndarray
    via: tuple[np.ndarray, ...] = ()  # joints to pass first (lifted clear of what is in the way)
    offset: tuple[float, float] = (0.0, 0.0)
    depth: float = 0.0  # [m] the camera raised this far over the dot (a defocused look)


def ik(
    robot: Any,
    T: np.ndarray,
    tool: str,
    seed: np.ndarray,
    configuration: Configuration | None,
    what: str = "",
) -> tuple[np.ndarray, Configuration]:
    """Joints [rad | m] and branch putting `tool` at `T` (on `configuration` if given);
    with `what`, an unreachable pose is a CalibrationError naming it."""
    try:
        sol = robot.ik_tcf(T, tool, seed, configuration)
    except RoblineError as exc:
        if not what:
            raise
        raise CalibrationError(f"{STAGE}: {what} cannot be reached: {exc}") from exc
    return np.asarray(sol.q, dtype=float), sol.configuration


def offset_at(
    radius: float, repeat: int, turn: int, turns: int, repeats: int
) -> tuple[float, float]:
    """Where a look wants the dot in the image (X_v, Y_v) [m]: the centre in the first sweep,
    then `radius` from it in directions spread evenly over the later sweeps' looks of a
    feature (one per sweep and yaw)."""
    if repeat == 0 or radius <= 0.0:
        return (0.0, 0.0)
    n = (repeats - 1) * turns
    a = 2.0 * math.pi * ((repeat - 1) * turns + turn) / n
    return (radius * math.cos(a), radius * math.sin(a))


def offset_look(
    robot: Any,
    T_v: np.ndarray,
    o: tuple[float, float],
    cam: str,
    seed: np.ndarray,
    conf: Configuration,
) -> tuple[np.ndarray, tuple[float, float]]:
    """Joints [rad | m] putting the camera so that a dot at `T_v` is seen at `o` [m], and
    the offset used: `o`, else (near the arm's reach or a joint limit) the first reachable of
    -o, o turned by +-90 deg and the centre."""
    x, y = o
    for ox, oy in ((x, y), (-x, -y), (-y, x), (y, -x), (0.0, 0.0)):
        try:
            return ik(robot, T_v @ se3.trans(-ox, -oy, 0.0), cam, seed, conf)[0], (ox, oy)
        except RoblineError:
            if (ox, oy) == (0.0, 0.0):
                raise
    raise AssertionError("unreachable")  # the centre either returns or raises


def route(
    context: StageContext,
    q: np.ndarray,
    T: np.ndarray,
    k: Look,
    q_to: np.ndarray,
    T_to: np.ndarray,
    cam: str,
    conf: Configuration,
    speed: float,
) -> tuple[np.ndarray, ...]:
    """The joints to pass on the way from `q` (the camera at `T`) to look `k` at `q_to`
    (`T_to`): `robline.calibration.moves.lifted_route`, the lifts on the look's branch."""

    def lift_ik(T_up: np.ndarray, seed: np.ndarray, what: str) -> np.ndarray:
        return ik(context.robot, T_up, cam, seed, conf, what)[0]

    what = f"the camera over {k.feature!r} at {math.degrees(k.turn):g} deg"
    return lifted_route(context, q, T, q_to, T_to, lift_ik, speed, what)


def checked(
    looks: list[Look],
    q_approach: np.ndarray,
    T_approach: np.ndarray,
    q_retract: np.ndarray,
    context: StageContext,
    cam: str,
    conf: Configuration,
    speed: float,
) -> list[Look]:
    """The looks, every move of the stage collision-checked (`context.check_path`; none:
    the looks as they are), each with the `route` to it; every move timed on
    `context.clock` when there is one."""
    if context.check_path is None and context.clock is None:
        return looks
    check_chain(context, [(q_approach, f"the approach above {looks[0].feature!r}")], speed)
    out: list[Look] = []
    q, T = q_approach, T_approach
    for k in looks:
        out.append(replace(k, via=route(context, q, T, k, k.q, k.T_m_v, cam, conf, speed)))
        q, T = k.q, k.T_m_v
    check_chain(context, [(q_retract, "the retract")], speed, q)
    return out


__all__ = ["Look", "checked", "ik", "offset_at", "offset_look", "route"]

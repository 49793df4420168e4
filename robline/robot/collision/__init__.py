"""Collision checking of the robot, its tools and held parts against the cell (world.py), with
certified bounds for whole paths (bounds.py, sweep.py)."""

from robline.robot.collision.world import (
    CollisionModelError,
    CollisionReport,
    CollisionWorld,
    PathCollision,
)

__all__ = ["CollisionModelError", "CollisionReport", "CollisionWorld", "PathCollision"]

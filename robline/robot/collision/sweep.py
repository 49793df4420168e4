"""Paths' candidate colliding samples from certified bounds, not an exact check at every sample.

`Sweep.candidates(queries, threshold)` takes one path or many (each its
configurations Q (N, nq), the pairs it may touch, and the bodies as placed and the
pairs checked when it was asked, `PathQuery`) and returns the (path, sample, pair)s
at which the pair may come within `threshold`: at every other sample each pair is
certified farther apart (bounds.py). Only those are checked exactly
(`CollisionWorld.check_path`, `CollisionWorld.certify`). All the paths are bounded
together, every array with the samples as its last, contiguous axis, so the cost
is a few hundred numpy calls for a whole plan, not per path:

1. every joint frame at the samples asked (`JointFrames`), then the points each
   moving body is bounded by (its coarse sphere's centre, its capsule's ends), one
   matrix product per joint (`Bodies.centres`, `Bodies.segments`);
2. conservative advancement over blocks (batch.py): the bounds at each block's
   middle sample, each body grown by how far its joints' largest change within the
   block can move it (`reach.levers`); only a block they do not clear is bounded
   sample by sample;
3. a moving body against a static one, and two moving bodies (near.py): boxes,
   spheres and capsules, then the fine spheres; the static bodies a block meets are
   found by a sweep, not by testing every one.

A pair is cleared where its bound exceeds the threshold the world passes
(`margin + GJK_SLACK + COLLISION_BOUND_SLACK`), the distance under which the
exact check calls it colliding: no colliding sample is passed over, which the
tests prove against the dense check on every shipped task and on random motions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robline.robot.collision.batch import Batch, Candidates, PathQuery
from robline.robot.collision.bodies import Bodies
from robline.robot.collision.near import near_moving, near_static

__all__ = ["Sweep"]


class Sweep(Bodies):
    """The certified bounds of paths against a world's bodies (module docstring)."""

    def candidates(self, queries: Sequence[PathQuery], threshold: float) -> Candidates:
        """The (path, sample, pair)s of `queries` whose bound does not clear `threshold` [m]."""
        empty = np.zeros(0, dtype=int)
        counts = np.array([len(q.Q) for q in queries], dtype=int)
        if not len(queries) or not counts.sum():
            return Candidates(empty, empty, empty)
        b = Batch(queries, counts, len(self.first))
        found = [near_static(self, b, threshold), near_moving(self, b, threshold)]
        fp = np.concatenate([f[0] for f in found])
        fs = np.concatenate([f[1] for f in found])
        fk = np.concatenate([f[2] for f in found])
        order = np.lexsort((fk, fs, fp))
        fp, fs, fk = fp[order], fs[order], fk[order]
        return Candidates(fp, fs - b.starts[fp], fk)

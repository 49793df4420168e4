"""What the certified path check works on: the bodies as placed at one moment, a path to bound,
the samples found, and a batch of paths laid end to end and cut into blocks.

A `Placed` is a snapshot the world takes when a path is asked (`CollisionWorld.
path_state`); a `Batch` lays every path of one `Sweep.candidates` call end to end,
the samples the last, contiguous axis of every array, and cuts each path into
blocks as long as keeps its bodies within `BLOCK_REACH` of where they are at the
block's middle sample (a fast joint move gets short blocks, a slow line long ones).
Units [m], [rad].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["BLOCK", "BLOCK_REACH", "Batch", "Candidates", "PathQuery", "Placed", "ragged"]


@dataclass(frozen=True)
class Placed:
    """Every geometry's bounding volumes as placed at one moment [m]. Moving geometries (rows
    of `Sweep.moving`), in their joint's frame: `points` (G, 3, 3) their coarse centre and
    capsule ends, radii `r` and `cap_r` (G,), `fine` centres and radii; static ones (rows of
    `Sweep.static`), in the base frame: box centres `so`, axes `sR`, half sizes `sh`,
    AABB `slo`, `shi` (3, [3,] S); every placement `place_R`, `place_t` (n, 3, 3), (n, 3);
    `rho`, `cap_rho` (G, nq): how fast [m/rad | 1] a moving geometry's coarse sphere and
    capsule can move per unit of each joint (`reach.levers`); `on`, `enabled`."""

    points: np.ndarray
    r: np.ndarray
    cap_r: np.ndarray
    fine: tuple[tuple[np.ndarray, np.ndarray], ...]
    so: np.ndarray
    sR: np.ndarray
    sh: np.ndarray
    slo: np.ndarray
    shi: np.ndarray
    place_R: np.ndarray
    place_t: np.ndarray
    rho: np.ndarray
    cap_rho: np.ndarray
    #: (K,): the pairs checked (before a path's own ignored ones); (n,): the geometries in use
    on: np.ndarray
    enabled: np.ndarray
    #: `Sweep.never`'s answers for this snapshot, by pair
    never: dict[int, bool] = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class PathQuery:
    """A path to bound: configurations `Q` (N, nq) [rad|m], the bodies as placed and the pairs
    checked when it was asked (`placed.on`), less the pairs it may touch (`ignored`,
    indices)."""

    Q: np.ndarray
    ignored: np.ndarray
    placed: Placed


@dataclass(frozen=True)
class Candidates:
    """(path, sample, pair) triples not cleared, sorted by path then sample; `sample` is the
    sample's index in its own path."""

    path: np.ndarray
    sample: np.ndarray
    pair: np.ndarray

    def starts(self) -> np.ndarray:
        """Where each distinct (path, sample) begins among the triples (they are sorted)."""
        step = (self.path[1:] != self.path[:-1]) | (self.sample[1:] != self.sample[:-1])
        return np.flatnonzero(np.r_[bool(len(self.path)), step])

    def samples_of(self, path: int) -> list[int]:
        """The distinct candidate samples of one path, ascending."""
        return sorted(set(self.sample[self.path == path].tolist()))


def ragged(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(owner, index): for ranges [starts[e], starts[e] + counts[e]), every index in them and
    the range it belongs to, without a Python loop."""
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(counts)), counts)
    offset = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, starts[owner] + offset


#: at most this many samples a block: the bounds are taken at each block's middle sample,
#: each body grown by how far it can move within the block; only a block they do not clear
#: is bounded sample by sample (conservative advancement over steps)
BLOCK = 16
#: a path's blocks are as long as keeps that growth within this [m] (a fast joint move gets
#: short blocks, a slow line long ones)
BLOCK_REACH = 0.03


class Batch:
    """The paths of one `Sweep.candidates` call laid end to end, cut into blocks."""

    def __init__(self, queries: Sequence[PathQuery], counts: np.ndarray, npairs: int) -> None:
        self.Q = np.concatenate([q.Q for q in queries])
        self.starts = np.r_[0, np.cumsum(counts)[:-1]]
        self.snaps: list[Placed] = []  # distinct snapshots; consecutive paths mostly share one
        self.sid = np.empty(len(queries), dtype=int)
        for p, q in enumerate(queries):
            if not self.snaps or self.snaps[-1] is not q.placed:
                self.snaps.append(q.placed)
            self.sid[p] = len(self.snaps) - 1
        self.path_of = np.repeat(np.arange(len(queries)), counts)
        # how fast [m/rad | 1] any moving body of any snapshot moves per unit of each joint
        lever = np.max([s.rho.max(axis=0) for s in self.snaps], axis=0)
        lever = np.where(np.isfinite(lever), lever, 0.0)
        # each path's block length: its fastest step (the bodies' reach per sample) times half
        # a block within BLOCK_REACH
        step = np.zeros(len(self.Q))
        step[1:] = np.abs(np.diff(self.Q, axis=0)) @ lever
        step[self.starts] = 0.0
        fastest = np.maximum.reduceat(step, self.starts)
        length = np.clip(np.floor(2.0 * BLOCK_REACH / np.maximum(fastest, 1e-12)), 1, BLOCK)
        length = length.astype(int)
        self.path_blocks = -(-counts // length)
        self.path_block_start = np.r_[0, np.cumsum(self.path_blocks)[:-1]]
        self.block_path, offset = ragged(np.zeros(len(queries), dtype=int), self.path_blocks)
        self.block_starts = self.starts[self.block_path] + length[self.block_path] * offset
        ends = np.minimum(
            self.block_starts + length[self.block_path], (self.starts + counts)[self.block_path]
        )
        self.block_counts = ends - self.block_starts
        self.keys = (self.block_starts + ends - 1) // 2
        block_of = np.repeat(np.arange(len(self.block_starts)), self.block_counts)
        # (nq, B): each joint's largest change from the block's middle sample
        self.delta = np.maximum.reduceat(
            np.abs(self.Q - self.Q[self.keys[block_of]]), self.block_starts, axis=0
        ).T
        self._stacks: dict[str, np.ndarray] = {}
        path = np.repeat(np.arange(len(queries)), [len(q.ignored) for q in queries])
        keys = path * npairs + np.concatenate([q.ignored for q in queries] + [np.zeros(0, int)])
        self._ignored, self._npairs = np.sort(keys.astype(int)), npairs

    def ignores(self, path: np.ndarray, pair: np.ndarray) -> np.ndarray:
        """Whether each (path, pair) is one the path may touch (its `ignored`)."""
        keys = path * self._npairs + pair
        at = np.searchsorted(self._ignored, keys)
        hit = at < len(self._ignored)
        hit[hit] = self._ignored[at[hit]] == keys[hit]
        return hit

    def stack(self, name: str) -> np.ndarray:
        """One field of every snapshot, stacked along a first axis."""
        if name not in self._stacks:
            self._stacks[name] = np.stack([getattr(s, name) for s in self.snaps])
        return self._stacks[name]

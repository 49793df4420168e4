"""Many straight lines at once: `plan_line_moves` plans each as `plan_line_move` first tries it,
with the IK, the FK and the rate checks of all of them in one vectorised pass.

A task's lines are short (64 samples for a 10 mm approach) and many (24 in the
six-part job), so the fixed cost of each numpy call, not the arithmetic, is
what a line costs: about 90 calls for the IK alone. Here every line is sampled
and its poses built as `plan_line_move` does, then all samples go to one
`solve_batch` (each seeded with its own line's start), one FK of the sample
intervals' midpoints and one set of finite differences, each line's maxima
taken with `reduceat`. Every value is the same floating-point operation on the
same operands as in `plan_line_move`, so a line planned here is the line
planned alone (the tests compare them bit for bit).

A line this pass cannot finish alone is answered None, for the caller to plan
it with `plan_line_move`, which also reports its error: a line on a requested
branch or shorter than `BATCH_MIN` samples (the sequential IK), a sample the
batch cannot solve, a branch change at its end, a joint step that may be a jump,
the TCF off the line between samples (a refinement), a joint rate beyond its
limit (a retiming), or bad input.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robline.errors import TrajectoryError
from robline.robot.ik import IKSolver
from robline.trajectory.check import finite_rates
from robline.trajectory.ik_path import BATCH_MIN, has_batch
from robline.trajectory.line import (
    JUMP_MARGIN,
    LineRequest,
    PreparedLine,
    batch_fk,
    prepare,
)
from robline.trajectory.types import JointTrajectory

__all__ = ["plan_line_moves"]


def plan_line_moves(
    solver: IKSolver, requests: Sequence[LineRequest]
) -> list[JointTrajectory | None]:
    """Each request's line as `plan_line_move` plans it, or None where it needs more than the
    first attempt (module docstring): plan that one with `plan_line_move`."""
    out: list[JointTrajectory | None] = [None] * len(requests)
    lines: list[tuple[int, PreparedLine, np.ndarray, np.ndarray]] = []
    for i, r in enumerate(requests):
        if r.configuration is not None or not has_batch(solver):
            continue
        try:
            ln = prepare(solver, r)
            if isinstance(ln, JointTrajectory):
                out[i] = ln
                continue
            sampled = ln.sample(r.scale, r.dt)
        except TrajectoryError:
            continue  # planned alone, which reports it
        if sampled is not None and len(sampled[0]) >= BATCH_MIN:
            lines.append((i, ln, *sampled))
    if lines:
        for i, traj in zip((i for i, *_ in lines), _batch(solver, lines)):
            out[i] = traj
    return out


def _batch(
    solver: IKSolver, lines: list[tuple[int, PreparedLine, np.ndarray, np.ndarray]]
) -> list[JointTrajectory | None]:
    """The lines' first attempts in one pass; None for a line that fails a check."""
    counts = np.array([len(t) for _, _, t, _ in lines])
    starts = np.r_[0, np.cumsum(counts)[:-1]]
    n, nq = int(counts.sum()), len(lines[0][1].q0)
    t = np.concatenate([t for _, _, t, _ in lines])
    T = np.concatenate([ln.ik.flange_poses(u) for _, ln, _, u in lines])
    q0 = np.array([ln.q0 for _, ln, _, _ in lines])
    first = np.zeros(n, dtype=bool)
    first[starts] = True
    owner = np.repeat(np.arange(len(lines)), counts)  # each sample's line
    b = solver.solve_batch(T[~first], q0[owner[~first]])
    q = np.empty((n, nq))
    q[first], q[~first] = q0, b.q
    good = np.ones(len(lines), dtype=bool)
    good[owner[~first][~b.ok]] = False
    # each line's end on its start's branch (one scalar solve, `LineIK.ends_on_branch`)
    for k, (_, ln, _, _) in enumerate(lines):
        if not good[k]:
            continue
        last = int(starts[k] + counts[k] - 1)
        try:
            good[k] = ln.ik.ends_on_branch(T[last], q[last - 1], q[last], ln.conf0)
        except TrajectoryError:
            good[k] = False
    # intervals within a line: jumps, the TCF between samples
    inner = ~first[1:]  # interval i (samples i, i+1) lies within one line
    h = np.diff(t)
    vel = np.array([ln.vel for _, ln, _, _ in lines])
    step = np.abs(np.diff(q, axis=0)) / (vel[owner[1:]] * (h * JUMP_MARGIN)[:, None])
    jump = inner & (step.max(axis=1) > 1.0)
    good[owner[1:][jump]] = False
    mid = 0.5 * (q[1:] + q[:-1])
    dev = np.zeros(n - 1)
    fk = batch_fk(solver.robot)
    p_e = np.array([ln.p_e for _, ln, _, _ in lines])
    p0_all = np.array([ln.line.p0 for _, ln, _, _ in lines])
    direction_all = np.array([ln.line.direction for _, ln, _, _ in lines])
    length_all = np.array([ln.line.length for _, ln, _, _ in lines])
    for key in np.array(list(dict.fromkeys(map(tuple, p_e.tolist())))):  # one FK per tool point
        sel = np.flatnonzero(inner & (p_e[owner[1:]] == key).all(axis=1))
        if not len(sel):
            continue
        pts = fk.positions(mid[sel], key)
        of = owner[1:][sel]
        p0, direction, length = p0_all[of], direction_all[of], length_all[of]
        d = pts - p0
        along = np.minimum(np.maximum((d * direction).sum(axis=1), 0.0), length)
        d -= along[:, None] * direction
        d *= d
        dev[sel] = np.sqrt(d.sum(axis=1))
    tol = np.array([ln.request.path_tolerance for _, ln, _, _ in lines])
    good[owner[1:][inner & (dev > tol[owner[1:]])]] = False
    acc = np.array([ln.acc for _, ln, _, _ in lines])
    jrk = np.array([ln.jrk for _, ln, _, _ in lines])
    return _finish(lines, t, q, starts, counts, good, owner, (vel, acc, jrk))


def _finish(
    lines: list[tuple[int, PreparedLine, np.ndarray, np.ndarray]],
    t: np.ndarray,
    q: np.ndarray,
    starts: np.ndarray,
    counts: np.ndarray,
    good: np.ndarray,
    owner: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> list[JointTrajectory | None]:
    """Each good line ended at its goal, its rates checked and its derivatives, as
    `PreparedLine.timed` does for one line (None: beyond a limit, a retiming: planned
    alone): the finite differences over all samples at once, those that straddle two lines
    left out, each line's peaks by `reduceat` against its rate `limits` (velocity,
    acceleration, jerk: (lines, nq) each)."""
    n, nq = q.shape
    q = q.copy()
    for k, ((_, ln, _, _), a, c) in enumerate(zip(lines, starts.tolist(), counts.tolist())):
        if good[k]:
            ln.end_at_goal(q[a : a + c])  # its last row, in place
    with np.errstate(divide="ignore", invalid="ignore"):  # across two lines: left out below
        rates = finite_rates(t, q)
    h, d1 = np.diff(t), rates[0]
    ok = good.copy()
    for order, (rate, lim) in enumerate(zip(rates, limits), start=1):  # line.rate_factor
        m = len(rate)
        if not m:
            continue
        peaks = np.zeros((n, nq))  # a row's |rate| where its samples lie in one line
        within = np.flatnonzero(owner[:m] == owner[order : order + m])
        peaks[within] = np.abs(rate[within])
        r = np.maximum.reduceat(peaks, starts, axis=0) / lim  # (lines, nq)
        with np.errstate(divide="ignore", invalid="ignore"):
            ok &= ~((r > 1.0) & (r ** (-1.0 / order) < 1.0)).any(axis=1)
    qd, qdd = np.zeros((n, nq)), np.zeros((n, nq))  # line.derivatives: 0 at each line's ends
    i = np.flatnonzero(owner[:-2] == owner[2:]) + 1  # the samples inside a line
    a_, b_ = h[i - 1][:, None], h[i][:, None]
    qd[i] = (b_ * d1[i - 1] + a_ * d1[i]) / (a_ + b_)
    qdd[i] = rates[1][i - 1]
    return [
        JointTrajectory(
            t[a : a + c].copy(),
            q[a : a + c].copy(),
            qd[a : a + c].copy(),
            qdd[a : a + c].copy(),
            "line",
        )
        if ok[k]
        else None
        for k, (a, c) in enumerate(zip(starts.tolist(), counts.tolist()))
    ]

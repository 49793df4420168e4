"""Pairs of robot bodies that cannot come within a distance anywhere in the joint limits, certified.

Two bodies carried by joints ja and jb of one chain (ja an ancestor of jb) move
relative to each other only through the joints between them, J = (ja, jb]. Over a
box of those joints' values with half widths h_k, no point of b's capsule moves
in a's frame by more than Σ_k h_k ρ_k, where ρ_k bounds its distance from joint
k's axis (revolute; 1 for prismatic): the perpendicular distance of b's capsule
ends from that axis when b rides on joint k, else that of the next joint's
origin plus the chain's lengths beyond it and b's farthest end. The capsules'
distance is 1-Lipschitz in that motion, so a box whose centre has the capsules
farther apart than the threshold plus that sum is certified clear. `never_within`
bisects the joint limits, all the boxes of a level at once, until every box is
clear (True), a centre is within the threshold (False: they may meet), or the
boxes outgrow `MAX_BOXES` (False: not certified; the pair stays checked).

MoveIt's setup assistant disables "never in collision" pairs from random
samples; this is the certified version of that matrix, for the pairs it can
prove. Units [m], [rad].
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from robline.robot.chain import JointFrames, joint_axis
from robline.robot.collision.bounds import capsule_capsule

__all__ = ["MAX_BOXES", "MAX_LEVELS", "chain_of", "levers", "never_within"]

#: at most this many boxes in one level of the bisection
MAX_BOXES = 4096
#: at most this many levels
MAX_LEVELS = 40


def chain_of(model: pin.Model, j: int) -> list[int]:
    """Joint j and its ancestors, outermost first, without the universe."""
    out = []
    while j > 0:
        out.append(j)
        j = int(model.parents[j])
    return out[::-1]


def levers(
    model: pin.Model, path: list[int], points: np.ndarray, radius: float = 0.0
) -> np.ndarray | None:
    """ρ_k [m/rad | 1] for each joint k of `path` (a run of the chain down to the joint that
    carries the body): a bound on how fast any point within `radius` of `points` (P, 3), given
    in the last joint's frame, moves per unit of joint k (module docstring); None if a joint
    is not a 1-dof revolute or prismatic one."""
    far = float(np.linalg.norm(points, axis=1).max()) + radius
    rho = []
    for n, k in enumerate(path):
        axis = joint_axis(model.joints[k])
        if axis is None:
            return None
        kind, a = axis
        if kind == "P":
            rho.append(1.0)
            continue
        if n == len(path) - 1:  # the body rides on joint k: its points' distance from the axis
            perp = points - np.outer(points @ a, a)
            rho.append(float(np.linalg.norm(perp, axis=1).max()) + radius)
            continue
        nxt = model.jointPlacements[path[n + 1]].translation
        beyond = sum(
            float(np.linalg.norm(model.jointPlacements[i].translation)) for i in path[n + 2 :]
        )
        rho.append(float(np.linalg.norm(nxt - (nxt @ a) * a)) + beyond + far)
    return np.array(rho)


def never_within(
    frames: JointFrames,
    ja: int,
    ends_a: np.ndarray,
    ra: float,
    jb: int,
    ends_b: np.ndarray,
    rb: float,
    threshold: float,
) -> bool:
    """True if capsule a (segment `ends_a` (2, 3) in joint ja's frame, radius ra) and capsule b
    (on joint jb) stay farther apart than `threshold` [m] at every configuration within the
    joint limits (certified, module docstring); False if not proven."""
    model = frames.model
    if ja > jb:
        ja, ends_a, ra, jb, ends_b, rb = jb, ends_b, rb, ja, ends_a, ra
    chain_b = chain_of(model, jb)
    if ja != 0 and ja not in chain_b:
        return False  # two branches of a tree: not handled
    path = chain_b[chain_b.index(ja) + 1 :] if ja else chain_b
    rho = levers(model, path, ends_b)
    if rho is None or not path:
        return False
    iq = np.array([int(model.joints[k].idx_q) for k in path])
    lo = np.array(model.lowerPositionLimit, dtype=float)
    hi = np.array(model.upperPositionLimit, dtype=float)
    for n, k in enumerate(path):  # an unlimited revolute joint: one turn covers it
        if not (math.isfinite(lo[iq[n]]) and math.isfinite(hi[iq[n]])):
            if rho[n] == 1.0 and model.joints[k].shortname().startswith("JointModelP"):
                return False  # an unlimited prismatic joint: no box to bisect
            lo[iq[n]], hi[iq[n]] = -math.pi, math.pi
    q_mid = 0.5 * (lo + hi)
    box_lo, box_hi = lo[iq][None, :], hi[iq][None, :]
    for _ in range(MAX_LEVELS):
        centre, half = 0.5 * (box_lo + box_hi), 0.5 * (box_hi - box_lo)
        Q = np.repeat(q_mid[None, :], len(centre), axis=0)
        Q[:, iq] = centre
        R, t = frames.frames(Q)
        A = np.matmul(ends_a, R[ja]) + t[ja][:, None, :]  # (3, 2, C)
        B = np.matmul(ends_b, R[jb]) + t[jb][:, None, :]
        d = capsule_capsule(A[:, 0], A[:, 1], ra, B[:, 0], B[:, 1], rb)
        if (d <= threshold).any():
            return False
        open_ = d - half @ rho <= threshold
        if not open_.any():
            return True
        box_lo, box_hi, half = box_lo[open_], box_hi[open_], half[open_]
        if 2 * len(box_lo) > MAX_BOXES:
            return False
        axis = np.argmax(half * rho, axis=1)  # split each box where its bound is widest
        cut = box_lo[np.arange(len(axis)), axis] + half[np.arange(len(axis)), axis]
        lo2, hi2 = box_lo.copy(), box_hi.copy()
        hi2[np.arange(len(axis)), axis] = cut
        lo2_b = box_lo.copy()
        lo2_b[np.arange(len(axis)), axis] = cut
        box_lo = np.concatenate([lo2, lo2_b])
        box_hi = np.concatenate([hi2, box_hi])
    return False

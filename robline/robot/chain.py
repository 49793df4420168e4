"""Every joint frame `T_m_i` for many configurations at once, vectorised in numpy over them.

A swept collision check (`robline.robot.collision.sweep`) needs each moving body
at each sample of a path. A Python loop over Pinocchio's `forwardKinematics`
costs about 1.5 µs of glue per configuration; this costs about eight numpy calls
per joint for any number of configurations. It reads the kinematic tree from the
robot's Pinocchio model, each joint a 1-dof revolute or prismatic joint about or
along an axis, composed from the universe outwards as Pinocchio does,

    T_m_i(q) = T_m_parent(q) · M_i · J_i(q_i),

with `M_i` the joint's placement in its parent and `J_i` its motion (a rotation
about, or a translation along, its axis). A model with another joint type falls
back to that loop. Checked against Pinocchio's `oMi` in the tests. Units [m], [rad].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["JointFrames", "joint_axis"]

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}

#: one joint: (index, parent, placement rotation transposed or None, placement translation,
#: "R" | "P", unit axis, aligned axis index or -1, the axis's sign, q index)
_Joint = tuple[int, int, np.ndarray | None, np.ndarray, str, np.ndarray, int, float, int]


def joint_axis(jm: pin.JointModel) -> tuple[str, np.ndarray] | None:
    """("R" | "P", unit axis) of a 1-dof revolute / prismatic joint model, else None."""
    short = jm.shortname()
    for kind, prefix in (("R", "JointModelR"), ("P", "JointModelP")):
        if short in (prefix + "X", prefix + "Y", prefix + "Z"):
            return kind, np.array(_AXES[short[-1]])
    if short in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(jm.extract().axis, dtype=float)
        return ("R" if "Revolute" in short else "P"), axis / np.linalg.norm(axis)
    return None


class JointFrames:
    """`frames(Q)`: rotations (njoints, 3, 3, N) and origins (njoints, 3, N) [m] of every
    joint frame of `model` in the universe frame m, for configurations Q (N, nq); joint 0
    is the universe itself (identity). The samples are the last, contiguous axis: every
    numpy call then runs over rows of N values (several times faster than (N, 3, 3)
    stacks at a few hundred samples)."""

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.njoints = int(model.njoints)
        joints: list[_Joint] = []
        readable = True
        for i in range(1, model.njoints):
            jm = model.joints[i]
            axis = joint_axis(jm)
            if axis is None or jm.nq != 1:
                readable = False
                break
            kind, a = axis
            k = int(np.argmax(np.abs(a)))
            aligned = k if abs(abs(a[k]) - 1.0) < 1e-15 else -1
            M = model.jointPlacements[i]
            joints.append(
                (
                    i,
                    int(model.parents[i]),
                    # applied as MRᵀ @ (rows of the parent's axes); None: the identity
                    None if np.array_equal(M.rotation, np.eye(3)) else M.rotation.T.copy(),
                    M.translation.copy(),
                    kind,
                    a,
                    aligned,
                    float(np.sign(a[k])),
                    int(jm.idx_q),
                )
            )
        self._joints: list[_Joint] | None = joints if readable else None
        self._data = model.createData()

    @property
    def vectorised(self) -> bool:
        """False when the model has a joint this class does not read (the loop is used)."""
        return self._joints is not None

    def frames(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R, t): every joint frame's rotation (njoints, 3, 3, N) and origin (njoints, 3, N)
        [m] in the universe frame, for configurations `Q` (N, nq) [rad|m]."""
        Q = np.asarray(Q, dtype=float).reshape(-1, self.model.nq)
        n = len(Q)
        R = np.empty((self.njoints, 3, 3, n))
        t = np.empty((self.njoints, 3, n))
        R[0] = np.eye(3)[:, :, None]
        t[0] = 0.0
        if self._joints is None:
            return self._loop(Q, R, t)
        qT = Q.T
        for i, parent, MRt, Mt, kind, a, aligned, sign, iq in self._joints:
            Rp = R[parent]  # (3, 3, N): row r of every sample's matrix is Rp[r] (3, N)
            A = Rp if MRt is None else np.matmul(MRt, Rp)  # rows of Rp·MR, before the motion
            np.add(t[parent], Mt @ Rp, out=t[i])  # Mt @ Rp[r] = (Rp·Mt)[r]
            v = qT[iq]
            if kind == "P":
                t[i] += (a @ A) * v
                R[i] = A
                continue
            c, s = np.cos(v), np.sin(v)
            Ri = R[i]
            if aligned < 0:  # Rodrigues: Rot(a, v) = c I + s [a]x + (1 - c) a aᵀ
                K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
                rot = c * np.eye(3)[:, :, None] + s * K[:, :, None]
                rot += (1.0 - c) * np.outer(a, a)[:, :, None]
                for col in range(3):  # (A rot)[:, col] = Σ_b A[:, b] rot[b, col]
                    Ri[:, col] = (
                        A[:, 0] * rot[0, col] + A[:, 1] * rot[1, col] + A[:, 2] * rot[2, col]
                    )
                continue
            if sign < 0.0:
                s = -s
            # a rotation about axis k turns the two other columns: (u, w) = (k+1, k+2) mod 3
            u, w = (aligned + 1) % 3, (aligned + 2) % 3
            Au, Aw = A[:, u], A[:, w]
            Ri[:, aligned] = A[:, aligned]
            np.multiply(Au, c, out=Ri[:, u])
            Ri[:, u] += Aw * s
            np.multiply(Aw, c, out=Ri[:, w])
            Ri[:, w] -= Au * s
        return R, t

    def _loop(self, Q: np.ndarray, R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio's forward kinematics sample by sample (any joint type)."""
        for n, q in enumerate(Q):
            pin.forwardKinematics(self.model, self._data, q)
            for i in range(1, self.njoints):
                M = self._data.oMi[i]
                R[i, :, :, n] = M.rotation
                t[i, :, n] = M.translation
        return R, t

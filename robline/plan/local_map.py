"""A region's local error map: the robot's planar flange error as a smooth function of
where the flange is, and its use to pre-correct a command (pure maths; the fit is
`robline.calibration.local_fit`).

Measurement equation. Frames: m the robot base, e the flange (last joint frame), v the
camera's vision frame (its TCF, object plane z = 0), a feature dot fixed in m at p_i
(where the database has it). At reading k the controller reports joints q_k and the
NOMINAL model gives T_m_e(q_k) = (R_k, p_k). The true flange is the nominal one perturbed
in the base plane by delta = (dx, dy, dtheta) [m, m, rad], turned about the base Z axis
through the flange origin:

    T_m_e_true = (Rz(dtheta) R_k, p_k + (dx, dy, 0))                                (1)

The camera's TCF T_e_v = (R_e_v, p_e_v) is calibrated, but only to a few tenths of a mm
on a robot with errors (its stage absorbs the robot's error over its own set-up): its
true lever is p_e_v + eps, eps = (eps_x, eps_y, 0) [m] in e, unknown. The camera reports
the dot at v_k = (X, Y, 0) [m] in v; its TCF is T_m_e_true (T_e_v + eps) and the dot is
fixed in m, so

    p_i = Rz(dtheta) R_k (R_e_v v_k + p_e_v + eps) + p_k + (dx, dy, 0).              (2)

With the lever arm a_k = R_k (R_e_v v_k + p_e_v) (flange to the seen point, base axes),
b_k = R_k eps, and the miss the nominal model leaves, r_k = (p_i - p_k - a_k)_xy, (2) is,
exactly in x, y,

    r_k = (dx, dy) + Rz(dtheta) (a_k + b_k) - a_k
        ~ (dx - a_ky dtheta + b_kx,  dy + a_kx dtheta + b_ky).                       (3)

dtheta enters only through the lever arm. Seen from one camera yaw, a_k is about the same
at every feature and dtheta looks like a constant shift; yaws differing by a turn alpha
change a_k by 2 sin(alpha/2) |a|, which separates them. But a CONSTANT dtheta turns the
lever exactly as an eps normal to it does (R_k turns with the yaw, as a_k does): the two
cannot be told apart with the camera alone. With `lever` on (the default of the stage) the
fit takes eps and leaves out the constant of dtheta: the map's dtheta is then the change of
the flange's yaw over the region from its origin, relative to the yaw the tools were
calibrated with (a SCARA's yaw error is constant: all of it was absorbed by the TCF
stages), and eps corrects the camera's lever in this region (`tcf` of the model; it
applies to the camera only). With `lever` off, T_e_v is trusted and dtheta keeps its
constant: the camera's lever error, over |p_e_v|, shows up as a turn of the flange that
other tools would follow wrongly. Either way the camera's own compensation is the same.

The field. delta = (phi(u) . c_x, phi(u) . c_y, psi(u) . c_theta), u = (s - origin) / scale,
phi and psi monomials of total degree <= `xy_degree` / `theta_degree` in u (order 1, x,
y, x^2, xy, y^2, x^3, ...; psi without its constant when `lever` is on), s the map's
coordinates of the nominal configuration: `xy`, the flange position (x, y) [m] in the base
frame (scale 0.1 m), or `joints`, the two joints nearest the base (`ARM_JOINTS`: a SCARA's
shoulder and elbow, which place the flange in the plane) [rad] (scale 0.3 rad). Both are
smooth functions of where the flange is (on one arm branch). The error is smooth in the
joints (sines and cosines of them): near the arm's reach, where the joints change fast
with the position, a low-degree polynomial in the joints holds far better than one in
x, y (on the virtual SCARA's part board, 0.0002 against 0.014 mm RMS for cubics, no noise).

Use: `predict(model, T_m_e, q)` is delta at a nominal configuration (q: its joints, needed
by a joint map); `perturb` is (1); `compensate(model, T_m_tcf_goal, T_e_tcf, solve, tool)`
the command whose true TCF lands on the goal: the fixed point of T_cmd = unperturb(T_goal,
delta(T_cmd)); each iteration shrinks the error by the map's gradient (~0.005), so two
leave ~10 nm of a 1 mm correction; a
joint map needs `solve`, the nominal IK of a TCF pose on the map's branch.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from robline.errors import RoblineError
from robline.geometry import se3

KIND, VERSION = "local_map", 1  #: the `kind` and `version` of a stored model
COORDINATES = ("xy", "joints")
#: unit of the polynomial variable u by coordinates [m | rad]
SCALES = {"xy": 0.1, "joints": 0.3}
ARM_JOINTS = (0, 1)  #: the joints of the `joints` coordinates (model order)
COMPENSATE_ITERATIONS = 2


class LocalMapError(RoblineError):
    """A local map cannot be fitted (too few readings, a degenerate set) or a stored model
    is malformed; the message says which and what to do."""


def exponents(degree: int, constant: bool = True) -> list[tuple[int, int]]:
    """Monomial exponents (i, j) of x^i y^j with i + j <= degree, by degree, then x first
    (without (0, 0) unless `constant`)."""
    return [(d - j, j) for d in range(0 if constant else 1, degree + 1) for j in range(d + 1)]


def basis(u: np.ndarray, degree: int, constant: bool = True) -> np.ndarray:
    """(N, n) monomials of `u` (N, 2) up to `degree`."""
    u = np.atleast_2d(u)
    cols = [u[:, 0] ** i * u[:, 1] ** j for i, j in exponents(degree, constant)]
    return np.stack(cols, axis=1) if cols else np.zeros((len(u), 0))


@dataclass(frozen=True)
class LocalMap:
    """delta(s) of the module docstring: coefficients [m | rad] on monomials of u; `tcf`
    the lever correction eps (x, y) [m] in e of the camera that made it, by tool name."""

    model: str
    coordinates: str  # "xy" | "joints"
    xy_degree: int
    theta_degree: int
    theta_constant: bool  # False: the map was fitted with the camera's lever (eps)
    origin: tuple[float, float]  # [m] in the base frame m, or [rad] (joints)
    scale: float  # [m | rad]
    dx: tuple[float, ...]
    dy: tuple[float, ...]
    dtheta: tuple[float, ...]
    tcf: dict[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def parameters(self) -> int:
        return len(self.dx) + len(self.dy) + len(self.dtheta) + 2 * len(self.tcf)

    def coords(self, p_xy: np.ndarray, q: np.ndarray | None) -> np.ndarray:
        """The map's coordinates of configurations: flange positions p_xy (N, 2) [m] or
        the arm joints of q (N, nq) [rad]."""
        if self.coordinates == "xy":
            return np.atleast_2d(np.asarray(p_xy, dtype=float))[:, :2]
        if q is None:
            raise LocalMapError(f"a {self.model} map needs the joints of the configuration")
        return np.atleast_2d(np.asarray(q, dtype=float))[:, list(ARM_JOINTS)]

    def delta(self, s: Sequence[float] | np.ndarray) -> np.ndarray:
        """(dx, dy, dtheta) [m, m, rad] at coordinates s (2,) or (N, 2) (`coords`)."""
        p = np.asarray(s, dtype=float)
        u = (np.atleast_2d(p)[:, :2] - np.asarray(self.origin)) / self.scale
        B = basis(u, self.xy_degree)
        C = basis(u, self.theta_degree, self.theta_constant)
        out = np.stack([B @ np.asarray(self.dx), B @ np.asarray(self.dy),
                        C @ np.asarray(self.dtheta)], axis=1)
        return out[0] if p.ndim == 1 else out

    @cached_property
    def _terms(self) -> tuple[list[tuple[int, int, float, float]], list[tuple[int, int, float]]]:
        xy = [(i, j, cx, cy) for (i, j), cx, cy in zip(exponents(self.xy_degree), self.dx, self.dy)]
        th = [(i, j, c) for (i, j), c in
              zip(exponents(self.theta_degree, self.theta_constant), self.dtheta)]
        return xy, th

    def delta_at(self, s0: float, s1: float) -> tuple[float, float, float]:
        """`delta` at one point (s0, s1), in scalar arithmetic (the planner's inner loop)."""
        u, v = (s0 - self.origin[0]) / self.scale, (s1 - self.origin[1]) / self.scale
        dx = dy = dt = 0.0
        xy, th = self._terms
        for i, j, cx, cy in xy:
            m = u ** i * v ** j
            dx += cx * m
            dy += cy * m
        for i, j, c in th:
            dt += c * u ** i * v ** j
        return dx, dy, dt

    def to_json(self) -> dict[str, Any]:
        """The JSON form the cell database stores (units m, rad; base frame m)."""
        return {"kind": KIND, "version": VERSION, "model": self.model,
                "coordinates": self.coordinates, "arm_joints": list(ARM_JOINTS),
                "xy_degree": self.xy_degree, "theta_degree": self.theta_degree,
                "theta_constant": self.theta_constant, "origin": list(self.origin),
                "scale": self.scale, "dx": list(self.dx), "dy": list(self.dy),
                "dtheta": list(self.dtheta), "tcf": {k: list(v) for k, v in self.tcf.items()},
                "frame": "base", "units": "m, rad"}

    @classmethod
    def from_json(cls, d: Mapping[str, Any], where: str = "a region model") -> LocalMap:
        """Read a stored model; LocalMapError naming `where` and what is wrong."""
        def bad(why: str) -> LocalMapError:
            return LocalMapError(f"{where}: not a usable local map ({why}); remap the region "
                                 "with the local_map stage")
        if not isinstance(d, Mapping) or d.get("kind") != KIND:
            raise bad(f"kind {d.get('kind') if isinstance(d, Mapping) else d!r}, expected {KIND!r}")
        if d.get("version") != VERSION:
            raise bad(f"version {d.get('version')!r}, this robline reads {VERSION}")
        try:
            coordinates = str(d["coordinates"])
            if coordinates not in COORDINATES or list(d["arm_joints"]) != list(ARM_JOINTS):
                raise ValueError(f"coordinates {coordinates!r} on joints {d['arm_joints']}")
            lm = cls(str(d["model"]), coordinates, int(d["xy_degree"]), int(d["theta_degree"]),
                     bool(d["theta_constant"]), (float(d["origin"][0]), float(d["origin"][1])),
                     float(d["scale"]), tuple(float(v) for v in d["dx"]),
                     tuple(float(v) for v in d["dy"]), tuple(float(v) for v in d["dtheta"]),
                     {str(k): (float(v[0]), float(v[1])) for k, v in d["tcf"].items()})
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise bad(f"{type(exc).__name__}: {exc}") from None
        nx, nt = lm.xy_degree, lm.theta_degree
        if min(nx, nt) < 0:
            raise bad(f"negative degree {nx}, {nt}")
        n, m = len(exponents(nx)), len(exponents(nt, lm.theta_constant))
        if len(lm.dx) != n or len(lm.dy) != n or len(lm.dtheta) != m:
            raise bad(f"degrees {nx}, {nt} need {n}, {n}, {m} coefficients")
        values = [*lm.origin, lm.scale, *lm.dx, *lm.dy, *lm.dtheta,
                  *(x for v in lm.tcf.values() for x in v)]
        if not all(math.isfinite(v) for v in values) or lm.scale <= 0:
            raise bad("a value is not finite, or the scale is not positive")
        return lm


def as_map(model: LocalMap | Mapping[str, Any]) -> LocalMap:
    """A `LocalMap` from itself or its stored JSON."""
    return model if isinstance(model, LocalMap) else LocalMap.from_json(model)


def predict(model: LocalMap | Mapping[str, Any], T_m_e: np.ndarray,
            q: np.ndarray | None = None) -> np.ndarray:
    """delta = (dx, dy, dtheta) [m, m, rad] at the nominal flange pose `T_m_e` (joints `q`
    [rad | m], needed by a joint map)."""
    lm = as_map(model)
    return lm.delta(lm.coords(np.asarray(T_m_e)[:2, 3], q)[0])


def perturb(T_m_e: np.ndarray, delta: Sequence[float]) -> np.ndarray:
    """Eq. (1): the true flange pose for the nominal one and its error delta."""
    T = np.array(T_m_e, dtype=float)
    T[:3, :3] = se3.rot_z(float(delta[2])) @ T[:3, :3]
    T[0, 3] += delta[0]
    T[1, 3] += delta[1]
    return T


def unperturb(T_m_e_true: np.ndarray, delta: Sequence[float]) -> np.ndarray:
    """The inverse of `perturb`: the nominal pose whose true pose is `T_m_e_true` (eq. 1
    turns about the flange origin and shifts independently: undo both)."""
    return perturb(T_m_e_true, (-float(delta[0]), -float(delta[1]), -float(delta[2])))


def compensate_q(model: LocalMap | Mapping[str, Any], T_m_tcf_goal: np.ndarray,
                 T_e_tcf: np.ndarray, solve: Callable[[np.ndarray], np.ndarray] | None = None,
                 tool: str | None = None, iterations: int = COMPENSATE_ITERATIONS,
                 q_goal: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """The TCF pose to command so that the TRUE TCF of `tool` (TCF `T_e_tcf` as the database
    has it) lands on `T_m_tcf_goal` [m], the joints `solve` gives for it (None without
    `solve`) and delta there. `solve(T_m_tcf) -> q` is the nominal IK of the tool on the
    map's branch (`q_goal`: its answer for the goal, if known); an xy map does without it.
    The map's lever correction applies if `tool` is the camera that made it."""
    lm = as_map(model)
    if lm.coordinates == "joints" and solve is None:
        raise LocalMapError(f"compensating with a {lm.model} map needs the IK (`solve`)")
    T_e_true = np.asarray(T_e_tcf, dtype=float)
    if tool is not None and tool in lm.tcf:
        ex, ey = lm.tcf[tool]
        T_e_true = se3.trans(ex, ey, 0.0) @ T_e_true
    goal = np.asarray(T_m_tcf_goal, dtype=float) @ se3.inv(T_e_true)  # the true flange wanted
    cmd = goal
    q = q_goal if q_goal is not None or solve is None else solve(T_m_tcf_goal)
    delta: tuple[float, float, float] = (0.0, 0.0, 0.0)
    j0, j1 = ARM_JOINTS
    for _ in range(iterations):
        if lm.coordinates == "xy":
            delta = lm.delta_at(float(cmd[0, 3]), float(cmd[1, 3]))
        else:
            assert q is not None
            delta = lm.delta_at(float(q[j0]), float(q[j1]))
        cmd = unperturb(goal, delta)
        if solve is not None:
            q = solve(cmd @ T_e_tcf)
    return cmd @ T_e_tcf, q, np.array(delta)


def compensate(model: LocalMap | Mapping[str, Any], T_m_tcf_goal: np.ndarray,
               T_e_tcf: np.ndarray, solve: Callable[[np.ndarray], np.ndarray] | None = None,
               tool: str | None = None, iterations: int = COMPENSATE_ITERATIONS) -> np.ndarray:
    """The TCF pose to command so that the TRUE TCF of `tool` lands on `T_m_tcf_goal` [m]
    (`compensate_q` without the joints)."""
    return compensate_q(model, T_m_tcf_goal, T_e_tcf, solve, tool, iterations)[0]


__all__ = ["ARM_JOINTS", "COORDINATES", "LocalMap", "LocalMapError", "SCALES", "as_map",
           "basis", "compensate", "compensate_q", "exponents", "perturb", "predict",
           "unperturb"]

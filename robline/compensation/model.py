"""A region's local error map: the robot's planar flange error as a smooth function of
where the flange is, and its use to pre-correct a command (pure maths; the fit is
`robline.calibration.local_map.fit`).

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
`harmonic` is the SCARA's own first-order error in its joints q1, q2 (shoulder, elbow):
every joint placement's offset in the plane turns with the joints before it and every
zero offset turns what follows about its axis, so

    (dx, dy) = c + Rz(q1) a + Rz(q1 + q2) b                                           (5)

with c, a, b vectors in the plane (`dx` = (c_x, a_x, b_x), `dy` = (c_y, a_y, b_y)): 6
parameters where a joint cubic has 20; dtheta is constant for parallel axes (nothing left
with `lever` on: theta_degree 0). Its noise at a point is correspondingly smaller.

The tilt. (1) holds at the map's plane, the height z0 [m] (base frame) of the board features
it was measured on. The quill's axis is not exactly along the base Z (its joints' axes
tilt by a few 0.01 deg): raising the flange by dz along it moves it sideways by dz (tx, ty),
a few um per mm, differently over the region. A camera focused on a dot at height z sees
it through a flange raised by z - z0 over the plane's looks: its (dx, dy) there is

    (dx, dy)(s, z) = (dx, dy)(s) + (z - z0) (tx, ty)(s)                               (4)

(tx, ty) = (tau(u) . c_tx, tau(u) . c_ty), tau the monomials of degree <= `tilt_degree`
(-1: no tilt term). It is fitted from features raised above the plane (a dot on a gauge
post of known height); without them the map has none (a 20 mm tall part located by its
top face then carries 20 mm times the tilt, up to 0.06 mm on the virtual SCARA). The model
is that of a flange turned about a horizontal axis: every point of the tool at height z
moves by (4), so a goal is corrected at the height of the point that must land (the TCF,
or the origin of the part the tool picks or places: `map_use.compensate_q`'s `height`).

The lean. The camera sees the board at its own lever: its TCF lies l_c below the flange
(along the flange's Z). Every tilt of the flange's axis from the board's normal (the quill's
tilt and the wrist axis's, which turns with the arm) moves a point l below the flange by
l times that tilt, so a point at another lever is off by (l - l_c) (kx, ky)(s) more than the
map says at its height:

    (dx, dy)(s, z, l) = (dx, dy)(s, z) + (l - l_c) (kx, ky)(s)                        (6)

A part held by the vacuum is a point of the flange's rigid body from its pick to its place:
its origin, 16 mm nearer the flange than the camera's TCF for a 4 mm chip, lands off by
16 mm (k(place) - Rz(turn) k(pick)) when the wrist turns between them (about 20 um on the
virtual SCARA for 1 mrad of wrist tilt), unless both are corrected by (6). (kx, ky) =
(lambda(u) . c_kx, lambda(u) . c_ky) of degree `lean_degree` (-1: none) is fitted from
defocused looks: the camera raised by d straight up over a board dot sees it d farther
along its (leaning) axis, off by d (kx, ky) (the quill's part of it included: it is raised
along the quill). `lever` is l_c [m] (0 with no lean term).

The camera's yaw. The camera's TCF stage fixes the yaw of its vision frame v only to about
0.05-0.4 deg on a robot with errors (its 8 mm move is turned by the robot's error gradient).
The dot's reading v_k is then turned by psi: the true lever is R_k (R_e_v Rz(psi) v_k +
p_e_v + eps), so eq. (3) gains (Rz(psi) - I) w_k, w_k = (R_k R_e_v v_k)_xy the seen offset in
base axes. Looks with the dot at the image centre see w_k = the flange's error, a smooth field
of the configuration that psi only turns (a harmonic field stays harmonic): psi is then not
observable, and a map of a 3 mm error read 0.4 deg askew is 0.02 mm off everywhere. Looks
that put the dot at known offsets in the image (`local_map`'s `offset`) separate it: psi
is fitted with the rest (`tcf` then holds (eps_x, eps_y, psi) for the camera) and the
camera is compensated with its vision frame turned by psi (`camera_tcf`).

The camera's lever. eps belongs to the camera, not to a region, but a map that fits it
also takes in the turn of its board: a board placed by hand lies up to half a degree
turned on the table, and the features' turn is a constant dtheta, which eps mimics (0.5
deg over the SCARA camera's 99 mm lever is 0.86 mm of eps). Two maps that each fit eps
would each hold their own board's turn in it, and a part picked on one board and placed on
the other would land off by the difference of the turns times the lever of the part.
So only the first map of a camera fits eps (`lever_from` None); every later region's map
takes that eps as known (`robline.calibration.local_map.plan.shared_camera`, `fit`'s
`Lever`) and fits the constant of dtheta after all: its board's turn relative to the
first board (`lever_from` names the region). The first board's own turn stays
unobservable with the camera alone (it turns the lever exactly as eps does); it enters
every region's map alike, through the one eps, so a part picked on one board and placed on
another is off its hole by the boards' relative turn only, which the later maps hold.

The camera's tilt. The camera's optical axis is not exactly the flange's Z (a camera
mounted a few tenths of a degree askew): a look raised by d sees the dot d (tx, ty) along
the flange's X, Y axes farther off, a shift that turns with the flange where the lean's
(fixed in the base) does not. With defocused looks at two yaws or more
(`robline.calibration.local_map.fit.sees_camera_tilt`) the fit takes it with the lean
(`camera_tilt`, (tx, ty) [rad] in e); otherwise it would read as a lean (about 6 mrad of an
affine lean on the virtual SCARA, which a held part's lever then follows wrongly). The
camera only works in focus, where the tilt moves nothing: it is the lean's nuisance, not a
correction of any command.

The kinematic map. A polynomial field needs many coefficients where the error changes
fast over a board (a six-axis arm's wrist turns with the arm: a joint cubic, 24 parameters
from 8-11 features, on the virtual UR5), and each coefficient carries the readings' noise
into every corrected goal. The robot's error is no arbitrary field, though: it is the
first-order effect of a few dozen kinematic parameters delta (`robline.robot.error_jacobian`:
each joint's offset, placement shift and tilts), xi(q) = G(q) delta, which moves a point P of
the flange's body by v + w x P and turns the flange about Z by w_z: position, yaw, the lean
and the quill's tilt in one model, at any joints (a wrist yaw the map never looked from
included). The map is then (to first order in w0)

    delta_P(q) = c + (Rz(t) - I) (P - o) + w0 z x (P - p) + v(q) + w(q) x P,
    dtheta = t + w0 + w_z(q)                                                          (7)

c (2) and t the board's shift and turn about the map's origin o (a board placed by hand:
free, not part of the robot), w0 a constant turn of the flange about its own axis (through
p, the flange's origin), delta (`kinematic`) fitted by ridge regression toward zero
(`robline.calibration.local_map.kinematic`): most of its parameters are not separately
observable over one board, and the penalty, chosen by the data, keeps only what the
readings determine. The readings are (7) at the seen point (the dot, at its height: a
defocused look's lever reaches the dot through the camera's axis), with eps, psi and the
camera's tilt as above; no tilt or lean term (the twist carries both). A constant turn of
the flange about its axis turns the camera's lever exactly as eps does: the first map takes
it in eps (w0 = 0), which is right for every tool whose TCF was calibrated under that turn,
and each later map, with eps shared, fits w0: the turn of its region's flange relative to
the first's, which every tool follows (the kinematic parameters that mimic it, the last
joint's offset, would otherwise take it only as far as their penalty allows). A later map
also refits the first map's looks with its own (`robline.calibration.local_map.joint`): one
robot, one delta, each board its c and t. A goal is corrected for the point that must land
(`kinematic_delta`): (7) there, as a shift and turn of the flange. The stage offers this map
when asked (`models: all`): on the UR5 it is the better map, on the SCARA `joint_harmonic`
(eq. 5) places the parts better although the kinematic map wins the camera's
leave-one-out (benchmarks/README.md, Kinematic local maps).

Use (`robline.compensation.correct`): the prediction at a point, eq. (1)'s perturbation and the
compensated command.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from robline.compensation.basis import basis, exponents, xy_design, xy_terms
from robline.errors import LocalMapError
from robline.geometry import se3

KIND, VERSION = "local_map", 5  #: the `kind` and `version` of a stored model
#: the versions `from_json` reads (1: without the tilt term; 1, 2: no camera yaw in `tcf`;
#: 1-3: no camera tilt; 1-4: no kinematic maps)
READS = (1, 2, 3, 4, 5)
COORDINATES = ("xy", "joints", "harmonic", "kinematic")
#: unit of the polynomial variable u by coordinates [m | rad]
SCALES = {"xy": 0.1, "joints": 0.3, "harmonic": 0.3, "kinematic": 0.1}
ARM_JOINTS = (0, 1)  #: the joints of the `joints` coordinates (model order)


@dataclass(frozen=True)
class LocalMap:
    """delta(s) of the module docstring: coefficients [m | rad] on monomials of u; `tcf`
    the lever correction eps (x, y) [m] in e of the camera that made it, by tool name, and
    its yaw psi [rad] (third value; absent: not fitted)."""

    model: str
    coordinates: str  # "xy" | "joints" | "harmonic"
    xy_degree: int
    theta_degree: int
    theta_constant: bool  # False: the map was fitted with the camera's lever (eps)
    origin: tuple[float, float]  # [m] in the base frame m, or [rad] (joints)
    scale: float  # [m | rad]
    dx: tuple[float, ...]
    dy: tuple[float, ...]
    dtheta: tuple[float, ...]
    tcf: dict[str, tuple[float, ...]] = field(default_factory=dict)
    tilt_degree: int = -1  # -1: no tilt term (eq. 4)
    height: float = 0.0  # z0: the map's plane [m] in the base frame
    tx: tuple[float, ...] = ()  # [m/m] on monomials of degree <= tilt_degree
    ty: tuple[float, ...] = ()
    lean_degree: int = -1  # -1: no lean term (eq. 6)
    lever: float = 0.0  # l_c: the camera's TCF below the flange [m]
    kx: tuple[float, ...] = ()  # [m/m] on monomials of degree <= lean_degree
    ky: tuple[float, ...] = ()
    #: the camera's optical axis tilted from the flange's Z [rad] (x, y in the flange frame e),
    #: seen by the defocused looks at several yaws; () not fitted. The camera only ever
    #: works in focus, so it is the lean's nuisance, not a correction of the camera
    camera_tilt: tuple[float, ...] = ()
    #: a kinematic map's parameter errors delta [rad | m] (`robline.robot.error_jacobian`
    #: order) of the robot named `robot`; () for a polynomial map
    kinematic: tuple[float, ...] = ()
    robot: str = ""
    #: a kinematic map's effective parameter count (the ridge's trace; 0: not one)
    dof: float = 0.0
    #: a kinematic map's constant turn of the flange about its own axis w0 [rad] (eq. 7),
    #: fitted where the camera's lever is shared (otherwise the lever holds it)
    flange_turn: float = 0.0

    @property
    def parameters(self) -> int:
        return (
            len(self.dx)
            + len(self.dy)
            + len(self.dtheta)
            + sum(map(len, self.tcf.values()))
            + len(self.tx)
            + len(self.ty)
            + len(self.kx)
            + len(self.ky)
            + len(self.camera_tilt)
            + len(self.kinematic)
        )

    def camera_tcf(self, tool: str | None, T_e_tcf: np.ndarray) -> np.ndarray:
        """`tool`'s TCF [m] as this map has it: the database's `T_e_tcf` with the map's
        lever correction eps and yaw psi if `tool` is the camera that made it (else as is)."""
        T = np.array(T_e_tcf, dtype=float)
        corr = self.tcf.get(tool or "")
        if corr is None:
            return T
        T[:2, 3] += corr[:2]
        if len(corr) > 2:
            T[:3, :3] = T[:3, :3] @ se3.rot_z(float(corr[2]))
        return T

    def _slope(
        self,
        s: Sequence[float] | np.ndarray,
        degree: int,
        cx: tuple[float, ...],
        cy: tuple[float, ...],
    ) -> np.ndarray:
        p = np.asarray(s, dtype=float)
        u = (np.atleast_2d(p)[:, :2] - np.asarray(self.origin)) / self.scale
        if degree < 0:
            out = np.zeros((len(u), 2))
        else:
            T = basis(u, degree)
            out = np.stack([T @ np.asarray(cx), T @ np.asarray(cy)], axis=1)
        return out[0] if p.ndim == 1 else out

    def tilt(self, s: Sequence[float] | np.ndarray) -> np.ndarray:
        """(tx, ty) [m/m] of eq. (4) at coordinates s (2,) or (N, 2); zeros without a tilt."""
        return self._slope(s, self.tilt_degree, self.tx, self.ty)

    def lean(self, s: Sequence[float] | np.ndarray) -> np.ndarray:
        """(kx, ky) [m/m] of eq. (6) at coordinates s (2,) or (N, 2); zeros without a lean."""
        return self._slope(s, self.lean_degree, self.kx, self.ky)

    def coords(self, p_xy: np.ndarray, q: np.ndarray | None) -> np.ndarray:
        """The map's coordinates of configurations: flange positions p_xy (N, 2) [m] or
        the arm joints of q (N, nq) [rad]."""
        if self.coordinates in ("xy", "kinematic"):
            return np.atleast_2d(np.asarray(p_xy, dtype=float))[:, :2]
        if q is None:
            raise LocalMapError(f"a {self.model} map needs the joints of the configuration")
        return np.atleast_2d(np.asarray(q, dtype=float))[:, list(ARM_JOINTS)]

    def delta(self, s: Sequence[float] | np.ndarray) -> np.ndarray:
        """(dx, dy, dtheta) [m, m, rad] at coordinates s (2,) or (N, 2) (`coords`)."""
        p = np.asarray(s, dtype=float)
        if self.coordinates == "kinematic":  # the board's part only: kinematic_delta
            out = np.array([self._board(float(x), float(y)) for x, y in np.atleast_2d(p)[:, :2]])
            return out[0] if p.ndim == 1 else out
        u = (np.atleast_2d(p)[:, :2] - np.asarray(self.origin)) / self.scale
        Jx, Jy = xy_design(self.coordinates, np.atleast_2d(p)[:, :2], u, self.xy_degree)
        c = np.concatenate([self.dx, self.dy])
        C = basis(u, self.theta_degree, self.theta_constant)
        out = np.stack([Jx @ c, Jy @ c, C @ np.asarray(self.dtheta)], axis=1)
        return out[0] if p.ndim == 1 else out

    def _board(self, x: float, y: float) -> tuple[float, float, float]:
        """A kinematic map's board term at the flange (x, y) [m]: the shift c and the turn t
        about the origin o of eq. (7), and the flange's own turn w0, as eq. (1)'s (dx, dy,
        dtheta) of the flange."""
        t = float(self.dtheta[0]) if self.dtheta else 0.0
        c, n = math.cos(t) - 1.0, math.sin(t)
        ux, uy = x - self.origin[0], y - self.origin[1]
        return (
            self.dx[0] + c * ux - n * uy,
            self.dy[0] + n * ux + c * uy,
            t + self.flange_turn,
        )

    def kinematic_delta(
        self, G: np.ndarray, T_m_e: np.ndarray, point_e: Sequence[float] | np.ndarray
    ) -> tuple[float, float, float]:
        """A kinematic map's delta (eq. 1's flange perturbation) at the nominal flange
        `T_m_e` whose error twists are `G` (6, n) (`ErrorJacobian.twists` at its joints),
        exact for the point `point_e` [m] of the flange's body (in e: the point that must
        land): eq. (7) there, as a shift of the flange and a turn about it."""
        T = np.asarray(T_m_e, dtype=float)
        P = T[:3, :3] @ np.asarray(point_e, dtype=float) + T[:3, 3]
        xi = np.asarray(G) @ np.asarray(self.kinematic)
        e = xi[:3] + np.cross(xi[3:], P)
        bx, by, t = self._board(float(T[0, 3]), float(T[1, 3]))  # t: the board's and w0
        dt = t + float(xi[5])
        # perturb turns about the flange by dt: the point gains (Rz(dt) - Rz(t)) (P - p)
        lx, ly = P[0] - T[0, 3], P[1] - T[1, 3]
        c = math.cos(dt) - math.cos(t)
        n = math.sin(dt) - math.sin(t)
        return bx + float(e[0]) - (c * lx - n * ly), by + float(e[1]) - (n * lx + c * ly), dt

    @cached_property
    def _terms(self) -> tuple[list[tuple[int, int, float, float]], list[tuple[int, int, float]]]:
        xy = (
            []
            if self.coordinates == "harmonic"
            else [  # harmonic: eq. (5) in delta_at
                (i, j, cx, cy)
                for (i, j), cx, cy in zip(exponents(self.xy_degree), self.dx, self.dy)
            ]
        )
        th = [
            (i, j, c)
            for (i, j), c in zip(exponents(self.theta_degree, self.theta_constant), self.dtheta)
        ]
        return xy, th

    @cached_property
    def _slope_terms(self) -> tuple[list[tuple[int, int, float, float]], ...]:
        """(exponents, x, y coefficients) of the tilt (eq. 4) and of the lean (eq. 6)."""
        return tuple(
            [] if n < 0 else [(i, j, x, y) for (i, j), x, y in zip(exponents(n), cx, cy)]
            for n, cx, cy in (
                (self.tilt_degree, self.tx, self.ty),
                (self.lean_degree, self.kx, self.ky),
            )
        )

    def delta_at(
        self, s0: float, s1: float, height: float | None = None, lever: float | None = None
    ) -> tuple[float, float, float]:
        """`delta` at one point (s0, s1) for a point at `height` [m] (None: the map's plane,
        eq. 1; else eq. 4) and `lever` [m] below the flange (None: the camera's; else eq.
        6), in scalar arithmetic (the planner's inner loop)."""
        if self.coordinates == "kinematic":
            raise LocalMapError("a kinematic map needs the robot's error twists (kinematic_delta)")
        u, v = (s0 - self.origin[0]) / self.scale, (s1 - self.origin[1]) / self.scale
        dx = dy = dt = 0.0
        xy, th = self._terms
        if self.coordinates == "harmonic":  # eq. (5)
            (cx, ax, bx), (cy, ay, by) = self.dx, self.dy
            c1, n1, c2, n2 = math.cos(s0), math.sin(s0), math.cos(s0 + s1), math.sin(s0 + s1)
            dx = cx + ax * c1 - ay * n1 + bx * c2 - by * n2
            dy = cy + ax * n1 + ay * c1 + bx * n2 + by * c2
        for i, j, cx, cy in xy:
            m = u**i * v**j
            dx += cx * m
            dy += cy * m
        for i, j, c in th:
            dt += c * u**i * v**j
        tilt, lean = self._slope_terms
        for arm, terms in (
            (None if height is None else height - self.height, tilt),
            (None if lever is None else lever - self.lever, lean),
        ):
            if arm is None:
                continue
            for i, j, cx, cy in terms:
                m = arm * u**i * v**j
                dx += cx * m
                dy += cy * m
        return dx, dy, dt

    def to_json(self) -> dict[str, Any]:
        """The JSON form the cell database stores (units m, rad; base frame m)."""
        return {
            "kind": KIND,
            "version": VERSION,
            "model": self.model,
            "coordinates": self.coordinates,
            "arm_joints": list(ARM_JOINTS),
            "xy_degree": self.xy_degree,
            "theta_degree": self.theta_degree,
            "theta_constant": self.theta_constant,
            "origin": list(self.origin),
            "scale": self.scale,
            "dx": list(self.dx),
            "dy": list(self.dy),
            "dtheta": list(self.dtheta),
            "tcf": {k: list(v) for k, v in self.tcf.items()},
            "tilt_degree": self.tilt_degree,
            "height": self.height,
            "tx": list(self.tx),
            "ty": list(self.ty),
            "lean_degree": self.lean_degree,
            "lever": self.lever,
            "kx": list(self.kx),
            "ky": list(self.ky),
            "camera_tilt": list(self.camera_tilt),
            "kinematic": list(self.kinematic),
            "robot": self.robot,
            "dof": self.dof,
            "flange_turn": self.flange_turn,
            "frame": "base",
            "units": "m, rad",
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any], where: str = "a region model") -> LocalMap:
        """Read a stored model; LocalMapError naming `where` and what is wrong."""

        def bad(why: str) -> LocalMapError:
            return LocalMapError(
                f"{where}: not a usable local map ({why}); remap the region "
                "with the local_map stage"
            )

        if not isinstance(d, Mapping) or d.get("kind") != KIND:
            raise bad(f"kind {d.get('kind') if isinstance(d, Mapping) else d!r}, expected {KIND!r}")
        if d.get("version") not in READS:
            raise bad(
                f"version {d.get('version')!r}, this robline reads {', '.join(map(str, READS))}"
            )
        try:
            coordinates = str(d["coordinates"])
            if coordinates not in COORDINATES or list(d["arm_joints"]) != list(ARM_JOINTS):
                raise ValueError(f"coordinates {coordinates!r} on joints {d['arm_joints']}")
            lm = cls(
                str(d["model"]),
                coordinates,
                int(d["xy_degree"]),
                int(d["theta_degree"]),
                bool(d["theta_constant"]),
                (float(d["origin"][0]), float(d["origin"][1])),
                float(d["scale"]),
                tuple(float(v) for v in d["dx"]),
                tuple(float(v) for v in d["dy"]),
                tuple(float(v) for v in d["dtheta"]),
                {str(k): tuple(float(x) for x in v) for k, v in d["tcf"].items()},
                int(d.get("tilt_degree", -1)),
                float(d.get("height", 0.0)),
                tuple(float(v) for v in d.get("tx", ())),
                tuple(float(v) for v in d.get("ty", ())),
                int(d.get("lean_degree", -1)),
                float(d.get("lever", 0.0)),
                tuple(float(v) for v in d.get("kx", ())),
                tuple(float(v) for v in d.get("ky", ())),
                tuple(float(v) for v in d.get("camera_tilt", ())),
                tuple(float(v) for v in d.get("kinematic", ())),
                str(d.get("robot", "")),
                float(d.get("dof", 0.0)),
                float(d.get("flange_turn", 0.0)),
            )
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise bad(f"{type(exc).__name__}: {exc}") from exc
        nx, nt, nz, nl = lm.xy_degree, lm.theta_degree, lm.tilt_degree, lm.lean_degree
        if min(nx, nt) < 0 or min(nz, nl) < -1:
            raise bad(f"negative degree {nx}, {nt}, {nz}, {nl}")
        n, m = xy_terms(lm.coordinates, nx), len(exponents(nt, lm.theta_constant))
        k = len(exponents(nz)) if nz >= 0 else 0
        if len(lm.dx) != n or len(lm.dy) != n or len(lm.dtheta) != m:
            raise bad(f"degrees {nx}, {nt} need {n}, {n}, {m} coefficients")
        if len(lm.tx) != k or len(lm.ty) != k:
            raise bad(f"tilt degree {nz} needs {k}, {k} coefficients")
        k = len(exponents(nl)) if nl >= 0 else 0
        if len(lm.kx) != k or len(lm.ky) != k:
            raise bad(f"lean degree {nl} needs {k}, {k} coefficients")
        if (lm.coordinates == "kinematic") != bool(lm.kinematic):
            raise bad("a kinematic map needs its parameters, and only a kinematic map has them")
        if lm.coordinates == "kinematic" and (nx, nt, nz, nl) != (0, 0, -1, -1):
            raise bad(f"a kinematic map has degrees 0, 0, -1, -1, found {nx}, {nt}, {nz}, {nl}")
        if len(lm.camera_tilt) not in (0, 2):
            raise bad(f"the camera's tilt needs 2 values, found {len(lm.camera_tilt)}")
        sizes = (2,) if d["version"] < 3 else (2, 3)
        wrong = [t for t, v in lm.tcf.items() if len(v) not in sizes]
        if wrong:
            raise bad(
                f"the camera correction of {wrong[0]!r} needs "
                f"{' or '.join(map(str, sizes))} values (x, y[, yaw])"
            )
        values = [
            *lm.origin,
            lm.scale,
            lm.height,
            lm.lever,
            *lm.dx,
            *lm.dy,
            *lm.dtheta,
            *lm.tx,
            *lm.ty,
            *lm.kx,
            *lm.ky,
            *lm.camera_tilt,
            *lm.kinematic,
            lm.flange_turn,
            *(x for v in lm.tcf.values() for x in v),
        ]
        if not all(math.isfinite(v) for v in values) or lm.scale <= 0:
            raise bad("a value is not finite, or the scale is not positive")
        return lm


def as_map(model: LocalMap | Mapping[str, Any]) -> LocalMap:
    """A `LocalMap` from itself or its stored JSON."""
    return model if isinstance(model, LocalMap) else LocalMap.from_json(model)


__all__ = [
    "ARM_JOINTS",
    "COORDINATES",
    "READS",
    "SCALES",
    "LocalMap",
    "LocalMapError",
    "as_map",
    "basis",
    "exponents",
    "xy_design",
    "xy_terms",
]

"""A kinematic map fitted over two boards at once: the robot is one robot.

A later region's map (the camera's lever shared from the first, `plan.shared_camera`)
refits the first map's readings with its own: one set of kinematic parameters delta for
both (eq. 7 of `robline.compensation.model`), each board its shift c and turn t, the later
board the flange's own turn w0 relative to the first's, the camera's yaw psi shared, its
lever eps and tilt as the first map fitted them. The penalty is the one the later map's
leave-one-feature-out chose (`kinematic.choose_ridge`).

Why: a part is picked on one board and placed on the other, so what matters is the
difference of the two corrections at its point. Fitted apart, each board's delta carries
its own readings' noise into its correction, and the differences add; fitted together, the
noise of the shared delta moves both corrections alike (the boards are a few hundred mm
apart on the same arm's branch), and each board's readings also constrain the other's.
The first region's model is rewritten with the shared delta and its refitted board terms.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from robline.calibration.local_map.fit import Readings, residuals
from robline.calibration.local_map.kinematic import (
    FD_STEP,
    GN_ITERATIONS,
    Problem,
    fit_kinematic,
    solve_step,
)
from robline.compensation.model import LocalMap
from robline.errors import LocalMapError
from robline.robot.error_jacobian import ErrorJacobian

#: the readings a kinematic map stores for a later joint fit (model JSON key)
LOOKS = "looks"


def looks_json(
    q: Sequence[np.ndarray],
    v: Sequence[Sequence[float]],
    feature: Sequence[str],
    depth: Sequence[float],
    p_m: Mapping[str, np.ndarray],
    T_e_v: np.ndarray,
    z0: float,
) -> dict[str, Any]:
    """What `readings_of` needs to rebuild a map's readings: the joints [rad | m], the dot
    seen in v [m], the features and their positions in m [m], the looks' depths [m], the
    camera's TCF [m] and the map's plane z0 [m]."""
    return {
        "q": [[float(x) for x in qk] for qk in q],
        "v": [[float(x) for x in w] for w in v],
        "feature": list(feature),
        "depth": [float(x) for x in depth],
        "p_m": {f: [float(x) for x in p_m[f]] for f in dict.fromkeys(feature)},
        "T_e_v": [[float(x) for x in row] for row in np.asarray(T_e_v)],
        "z0": float(z0),
    }


def readings_of(looks: Mapping[str, Any], fk: Any, jacobian: ErrorJacobian) -> Readings:
    """The readings a map stored (`looks_json`), with `fk(q)` the nominal flange pose."""
    q = [np.asarray(x, dtype=float) for x in looks["q"]]
    return Readings.of(
        [fk(x) for x in q],
        [tuple(w) for w in looks["v"]],
        [np.asarray(looks["p_m"][f], dtype=float) for f in looks["feature"]],
        np.asarray(looks["T_e_v"], dtype=float),
        list(looks["feature"]),
        q,
        z0=float(looks["z0"]),
        depth=list(looks["depth"]),
        jacobian=jacobian,
    )


def fit_joint(
    first: Readings,
    this: Readings,
    jacobian: ErrorJacobian,
    ridge: float,
    eps: tuple[float, float],
    camera: str,
    origins: Sequence[Sequence[float]],
    yaw: bool,
    camera_tilt: tuple[float, float] | None,
) -> tuple[LocalMap, LocalMap]:
    """(the first board's map, this board's) sharing delta (module docstring); `origins`
    the two maps' board-turn centres [m]."""
    if first.K is None or this.K is None:
        raise LocalMapError("a joint kinematic fit needs both maps' error Jacobians")
    tilt: Any = camera_tilt if camera_tilt is not None else False
    seed = [
        fit_kinematic(d, jacobian, ridge, eps, camera, o, yaw, tilt).map
        for d, o in zip((first, this), origins)
    ]
    names = ["cx0", "cy0", "t0", "cx1", "cy1", "t1", "w0"] + (["psi"] if yaw else [])
    x = np.array(
        [seed[0].dx[0], seed[0].dy[0], seed[0].dtheta[0], seed[1].dx[0], seed[1].dy[0]]
        + [seed[1].dtheta[0], seed[1].flange_turn]
        + ([seed[1].tcf[camera][2]] if yaw else [])
    )
    delta = np.asarray(seed[1].kinematic, dtype=float)
    # x rows of both boards, then y rows (`kinematic._Problem`'s layout)
    K = np.vstack([first.K[:, 0], this.K[:, 0], first.K[:, 1], this.K[:, 1]])

    def maps(xv: np.ndarray, dv: np.ndarray) -> tuple[LocalMap, LocalMap]:
        v = dict(zip(names, (float(a) for a in xv)))
        tcf = {camera: eps + ((v["psi"],) if yaw else ())}
        out = [
            replace(
                lm,
                dx=(v[f"cx{b}"],),
                dy=(v[f"cy{b}"],),
                dtheta=(v[f"t{b}"],),
                tcf=tcf,
                kinematic=tuple(float(a) for a in dv),
                flange_turn=v["w0"] if b == 1 else 0.0,
            )
            for b, lm in enumerate(seed)
        ]
        return out[0], out[1]

    def stacked(m0: LocalMap, m1: LocalMap) -> np.ndarray:
        r0, r1 = residuals(m0, first, camera), residuals(m1, this, camera)
        return np.concatenate([r0[:, 0], r1[:, 0], r0[:, 1], r1[:, 1]])

    f, n = len(names), len(delta)
    rows = np.arange(len(first) + len(this))
    for _ in range(GN_ITERATIONS):
        r = stacked(*maps(x, delta))
        A = np.zeros((len(r), f + n))
        for j in range(f):
            xs = x.copy()
            xs[j] += FD_STEP
            A[:, j] = (r - stacked(*maps(xs, delta))) / FD_STEP
        A[:, f:] = K
        step = solve_step(Problem(names, A, r, jacobian.scale), ridge, rows, delta)
        x, delta = x + step[:f], delta + step[f:]
    return maps(x, delta)


__all__ = ["LOOKS", "fit_joint", "looks_json", "readings_of"]

"""`rigid_body`: measure a board's or part's reference frame and correct it (eqs. 24-41).

For each measurement feature of the frame F (default: the features under it), the camera
is commanded over the feature where the database has it and finds its dot: the dot's
offset, taken into the feature's axes, is (Δx, Δy); with a touch tool (default: the
vacuum gripper) a guarded move down onto the feature gives Δz, the height where it trips
less the database's. `mode: 3d` (touch on) solves the six-component perturbation of F,
`2d` (camera only) the planar one (`robline.calibration.rigid.solve`, linear then iterated
to the exact rigid transform). Each feature after the first is looked for where the ones
already seen put it (a board turned 3° moves a feature 170 mm away by 9 mm, more than the
view); the deviation is still measured from where the database has the feature. Before
any motion (`robline.calibration.rigid.plan`): every configuration is reachable, its
moves are collision-checked, and the planned set is observable (else the refusal names
the motions it leaves undetermined). The correction is `T_parent_F' = T_parent_F T_F_F'`:
every target on the board follows. A feature not found, a disagreement with a rigid
motion beyond `k_sigma` x `sigma` (an outlier, a part that is not rigid) or a deviation
beyond `max_rotation` leaves the database unchanged and says which feature, by how much.

`sigma` is the measurement's uncertainty; on a robot not yet compensated it is dominated
by the change of the robot's error across the board (about 0.1 mm on the virtual SCARA).
Units [m], [rad].
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from robline.calibration.base import CalibrationStage, Correction, StageContext
from robline.calibration.moves import (
    Mover,
    check_chain,
    count_chain,
    count_touch,
    guarded_touch,
    solve,
)
from robline.calibration.rigid.plan import (
    LOOK_LIFT,
    Feature,
    RigidSetup,
    moves_of,
    plan_rigid,
    touch_off,
)
from robline.calibration.rigid.result import FeatureDeviation, rigid_correction
from robline.calibration.rigid.solve import RigidMeasurement, solve_rigid_2d
from robline.compensation.correct import perturb, predict
from robline.compensation.regions import Compensator
from robline.errors import CalibrationError, CameraError, DotAtBorderError, RoblineError
from robline.geometry import se3
from robline.plan.targets import lift, tcf_on_target
from robline.sensors.camera import CameraModel, find_dot_nearest, find_dot_of_pair


class RigidBodyStage(CalibrationStage):
    """The rigid-body stage (module docstring)."""

    name = "rigid_body"

    def check(self, options: Mapping[str, Any], context: StageContext) -> np.ndarray:
        s = plan_rigid(options, dataclasses.replace(context, clock=None))  # timed below
        check_chain(context, moves_of(s), s.speed)
        if context.clock is not None:
            _count_looks(s, context)
        return s.q_retract

    def run(self, options: Mapping[str, Any], context: StageContext) -> Correction:
        ctrl = context.running("rigid_body")
        t_start = time.perf_counter()
        s = plan_rigid(options, context)
        check_chain(context, moves_of(s), s.speed)
        robot = context.robot
        camera = context.camera("rigid_body", s.camera)
        model = CameraModel.from_tool(robot.tools[s.camera].params)
        T_e_v = robot.T_e_tcf(s.camera)
        mover = Mover(robot, ctrl, s.speed, context.check_path, context.progress)
        seen: dict[str, FeatureDeviation] = {}
        T_m_F = robot.T_m_frame(s.frame)
        comp = Compensator(robot.error_jacobian)
        comp.update(context.db.snapshot())
        notes: dict[str, str] = {}
        for planned in s.features:  # a board mm off: look where the ones seen so far put it
            for q_via in planned.via:
                mover.go(q_via, f"a lift on the way to the camera over {planned.name!r}")
            f = _predicted(s, planned, T_m_F, seen, robot, ctrl.joints(), comp)
            mover.go(f.q_camera, f"the camera over {f.name!r}")
            q_up = None
            looks = []
            for j in range(s.looks):
                if j:  # a fresh arrival each look: its repeatability noise averages out
                    if q_up is None:
                        q_up = solve(
                            robot,
                            lift(robot.fk_tcf(f.q_camera, s.camera), LOOK_LIFT),
                            s.camera,
                            f.q_camera,
                            f"the camera above {f.name!r}",
                        )
                    mover.go(q_up, f"the camera above {f.name!r}")
                    mover.go(f.q_camera, f"the camera over {f.name!r}")
                try:  # the dot nearest the image centre: a second fiducial may be in view
                    try:
                        m = _find(
                            camera.capture(), model, s, f, robot.fk_tcf(ctrl.joints(), s.camera)
                        )
                    except DotAtBorderError as exc:
                        if j:  # seen whole at the first look: not the robot being off
                            raise
                        # an unmapped robot that far off (a few mm, with a part delivered
                        # 2 mm off): the camera over the dot's rough centre, again
                        rough = model.pixel_to_vision(*exc.centre_px)
                        T_seen = robot.fk_tcf(ctrl.joints(), s.camera) @ se3.trans(
                            float(rough[0]), float(rough[1]), 0.0
                        )
                        f = dataclasses.replace(
                            f,
                            q_camera=solve(
                                robot,
                                T_seen,
                                s.camera,
                                ctrl.joints(),
                                f"the camera over {f.name!r}, moved over the dot cut by "
                                "the image's border",
                            ),
                        )
                        mover.go(f.q_camera, f"the camera over {f.name!r} (re-centred)")
                        m = _find(
                            camera.capture(), model, s, f, robot.fk_tcf(ctrl.joints(), s.camera)
                        )
                except CameraError as exc:
                    raise CalibrationError(
                        f"rigid_body: feature {f.name!r}: {exc}; nothing was changed"
                    ) from exc
                v = model.pixel_to_vision(m.x_px, m.y_px)
                T_m_v = seen_through_map(
                    comp,
                    f.T_m_M,
                    robot.robot.fk(ctrl.joints()),
                    ctrl.joints(),
                    T_e_v,
                    s.camera,
                    notes,
                )
                p = T_m_v @ np.array([v[0], v[1], 0.0, 1.0])
                looks.append(f.T_m_M[:3, :3].T @ (p[:3] - f.T_m_M[:3, 3]))
            d = np.mean(looks, axis=0)
            seen[f.name] = FeatureDeviation(
                float(d[0]),
                float(d[1]),
                len(looks),
                float(np.std(np.array(looks)[:, :2])) if s.looks > 1 else 0.0,
            )
            if f.touch is not None:
                for q_via in f.touch.via:
                    mover.go(q_via, f"a lift on the way to the touch-off above {f.name!r}")
                mover.go(f.touch.q_top, f"the touch-off above {f.name!r}")
                q_hit = guarded_touch(
                    mover,
                    f.touch.tool,
                    f.touch.T_top,
                    f.touch.T_bottom,
                    s.touch_speed,
                    f"rigid_body: the touch-off on {f.name!r}",
                    "the board is lower than the database says by more than the overtravel",
                )
                p_t = robot.fk_tcf(q_hit, f.touch.tool)[:3, 3]
                seen[f.name] = dataclasses.replace(
                    seen[f.name], dz=float(f.T_m_M[:3, 2] @ (p_t - f.T_m_M[:3, 3]))
                )
                mover.go(f.touch.q_top, f"the touch-off above {f.name!r}")
        mover.go(s.q_retract, "the retract")
        map_note = notes.get("", "")
        return rigid_correction(
            s, context, seen, mover.motion_time, time.perf_counter() - t_start, map_note
        )


def _count_looks(s: RigidSetup, context: StageContext) -> None:
    """Add to `context.clock` what `moves_of` leaves out: each feature's later looks (the
    camera backed off `LOOK_LIFT` and back, `looks - 1` times) and its touch-off."""
    robot = context.robot
    for f in s.features:
        if s.looks > 1:
            T_up = lift(robot.fk_tcf(f.q_camera, s.camera), LOOK_LIFT)
            q_up = solve(robot, T_up, s.camera, f.q_camera, f"the camera above {f.name!r}")
            chain = [(q_up, f"the camera above {f.name!r}"), (f.q_camera, f.name)]
            count_chain(context, chain, s.speed, f.q_camera, s.looks - 1)
        if f.touch is not None:
            count_touch(
                context,
                f.touch.tool,
                f.touch.T_top,
                f.touch.T_bottom,
                f.touch.q_top,
                s.touch_speed,
                s.speed,
            )


def seen_through_map(
    comp: Compensator,
    T_m_M: np.ndarray,
    T_m_e: np.ndarray,
    q: np.ndarray,
    T_e_v: np.ndarray,
    camera: str,
    notes: dict[str, str],
) -> np.ndarray:
    """The camera's TCF as the robot really holds it where the feature at `T_m_M` lies:
    through the local map of its region if there is one (the flange's error there, and the
    map's lever and yaw correction of this camera), else the nominal `T_m_e @ T_e_v`. Without it, a
    part measured with the camera would carry the camera's error, and a corrected pick
    would apply the map a second time. The map is taken at the feature's height (a
    fiducial on a part's top face sees the map's tilt, eq. 4 of `robline.compensation.model`)."""
    r = comp.region_at(T_m_M)
    if r is None or r.map is None:
        notes.setdefault("", "measured without a local map (none covers the feature)")
        return T_m_e @ T_e_v
    T_v = r.map.camera_tcf(camera, T_e_v)
    delta = predict(r.map, T_m_e, q, float(T_m_M[2, 3]), None, comp.jacobian, T_v[:3, 3])
    T_true = perturb(T_m_e, delta)
    notes.setdefault(
        "", f"measured through the {r.map.model} map of {r.name} (revision {r.revision})"
    )
    return T_true @ T_v


def _predicted(
    s: RigidSetup,
    f: Feature,
    T_m_F: np.ndarray,
    seen: dict[str, FeatureDeviation],
    robot: Any,
    q: np.ndarray,
    comp: Compensator,
) -> Feature:
    """Feature `f` re-planned where the features measured so far predict it (the mean shift
    of one, the planar rigid motion of two or more: the camera's Δx, Δy), the camera
    commanded through the region's local map if there is one."""
    done = [g for g in s.features if g.name in seen]
    meas = [
        RigidMeasurement.of(
            g.name, se3.inv(T_m_F) @ g.T_m_M, seen[g.name].dx, seen[g.name].dy, None
        )
        for g in done
    ]
    if not done:
        T_m_M = f.T_m_M
    elif len(done) == 1:
        d = done[0].T_m_M[:3, :3] @ np.array([meas[0].delta[0], meas[0].delta[1], 0.0])
        T_m_M = f.T_m_M.copy()
        T_m_M[:3, 3] += d
    else:
        try:
            fit = solve_rigid_2d(
                meas, sigma=s.sigma, check_outliers=False, max_rotation=s.max_rotation
            )
        except CalibrationError:
            return f
        T_m_M = T_m_F @ fit.T_F_Fp @ se3.inv(T_m_F) @ f.T_m_M
    T_cam = tcf_on_target(T_m_M)
    q_cam = solve(robot, T_cam, s.camera, q, f"the camera over {f.name!r} (predicted)")
    r = comp.region_at(T_m_M)
    if r is not None and r.map is not None:  # the camera sent where it really sees the dot
        sol = robot.ik_tcf(T_cam, s.camera, q_cam)
        T_e_v = robot.T_e_tcf(s.camera)

        def solve_on(T: np.ndarray, conf: Any) -> np.ndarray:
            try:
                return np.asarray(robot.solver.solve_tcf(T, T_e_v, q_cam, conf).q, dtype=float)
            except RoblineError as exc:
                raise CalibrationError(
                    f"rigid_body: the camera over {f.name!r} (through the map): {exc}"
                ) from exc

        _, q_cam, _ = comp.goal(
            f.name, T_m_M, T_cam, T_e_v, s.camera, sol.q, sol.configuration, solve_on
        )
    guarded = (
        None
        if f.touch is None
        else touch_off(robot, f.touch.tool, T_m_M, q_cam, f.name, f.touch.via)
    )
    return Feature(f.name, f.T_m_M, q_cam, guarded, f.via)


#: a feature's partner is looked for where the database puts it, turned by up to the
#: stage's `max_rotation` about the feature, and this much farther [m]
PARTNER_MARGIN = 0.5e-3


def _find(
    image: np.ndarray, model: CameraModel, s: RigidSetup, f: Feature, T_m_v: np.ndarray
) -> Any:
    """The dot of feature `f` in `image` taken with the camera at `T_m_v` (nominal): the one
    nearest the centre, or, with the nearest other feature of the setup in view too, the
    one whose partner lies where that feature does (`find_dot_of_pair`)."""
    others = [g for g in s.features if g.name != f.name]
    if not others:
        return find_dot_nearest(image, model.centre_px)
    g = min(others, key=lambda g: float(np.linalg.norm(g.T_m_M[:3, 3] - f.T_m_M[:3, 3])))
    d = se3.inv(T_m_v)[:3, :3] @ (g.T_m_M[:3, 3] - f.T_m_M[:3, 3])
    x0, y0 = model.vision_to_pixel(0.0, 0.0)
    x1, y1 = model.vision_to_pixel(float(d[0]), float(d[1]))
    tol = (float(np.hypot(d[0], d[1])) * s.max_rotation + PARTNER_MARGIN) / model.pixel_size
    return find_dot_of_pair(image, model.centre_px, (x1 - x0, y1 - y0), tol)


__all__ = ["RigidBodyStage", "seen_through_map"]

"""The local maps' share of a placement's error, by a parametric bootstrap through the
planned looks (issue 18: the term `robline check`'s prediction is missing).

    .venv/bin/python benchmarks/map_bootstrap.py [--task tasks/assembly.yaml]
        [--model joint_harmonic] [--lean -1 0 1] [--draws 64] [--seed 1]

For each map the task plans (its looks as `plan_map` plans them on a fresh database of
the cell), `--draws` sets of readings whose only error is the robot's stated
repeatability (each look a fresh arrival: a shift and a yaw of the flange, as
`robline.predict.noise`), each fitted with `--model` and the lean (eq. 6) of each degree
of `--lean` (-1: none). Each fitted map is then used as the planner uses it, at the cup's
pick and place configurations of the plan and at the camera's looks at each part's
fiducials (`plan_rigid`). Printed per part, the standard deviation per base axis [mm] of
the map's error at the place (the hole's map) and of the pick's error less the camera's
at the part's fiducials (the part board's map: what a location through the map does not
cancel), beside the prediction's own map term (p / n of a look's noise). Nothing reads
the virtual cell.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robline.calibration.local_map.fit import fit  # noqa: E402
from robline.calibration.local_map.plan import MapSetup, plan_map, planned_readings  # noqa: E402
from robline.calibration.rigid.plan import plan_rigid  # noqa: E402
from robline.cli.run import database_of  # noqa: E402
from robline.compensation.correct import predict  # noqa: E402
from robline.job.runner import Job, start_joints  # noqa: E402
from robline.plan.motion import Motion  # noqa: E402
from robline.predict.noise import Repeatability  # noqa: E402
from robline.predict.placements import Predictor, region_of  # noqa: E402
from robline.task import parse_task  # noqa: E402

MM = 1e3


def noisy_maps(setup: MapSetup, robot, noise: Repeatability, model: str, lean: int, draws: int, rng):
    """`draws` maps fitted to the planned looks with only the arrival noise in them."""
    d = planned_readings(setup, robot, robot.error_jacobian)
    turn = np.stack([-d.a[:, 1], d.a[:, 0]], axis=1)  # the yaw's lever, in the plane
    out = []
    for _ in range(draws):
        dp = rng.normal(0.0, noise.sigma_p, (len(d), 2))
        dpsi = rng.normal(0.0, noise.sigma_r, len(d))
        r = -(dp + dpsi[:, None] * turn)
        out.append(
            fit(
                dataclasses.replace(d, r=r),
                model,
                setup.lever,
                setup.camera,
                yaw=setup.fits_yaw,
                camera_tilt=setup.camera_tilt,
                lean=lean,
            )
        )
    return out


def errors(maps, robot, q, T_m_e, tool: str, height: float) -> np.ndarray:
    """Each map's error of `tool`'s point at joints `q` [m]: (draws, 2)."""
    T_e_t = robot.T_e_tcf(tool)
    p = T_m_e[:3, :3] @ T_e_t[:3, 3]
    out = []
    for lm in maps:
        d = predict(lm, T_m_e, q, height, float(T_e_t[2, 3]), robot.error_jacobian, T_e_t[:3, 3])
        out.append([d[0] - d[2] * p[1], d[1] + d[2] * p[0]])
    return np.array(out)


def joints_at(plan, robot, T_m_e: np.ndarray) -> np.ndarray:
    for sp in plan.steps:
        for it in sp.planned.items:
            if isinstance(it, Motion) and np.allclose(robot.robot.fk(it.q_goal), T_m_e):
                return it.q_goal
    raise LookupError("no planned motion ends there")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="tasks/assembly.yaml")
    ap.add_argument("--model", default="joint_harmonic")
    ap.add_argument("--lean", type=int, nargs="+", default=[-1, 0, 1])
    ap.add_argument("--draws", type=int, default=64)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    script = parse_task(str(ROOT / args.task))
    with database_of(script, None, create=False) as (db, _):
        job = Job(script, db)
        q0 = start_joints(job)
        plan = job.plan(q0)
        pred = Predictor(job, plan, q0)
        robot, src = job.robot, pred.sources
        noise = Repeatability.stated(db.spec().robot.repeatability)
        terms = {p.part: p for p in pred.predict()}
        print(f"{args.task}: {args.model}, {args.draws} draws, the stated repeatability "
              f"{db.spec().robot.repeatability * MM:.3f} mm")
        print("| lean | part | place map sd x, y [mm] | pick less camera sd x, y [mm] | prediction's map term [mm] |")
        print("|---|---|---|---|---|")
        setups = {r: plan_map(o, src.context, design_check=False) for r, o in src.maps.items()}
        for lean in args.lean:
            rng = np.random.default_rng(args.seed)
            maps = {r: noisy_maps(s, robot, noise, args.model, lean, args.draws, rng) for r, s in setups.items()}
            for pl in pred.placements:
                part = pl.pick.part
                q_place, q_pick = joints_at(plan, robot, pl.T_m_e), joints_at(plan, robot, pl.pick.T_m_e)
                e_place = errors(maps[pl.region], robot, q_place, pl.T_m_e, "vacuum", pl.T_m_hole[2, 3])
                rigid = plan_rigid(src.rigid[part], src.context)
                board = region_of(db, part)
                e_pick = errors(maps[board], robot, q_pick, pl.pick.T_m_e, "vacuum", pl.pick.p_part[2])
                e_cam = np.mean(
                    [
                        errors(maps[board], robot, f.q_camera, robot.robot.fk(f.q_camera), rigid.camera, f.T_m_M[2, 3])
                        for f in rigid.features
                    ],
                    axis=0,
                )
                loc = (e_pick - e_cam).std(axis=0) * MM
                place = e_place.std(axis=0) * MM
                term = next(t for t in terms[part].terms if t.name == "map").sigma
                print(
                    f"| {lean} | {part} | {place[0]:.4f}, {place[1]:.4f} | {loc[0]:.4f}, {loc[1]:.4f} "
                    f"| {term[0] * MM:.4f}, {term[1] * MM:.4f} |"
                )


if __name__ == "__main__":
    main()

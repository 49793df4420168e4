"""The local error map, pure maths (synthetic readings built with eq. (2) of
robline.compensation.model): a known field recovered exactly without noise and within
the noise with it, the model chosen by the data, compensation's fixed point."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from robline.calibration.local_map.fit import (
    CANDIDATES,
    Readings,
    fit,
    lean_degree,
    misses,
    parameters,
    sees_camera_tilt,
    tilt_degree,
)
from robline.calibration.local_map.select import lean_scores, score, select
from robline.compensation.correct import (
    compensate,
    compensate_q,
    lever_of,
    perturb,
    predict,
    unperturb,
)
from robline.compensation.model import LocalMap, as_map, xy_terms
from robline.errors import LocalMapError
from robline.geometry import se3

MM, DEG = 1e-3, math.pi / 180
#: a camera TCF like the SCARA's (lever about 99 mm, object plane 150 mm below e)
T_E_V = se3.pose(se3.rot_z(-27 * DEG), (-0.0464, -0.0881, 0.150))
#: mapping features on a board 200 x 150 mm, like p1..p8 (m)
FEATURES = {
    f"f{i}": np.array([0.26 + 0.16 * (i % 4) / 3, -0.32 - 0.115 * (i // 4), 0.012])
    for i in range(8)
}
TURNS = (0.0, -60 * DEG, -120 * DEG)
XY_ONLY = [n for n, c in CANDIDATES.items() if c[0] == "xy"]


def joints_of(p_xy: np.ndarray) -> np.ndarray:
    """Toy arm joints of a flange position (a smooth one-to-one map, for joint maps)."""
    x, y = p_xy[0], p_xy[1]
    return np.array([math.atan2(y, x), 3.0 * math.hypot(x, y), 0.0, 0.0])


#: gauge posts: dots raised 25 mm above the board (for the tilt term, eq. 4)
POSTS = {
    f"h{i}": np.array([x, y, 0.012 + 0.025])
    for i, (x, y) in enumerate([(0.27, -0.33), (0.41, -0.34), (0.34, -0.43), (0.27, -0.43)])
}
PLANE = 0.012  #: the board features' height [m]


def true_map(
    model: str,
    rng: np.random.Generator,
    lever: bool,
    size: float = 2e-4,
    eps: tuple[float, ...] = (0.0, 0.0),
    tilt: int = -1,
    lean: int = -1,
) -> LocalMap:
    """A random field of candidate `model` (coefficients about `size` m, dtheta ~0.1 deg;
    a tilt of degree `tilt`, about 2 mrad, at the plane `PLANE`; a lean of degree `lean`,
    about 1 mrad, for the camera's lever)."""
    coordinates, nx, nt = CANDIDATES[model]
    n, m = xy_terms(coordinates, nx), (nt + 1) * (nt + 2) // 2 - (1 if lever else 0)
    w, g = (tilt + 1) * (tilt + 2) // 2, (lean + 1) * (lean + 2) // 2
    origin = (0.33, -0.38) if coordinates == "xy" else (-0.86, 1.5)
    return LocalMap(
        model,
        coordinates,
        nx,
        nt,
        not lever,
        origin,
        0.1 if coordinates == "xy" else 0.3,
        tuple(rng.normal(0, size, n)),
        tuple(rng.normal(0, size, n)),
        tuple(rng.normal(0, 2e-3, m)),
        {"camera": eps} if lever else {},
        tilt,
        PLANE,
        tuple(rng.normal(0, 2e-3, w)),
        tuple(rng.normal(0, 2e-3, w)),
        lean,
        float(T_E_V[2, 3]) if lean >= 0 else 0.0,
        tuple(rng.normal(0, 1e-3, g)),
        tuple(rng.normal(0, 1e-3, g)),
    )


def readings(
    truth: LocalMap,
    rng: np.random.Generator,
    noise: float = 0.0,
    repeats: int = 1,
    features: dict[str, np.ndarray] = FEATURES,
    offset: float = 0.0,
    depth: float = 0.0,
) -> Readings:
    """The camera over each feature at each yaw, the true flange `truth` off the nominal
    (and its true camera turned by the map's yaw, if it has one); `offset` [m]: the dot
    wanted that far from the image centre, in a direction turning from look to look;
    `depth` [m]: each look at a board dot followed by one with the camera raised that far
    (the dot seen through a flange raised by depth, at the lever l_c + depth: eq. 6; and
    along the camera's tilted optical axis, if the map has a camera tilt)."""
    T_e_true = truth.camera_tcf("camera", T_E_V)
    T, v, pf, names, q, deep = [], [], [], [], [], []
    for r in range(repeats):
        for name, p in features.items():
            for j, t in enumerate(TURNS):
                a = 2.1 * (r * len(TURNS) + j)
                T_v = se3.pose(se3.rot_z(t) @ se3.rot_x(math.pi), p) @ se3.trans(
                    -offset * math.cos(a), -offset * math.sin(a), 0.0
                )
                on_board = abs(p[2] - PLANE) < 1e-9  # as the stage: no defocused post looks
                for dz in (0.0, depth) if depth and on_board else (0.0,):
                    T_nom = se3.trans(0.0, 0.0, dz) @ T_v @ se3.inv(T_E_V)
                    qk = joints_of(T_nom[:2, 3])
                    lever = None if truth.lean_degree < 0 else truth.lever + dz
                    delta = predict(truth, T_nom, qk, float(p[2]), lever)
                    if truth.camera_tilt:  # the optical axis: depth along the flange's X, Y
                        tx, ty = truth.camera_tilt
                        delta[:2] += dz * (tx * T_nom[:2, 0] + ty * T_nom[:2, 1])
                    T_true = perturb(T_nom, delta)
                    pv = se3.inv(T_true @ T_e_true) @ np.append(p, 1.0)  # seen along Z_v
                    T.append(T_nom)
                    v.append(pv[:2] + rng.normal(0.0, noise, 2))
                    pf.append(p)
                    names.append(name)
                    q.append(qk)
                    deep.append(dz)
    return Readings.of(T, v, pf, T_E_V, names, q, depth=deep)


@pytest.mark.parametrize(
    "model", ["affine", "quadratic", "cubic", "joint_quadratic", "joint_harmonic"]
)
@pytest.mark.parametrize("lever", [True, False])
def test_a_known_field_is_recovered_exactly(model: str, lever: bool) -> None:
    rng = np.random.default_rng(7)
    truth = true_map(model, rng, lever, eps=(0.3 * MM, -0.2 * MM))
    d = readings(truth, rng)
    got = fit(d, model, lever, origin=truth.origin)
    for name in ("dx", "dy", "dtheta"):
        assert np.allclose(getattr(got, name), getattr(truth, name), atol=1e-12, rtol=0), name
    if lever:
        assert got.tcf["camera"] == pytest.approx(truth.tcf["camera"], abs=1e-12)
    assert np.max(misses(got, d, "camera")) < 1e-12


@pytest.mark.parametrize("model", ["joint_harmonic", "quadratic"])
def test_the_cameras_yaw_is_recovered_from_looks_at_offsets(model: str) -> None:
    """psi of the camera (module docstring of local_map) from looks with the dot 4 mm off
    the image centre: exact without noise; and the compensated camera's vision frame lands
    on the goal's yaw."""
    rng = np.random.default_rng(5)
    truth = true_map(model, rng, True, size=1e-3, eps=(0.3 * MM, -0.2 * MM, 0.3 * DEG))
    d = readings(truth, rng, repeats=2, offset=4 * MM)
    got = fit(d, model, True, origin=truth.origin, yaw=True)
    assert got.tcf["camera"] == pytest.approx(truth.tcf["camera"], abs=1e-12)
    assert np.max(misses(got, d, "camera")) < 1e-12
    assert parameters(model, True, yaw=True) == got.parameters == truth.parameters
    goal = se3.pose(se3.rot_z(0.4) @ se3.rot_x(math.pi), FEATURES["f5"])
    T_cmd, q, _delta = compensate_q(
        got, goal, T_E_V, lambda T: joints_of((T @ se3.inv(T_E_V))[:2, 3]), "camera", iterations=12
    )
    T_e_cmd = T_cmd @ se3.inv(T_E_V)
    T_true = perturb(T_e_cmd, predict(truth, T_e_cmd, q)) @ truth.camera_tcf("camera", T_E_V)
    assert np.allclose(T_true, goal, atol=1e-9)


@pytest.mark.parametrize("lean", [0, 1])
def test_a_lean_is_recovered_exactly_from_defocused_looks(lean: int) -> None:
    """Eq. (6): looks with the camera raised 8 mm over each board dot give the lean, and
    the camera's own tilt (its optical axis 1.5, -1 mrad off the flange's Z) apart from it:
    the tilt turns with the flange's yaw (three yaws here), the lean does not."""
    rng = np.random.default_rng(37)
    truth = true_map(
        "joint_harmonic", rng, True, size=1e-3, eps=(0.2 * MM, 0.1 * MM), tilt=0, lean=lean
    )
    truth = dataclasses.replace(truth, camera_tilt=(1.5e-3, -1e-3))
    d = readings(truth, rng, features=FEATURES | dict(list(POSTS.items())[:2]), depth=8 * MM)
    assert set(d.defocused()) == set(FEATURES) and lean_degree(d, "harmonic") == 1
    assert sees_camera_tilt(d)
    got = fit(d, "joint_harmonic", True, origin=truth.origin, lean=lean)
    assert (got.lean_degree, got.lever) == (lean, pytest.approx(0.150))
    for name in ("dx", "dy", "tx", "ty", "kx", "ky", "camera_tilt"):
        assert np.allclose(getattr(got, name), getattr(truth, name), atol=1e-11, rtol=0), name
    assert np.max(misses(got, d, "camera")) < 1e-12
    assert (
        got.parameters
        == parameters("joint_harmonic", True, 0, False, lean, camera_tilt=True)
        == parameters("joint_harmonic", True, 0) + (lean + 1) * (lean + 2) + 2
    )
    # without its own term the camera's tilt leaks into the lean: a mrad of it, wrongly
    blind = fit(d, "joint_harmonic", True, origin=truth.origin, lean=lean, camera_tilt=False)
    assert blind.camera_tilt == () and np.max(np.abs(np.subtract(blind.kx, truth.kx))) > 1e-4
    # known (shared from another map, like the lever), it is taken out and not fitted
    known = fit(
        d, "joint_harmonic", True, origin=truth.origin, lean=lean, camera_tilt=(1.5e-3, -1e-3)
    )
    assert known.camera_tilt == truth.camera_tilt and np.max(misses(known, d, "camera")) < 1e-12
    for name in ("kx", "ky"):
        assert np.allclose(getattr(known, name), getattr(truth, name), atol=1e-11, rtol=0), name
    # the focused looks alone have no lean, and miss the raised camera by depth x (lean +
    # the camera's tilt along the flange's axes)
    deep = d.depth > 0
    flat = fit(d.subset(~deep), "joint_harmonic", True, origin=truth.origin)
    assert flat.lean_degree == -1
    s, tx, ty = d.coords("harmonic")[deep], *truth.camera_tilt
    expect = 8 * MM * np.hypot(*(truth.lean(s) + tx * d.ex[deep] + ty * d.ey[deep]).T)
    assert misses(flat, d.subset(deep), "camera") == pytest.approx(expect, rel=1e-6)
    assert as_map(got.to_json()) == got


LEAN_NOISE = 2e-6  #: the camera's reading noise in the lean-degree test [m]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_leans_degree_is_chosen_by_the_data(seed: int) -> None:
    """map_select: a constant lean is kept constant within the noise (an affine one from 8
    dots would only add noise at a held part's lever), an affine lean is seen as affine."""
    feats = FEATURES | dict(list(POSTS.items())[:2])
    for lean in (0, 1):
        rng = np.random.default_rng(seed)
        truth = true_map("joint_harmonic", rng, True, size=1e-3, tilt=0, lean=lean)
        d = readings(truth, rng, noise=LEAN_NOISE, repeats=2, features=feats, depth=8 * MM)
        sel = select(d, ["joint_harmonic"])
        assert sel.map.lean_degree == lean, sel.lean
        assert [(n, s.model) for n, s in sel.lean] == [(0, "lean constant"), (1, "lean affine")]
        assert [n for n, _ in lean_scores(d, "joint_harmonic")] == [0, 1]
    # defocused looks at two dots: no choice, a constant lean
    two = {k: v for k, v in feats.items() if k not in ("f2", "f3", "f4", "f5", "f6", "f7")}
    d = readings(
        true_map("joint_harmonic", rng, True, size=1e-3, tilt=0, lean=0),
        rng,
        features=two,
        repeats=2,
        depth=8 * MM,
    )
    assert lean_degree(d, "harmonic") == 0 and lean_scores(d, "joint_harmonic") == []


def test_the_lean_applies_at_the_lever_of_the_point_that_lands() -> None:
    """A point nearer the flange than the camera's TCF (the vacuum's, 130 mm; a 4 mm chip's
    origin under it, 134 mm) is corrected by (l - l_c) times the lean; the camera's own
    point (150 mm) not at all."""
    rng = np.random.default_rng(41)
    lm = true_map("joint_harmonic", rng, True, lean=1)
    T_e_vac = se3.trans(-0.054, -0.017, 0.130)
    goal = se3.pose(se3.rot_z(0.4) @ se3.rot_x(math.pi), (0.31, -0.36, PLANE + 0.004))
    assert lever_of(goal, T_e_vac) == pytest.approx(0.130)
    assert lever_of(goal, T_e_vac, PLANE) == pytest.approx(0.134)
    assert lever_of(goal, T_E_V) == pytest.approx(lm.lever)

    def solve(T: np.ndarray) -> np.ndarray:
        return joints_of((T @ se3.inv(T_e_vac))[:2, 3])

    for height, lever in ((None, 0.130), (PLANE, 0.134)):
        T_cmd, _q, delta = compensate_q(
            lm, goal, T_e_vac, solve, "vacuum", iterations=6, height=height
        )
        fl = T_cmd @ se3.inv(T_e_vac)
        z = goal[2, 3] if height is None else height
        d_pt = predict(lm, fl, joints_of(fl[:2, 3]), z, lever)
        assert delta == pytest.approx(d_pt, abs=1e-15)
        s = lm.coords(fl[:2, 3], joints_of(fl[:2, 3]))[0]
        bare = predict(lm, fl, joints_of(fl[:2, 3]), z)
        assert d_pt[:2] - bare[:2] == pytest.approx((lever - 0.150) * lm.lean(s), abs=1e-15)
        assert np.abs(perturb(fl, d_pt) @ T_e_vac - goal).max() < 1e-13, height
    # a map of version 2 has no lean: it reads with none
    v2 = {k: v for k, v in lm.to_json().items() if k not in ("lean_degree", "lever", "kx", "ky")}
    assert LocalMap.from_json(v2 | {"version": 2}).lean_degree == -1
    with pytest.raises(LocalMapError, match="lean degree 1 needs 3, 3"):
        LocalMap.from_json(lm.to_json() | {"kx": [0.0]})


def test_a_known_field_is_recovered_within_the_noise() -> None:
    rng = np.random.default_rng(11)
    truth = true_map("quadratic", rng, True, eps=(0.1 * MM, 0.05 * MM))
    sigma = 0.01 * MM
    d = readings(truth, rng, noise=sigma, repeats=3)
    got = fit(d, "quadratic", True)
    # where the flange went: the map's error there is about sigma sqrt(p / n) per axis
    err = got.delta(d.p) - truth.delta(d.p)
    bound = 4 * sigma * math.sqrt(parameters("quadratic", True) / (2 * len(d)))
    assert np.sqrt(np.mean(err[:, :2] ** 2)) < bound
    assert np.std(misses(got, d, "camera")) < 2 * sigma  # the fit leaves the noise


@pytest.mark.parametrize("model", ["constant", "translation_affine", "affine"])
def test_selection_picks_the_model_of_the_data(model: str) -> None:
    rng = np.random.default_rng(3)
    truth = true_map(model, rng, lever=False, size=3e-4)
    d = readings(truth, rng, noise=0.002 * MM, repeats=2)
    sel = select(d, XY_ONLY, lever=False)
    assert sel.map.model == model, [(s.model, s.rms) for s in sel.scores]
    assert sel.chosen.rms is not None and sel.chosen.rms < 0.01 * MM


def test_selection_prefers_a_joint_map_for_a_field_smooth_in_the_joints() -> None:
    rng = np.random.default_rng(5)
    truth = true_map("joint_cubic", rng, lever=True, size=2e-3)
    d = readings(truth, rng, noise=0.001 * MM, repeats=2)
    sel = select(d)
    assert sel.map.coordinates == "joints"
    xy = min((s for s in sel.scores if CANDIDATES[s.model][0] == "xy"), key=lambda s: s.rms)
    assert sel.chosen.rms < xy.rms


def test_too_few_features_or_a_single_yaw_cannot_be_fitted() -> None:
    rng = np.random.default_rng(1)
    truth = true_map("affine", rng, lever=True)
    two = {k: FEATURES[k] for k in ("f0", "f1")}
    with pytest.raises(LocalMapError, match="at least 3"):
        select(readings(truth, rng, features=two), XY_ONLY)
    d = readings(truth, rng)
    one_yaw = d.subset(np.arange(len(d)) % len(TURNS) == 0)
    with pytest.raises(LocalMapError, match="do not determine"):
        fit(one_yaw, "constant", lever=True)


def test_compensation_puts_the_true_tcf_on_the_goal() -> None:
    rng = np.random.default_rng(2)
    T_e_vac = se3.trans(-0.054, -0.017, 0.130)
    goal = se3.pose(se3.rot_z(0.4) @ se3.rot_x(math.pi), (0.31, -0.36, 0.01))
    for model in ("quadratic", "joint_cubic"):
        lm = true_map(model, rng, lever=True, size=5e-4, eps=(0.2 * MM, 0.1 * MM))
        for tool, T_e in (("vacuum", T_e_vac), ("camera", T_E_V)):

            def solve(T: np.ndarray, T_e: np.ndarray = T_e) -> np.ndarray:
                return joints_of((T @ se3.inv(T_e))[:2, 3])

            T_cmd, _q, delta = compensate_q(lm, goal, T_e, solve, tool)
            T_e_true = T_e if tool == "vacuum" else se3.trans(0.2 * MM, 0.1 * MM, 0.0) @ T_e
            flange = T_cmd @ se3.inv(T_e)
            q_cmd = joints_of(flange[:2, 3])
            T_true = perturb(flange, predict(lm, flange, q_cmd)) @ T_e_true
            # two iterations of the fixed point: the error shrinks by the map's gradient
            # (~0.005) per iteration, ~1e-8 m from a 1 mm correction
            assert np.abs(T_true - goal).max() < 1e-7, (model, tool)
            assert delta == pytest.approx(predict(lm, flange, q_cmd), abs=1e-7)
            more = compensate(lm, goal, T_e, solve, tool, iterations=6) @ se3.inv(T_e)
            T_more = perturb(more, predict(lm, more, joints_of(more[:2, 3]))) @ T_e_true
            assert np.abs(T_more - goal).max() < 1e-13
    xy = true_map("affine", rng, lever=False)
    T_cmd = compensate(xy, goal, T_e_vac)  # an xy map needs no IK
    flange = T_cmd @ se3.inv(T_e_vac)
    assert np.abs(perturb(flange, predict(xy, flange)) @ T_e_vac - goal).max() < 1e-7
    with pytest.raises(LocalMapError, match="needs the IK"):
        compensate(true_map("joint_affine", rng, lever=True), goal, T_e_vac)


def test_perturb_and_unperturb_are_inverse() -> None:
    T = se3.pose(se3.rot_z(1.1) @ se3.rot_x(math.pi), (0.3, -0.2, 0.1))
    d = (1e-3, -2e-3, 0.01)
    assert np.abs(unperturb(perturb(T, d), d) - T).max() < 1e-15
    assert perturb(T, d)[:3, 3] == pytest.approx(T[:3, 3] + [1e-3, -2e-3, 0.0], abs=1e-15)


def test_stored_models_round_trip_and_bad_ones_are_named() -> None:
    lm = true_map("joint_quadratic", np.random.default_rng(4), lever=True, eps=(1e-4, 0.0))
    assert as_map(lm.to_json()) == lm
    bad = lm.to_json() | {"dx": [0.0]}
    with pytest.raises(LocalMapError, match=r"region 'p_region'.*coefficients"):
        LocalMap.from_json(bad, "region 'p_region'")
    with pytest.raises(LocalMapError, match="kind"):
        LocalMap.from_json({"kind": "spline"})
    with pytest.raises(LocalMapError, match="not finite"):
        LocalMap.from_json(lm.to_json() | {"scale": -1.0})


@pytest.mark.parametrize("model", ["affine", "joint_quadratic"])
@pytest.mark.parametrize("tilt, posts", [(0, 2), (1, 3), (1, 4)])
def test_a_tilt_is_recovered_exactly_from_raised_features(
    model: str, tilt: int, posts: int
) -> None:
    rng = np.random.default_rng(17)
    truth = true_map(model, rng, True, eps=(0.2 * MM, -0.1 * MM), tilt=tilt)
    raised = dict(list(POSTS.items())[:posts])
    d = readings(truth, rng, features=FEATURES | raised)
    coordinates = CANDIDATES[model][0]
    assert d.z0 == pytest.approx(PLANE) and set(d.raised()) == set(raised)
    assert tilt_degree(d, coordinates) == tilt
    got = fit(d, model, True, origin=truth.origin)
    assert got.tilt_degree == tilt and got.height == pytest.approx(PLANE)
    for name in ("dx", "dy", "dtheta", "tx", "ty"):
        assert np.allclose(getattr(got, name), getattr(truth, name), atol=1e-11, rtol=0), name
    assert np.max(misses(got, d, "camera")) < 1e-12
    # without the posts the planar map is the same and has no tilt
    plane = fit(readings(truth, rng), model, True, origin=truth.origin)
    assert plane.tilt_degree == -1 and np.allclose(plane.dx, truth.dx, atol=1e-11, rtol=0)


def test_without_its_tilt_a_map_misses_raised_features_by_height_times_tilt() -> None:
    rng = np.random.default_rng(19)
    truth = true_map("affine", rng, True, tilt=0)
    d = readings(truth, rng, features=FEATURES | POSTS)
    posts = np.array([f in POSTS for f in d.feature])
    flat = fit(d.subset(~posts), "affine", True)  # the board's features only: no tilt
    expect = 0.025 * math.hypot(truth.tx[0], truth.ty[0])
    assert flat.tilt_degree == -1
    assert misses(flat, d.subset(posts), "camera") == pytest.approx(expect, rel=1e-3)
    assert np.max(misses(fit(d, "affine", True, origin=truth.origin), d, "camera")) < 1e-12


def test_raised_features_are_never_held_out_when_scoring() -> None:
    rng = np.random.default_rng(23)
    truth = true_map("quadratic", rng, True, tilt=1)
    d = readings(truth, rng, noise=0.001 * MM, features=FEATURES | POSTS)
    sc = score(d, "quadratic", True)
    assert sc.rms is not None and sc.rms < 0.005 * MM
    assert sc.parameters == parameters("quadratic", True, 1) == parameters("quadratic", True) + 6
    sel = select(d, XY_ONLY)
    assert sel.map.tilt_degree == 1
    s = d.coords("xy")  # the same field, about another origin
    assert np.abs(sel.map.tilt(s) - truth.tilt(s)).max() < 1e-4  # [m/m], 0.1 mrad


def test_the_tilt_applies_at_the_height_of_the_point_that_lands() -> None:
    rng = np.random.default_rng(29)
    lm = true_map("joint_quadratic", rng, True, tilt=1)
    flange = se3.pose(se3.rot_x(math.pi), (0.31, -0.36, 0.2))
    q = joints_of(flange[:2, 3])
    s = lm.coords(flange[:2, 3], q)[0]
    at_plane = predict(lm, flange, q)
    assert predict(lm, flange, q, PLANE) == pytest.approx(at_plane, abs=1e-15)
    up = predict(lm, flange, q, PLANE + 0.020)
    assert up[:2] - at_plane[:2] == pytest.approx(0.020 * lm.tilt(s), abs=1e-15)
    assert up[2] == at_plane[2]
    assert lm.delta_at(*s, PLANE + 0.020) == pytest.approx(tuple(up), abs=1e-15)
    # compensation: the point at `height` (a part's origin 20 mm under the TCF) lands
    T_e_vac = se3.trans(-0.054, -0.017, 0.130)
    goal = se3.pose(se3.rot_z(0.4) @ se3.rot_x(math.pi), (0.31, -0.36, PLANE + 0.020))

    def solve(T: np.ndarray) -> np.ndarray:
        return joints_of((T @ se3.inv(T_e_vac))[:2, 3])

    for height in (None, PLANE):
        T_cmd = compensate(lm, goal, T_e_vac, solve, "vacuum", iterations=6, height=height)
        fl = T_cmd @ se3.inv(T_e_vac)
        z = goal[2, 3] if height is None else height
        T_true = perturb(fl, predict(lm, fl, joints_of(fl[:2, 3]), z)) @ T_e_vac
        assert np.abs(T_true - goal).max() < 1e-13, height


def test_stored_models_with_a_tilt_round_trip_and_version_1_reads() -> None:
    lm = true_map("joint_quadratic", np.random.default_rng(31), lever=True, tilt=1)
    assert as_map(lm.to_json()) == lm
    v1 = {k: v for k, v in lm.to_json().items() if k not in ("tilt_degree", "height", "tx", "ty")}
    old = LocalMap.from_json(v1 | {"version": 1})
    assert old.tilt_degree == -1 and old.dx == lm.dx
    assert np.all(old.tilt((0.1, 0.2)) == 0.0)
    with pytest.raises(LocalMapError, match="tilt degree 1 needs 3, 3"):
        LocalMap.from_json(lm.to_json() | {"tx": [0.0]})
    with pytest.raises(LocalMapError, match="the camera's tilt needs 2 values"):
        LocalMap.from_json(lm.to_json() | {"camera_tilt": [0.0]})
    with pytest.raises(LocalMapError, match="version 6"):
        LocalMap.from_json(lm.to_json() | {"version": 6})


def test_the_harmonic_field_is_the_scaras_vectors_turning_with_its_joints() -> None:
    """Eq. (5): c + Rz(q1) a + Rz(q1 + q2) b, dtheta constant."""
    lm = LocalMap(
        "joint_harmonic",
        "harmonic",
        1,
        0,
        False,
        (0.0, 0.0),
        0.3,
        (1e-4, 2e-4, 3e-4),
        (-1e-4, 5e-5, 0.0),
        (),
    )
    q1, q2 = 0.7, -1.9
    c, a, b = np.array([1e-4, -1e-4]), np.array([2e-4, 5e-5]), np.array([3e-4, 0.0])
    expect = c + se3.rot_z(q1)[:2, :2] @ a + se3.rot_z(q1 + q2)[:2, :2] @ b
    assert lm.delta((q1, q2)) == pytest.approx([*expect, 0.0], abs=1e-18)
    assert lm.delta_at(q1, q2) == pytest.approx((*expect, 0.0), abs=1e-18)
    assert as_map(lm.to_json()) == lm and lm.parameters == 6


def test_selection_prefers_the_harmonic_map_for_a_harmonic_field() -> None:
    rng = np.random.default_rng(37)
    truth = true_map("joint_harmonic", rng, lever=True, size=5e-4, eps=(1e-4, 0.0))
    d = readings(truth, rng, noise=0.005 * MM, repeats=2)
    sel = select(d)
    assert sel.map.model == "joint_harmonic", [(s.model, s.rms) for s in sel.scores]

"""The camera TCF as a whole pose from one dot in tilted views: known answers without
noise, uncertainties that cover the error with noise, and the refusal of views that cannot
see the tilt (a SCARA's)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from robline.calibration.tcf.pose_fit import ReadingNoise, fit_camera_pose
from robline.errors import CalibrationError
from robline.geometry import pose, rot_x, rot_z, trans

#: noise-free: the pose recovered to [m], [rad]
EXACT_TOL = 1e-9
#: with noise: the error within this many standard uncertainties
K_SIGMA = 4.0
DOT = np.array([0.5, -0.05, 0.004])  #: the dot in m [m]
T_E_V0 = pose(rot_z(math.radians(-26.952)), (-0.046357, -0.088052, 0.18))  #: nominal camera


def true_camera() -> np.ndarray:
    """The nominal camera tilted 0.25 deg and 0.2 deg about e's X and Y, turned 0.2 deg,
    0.2 and -0.15 mm across (its object plane kept)."""
    w = np.radians([0.25, -0.2, 0.2])
    T = T_E_V0.copy()
    T[:3, :3] = pin.exp3(w) @ T[:3, :3]
    T[:3, 3] += T[:3, :3] @ np.array([0.2e-3, -0.15e-3, 0.0])
    return T


def views(tilts: bool, n: int = 24) -> list[np.ndarray]:
    """Flange poses looking at DOT: turned about the view, with tilts of 20-30 deg about
    horizontal axes in spread directions (else straight down), the dot up to 3 mm across
    and 5 mm along the view from the object plane."""
    out = []
    for i in range(n):
        R = rot_z(2 * math.pi * i / n) @ rot_x(math.pi)
        if tilts:
            phi = 2 * math.pi * ((0.618 * i) % 1.0)
            R = (
                pin.exp3(
                    np.array([math.cos(phi), math.sin(phi), 0.0]) * math.radians(20 + 5 * (i % 3))
                )
                @ R
            )
        R_v = R @ T_E_V0[:3, :3]
        off = np.array(
            [3e-3 * math.cos(1.7 * i), 3e-3 * math.sin(1.7 * i), 5e-3 * math.sin(2.3 * i)]
        )
        T_m_v = pose(R_v, DOT + R_v @ off)
        out.append(T_m_v @ np.linalg.inv(T_E_V0))
    return out


def readings(
    T_m_e: list[np.ndarray], T_e_v: np.ndarray, rng=None, sigma=0.0, dots=(DOT,), common=0.0
) -> list:
    """Each view's readings of `dots`: `sigma` [m] of noise per dot (the centroid's), and
    `common` [m] shared by the dots of a view (the robot's repeatability)."""
    out = []
    for T in T_m_e:
        shared = np.zeros(2) if rng is None else rng.normal(0.0, common, 2)
        view = []
        for d in dots:
            p = np.linalg.inv(T @ T_e_v) @ np.append(d, 1.0)
            noise = np.zeros(2) if rng is None else rng.normal(0.0, sigma, 2)
            view.append(tuple(p[:2] + noise + shared))
        out.append(view)
    return out


def test_a_tilted_camera_is_recovered_whole_from_tilted_views() -> None:
    T_true = true_camera()
    T_m_e = views(tilts=True)
    fit = fit_camera_pose(T_m_e, readings(T_m_e, T_true), T_E_V0, trans(*(DOT + 1e-3)))
    assert np.abs(fit.T_e_v - T_true).max() < EXACT_TOL
    assert np.abs(fit.dot_m - DOT).max() < EXACT_TOL and fit.residual_rms < EXACT_TOL


def test_its_uncertainties_cover_its_errors_with_noise() -> None:
    T_true = true_camera()
    T_m_e = views(tilts=True, n=30)
    rng = np.random.default_rng(5)
    fit = fit_camera_pose(T_m_e, readings(T_m_e, T_true, rng, 5e-6), T_E_V0, trans(*DOT))
    d = fit.T_e_v[:3, 3] - T_true[:3, 3]
    assert abs(d[0]) < K_SIGMA * fit.std_xy[0] and abs(d[1]) < K_SIGMA * fit.std_xy[1]
    tilt = math.acos(min(1.0, float(fit.T_e_v[:3, 2] @ T_true[:3, 2])))
    assert tilt < K_SIGMA * math.sqrt(2) * fit.std_tilt
    R = T_true[:3, :3].T @ fit.T_e_v[:3, :3]
    assert abs(math.atan2(R[1, 0], R[0, 0])) < K_SIGMA * fit.std_theta
    assert fit.residual_rms == pytest.approx(5e-6, rel=0.3)


def test_views_straight_down_cannot_see_the_tilt() -> None:
    T_m_e = views(tilts=False)
    with pytest.raises(CalibrationError, match=r"worst determined: (tilt|dot z)"):
        fit_camera_pose(T_m_e, readings(T_m_e, true_camera()), T_E_V0, trans(*DOT))


def test_a_dot_pattern_gives_the_turn_and_its_own_pose() -> None:
    """Three dots 6 and 4 mm apart on a plate turned 2 deg: the camera and the pattern's
    pose both recovered without noise; with noise the turn is far better than one dot's."""
    T_true = true_camera()
    P = np.array([[0.0, 0.0, 0.0], [6e-3, 0.0, 0.0], [0.0, 4e-3, 0.0]])
    T_m_p = pose(rot_z(math.radians(2.0)), DOT)
    dots = [T_m_p[:3, :3] @ p + DOT for p in P]
    T_m_e = views(tilts=True)
    fit = fit_camera_pose(T_m_e, readings(T_m_e, T_true, dots=dots), T_E_V0, trans(*DOT), P)
    assert np.abs(fit.T_e_v - T_true).max() < EXACT_TOL
    assert np.abs(fit.T_m_pattern - T_m_p).max() < EXACT_TOL
    # the robot's 8 um in every view, the centroids' 0.35 um per dot: the pattern's dots
    # turn with the image, the robot's noise shifts them all alike
    rng = np.random.default_rng(6)
    one = fit_camera_pose(
        T_m_e, readings(T_m_e, T_true, rng, 0.35e-6, common=8e-6), T_E_V0, trans(*DOT)
    )
    three = fit_camera_pose(
        T_m_e,
        readings(T_m_e, T_true, rng, 0.35e-6, dots, 8e-6),
        T_E_V0,
        trans(*DOT),
        P,
        noise=ReadingNoise(position=8e-6, own=0.35e-6),
    )
    assert three.std_theta < one.std_theta / 3 and three.std_tilt < one.std_tilt / 3
    for fit in (one, three):
        R = T_true[:3, :3].T @ fit.T_e_v[:3, :3]
        assert abs(math.atan2(R[1, 0], R[0, 0])) < K_SIGMA * fit.std_theta


def test_a_dot_not_read_in_a_view_is_left_out() -> None:
    """A pattern dot out of view (NaN) in some views: the pose still exact without noise;
    a view that read no dot at all is refused, named."""
    T_true = true_camera()
    P = np.array([[0.0, 0.0, 0.0], [6e-3, 0.0, 0.0], [0.0, 4e-3, 0.0]])
    T_m_p = pose(rot_z(math.radians(2.0)), DOT)
    dots = [T_m_p[:3, :3] @ p + DOT for p in P]
    T_m_e = views(tilts=True)
    seen = [list(v) for v in readings(T_m_e, T_true, dots=dots)]
    for k in (2, 7, 11):
        seen[k][1] = (math.nan, math.nan)
    noise = ReadingNoise(position=8e-6, own=0.35e-6, rotation=3e-5)
    fit = fit_camera_pose(T_m_e, seen, T_E_V0, trans(*DOT), P, noise=noise)
    assert np.abs(fit.T_e_v - T_true).max() < EXACT_TOL
    assert np.abs(fit.T_m_pattern - T_m_p).max() < EXACT_TOL
    seen[4] = [(math.nan, math.nan)] * 3
    with pytest.raises(CalibrationError, match="view 5 has no reading"):
        fit_camera_pose(T_m_e, seen, T_E_V0, trans(*DOT), P, noise=noise)


def test_the_robots_turn_in_the_weights_covers_the_error() -> None:
    """Readings with the robot's shift and turn per view (its turn moves each dot by its
    lever from the flange): weighted by that covariance, the error is within the fit's
    standard uncertainties."""
    T_true = true_camera()
    P = np.array([[i * 2.5e-3, j * 2.5e-3, 0.0] for j in range(3) for i in range(4)])
    T_m_p = pose(rot_z(math.radians(2.0)), DOT)
    dots = [T_m_p[:3, :3] @ p + DOT for p in P]
    T_m_e = views(tilts=True, n=30)
    rng = np.random.default_rng(11)
    sp, sr, own = 8e-6, 2.8e-5, 0.5e-6
    seen = []
    for T in T_m_e:  # the robot really at T perturbed, the readings of where it is
        d = rng.standard_normal(6)
        T_real = pose(pin.exp3(d[3:] * sr) @ T[:3, :3], T[:3, 3] + d[:3] * sp)
        seen.append(
            [
                tuple(
                    (np.linalg.inv(T_real @ T_true) @ np.append(x, 1.0))[:2] + rng.normal(0, own, 2)
                )
                for x in dots
            ]
        )
    fit = fit_camera_pose(
        T_m_e, seen, T_E_V0, trans(*DOT), P, noise=ReadingNoise(sp, own, rotation=sr)
    )
    R = T_true[:3, :3].T @ fit.T_e_v[:3, :3]
    assert abs(math.atan2(R[1, 0], R[0, 0])) < K_SIGMA * fit.std_theta
    tilt = math.acos(min(1.0, float(fit.T_e_v[:3, 2] @ T_true[:3, 2])))
    assert tilt < K_SIGMA * fit.std_tilt
    d_xy = fit.T_e_v[:2, 3] - T_true[:2, 3]
    assert np.all(np.abs(d_xy) < K_SIGMA * np.asarray(fit.std_xy))

"""TCF calibration maths against a simulated truth (paper eqs. 5-23, DESIGN §4.1-4.3).

A SCARA-like robot: flange Z vertical pointing down (R_m_e = Rz(psi) Rx(pi)). Exact
measurements are synthesised from a known T_e_v / T_e_tcf and a fixed dot / tablet;
noise: dot 0.005 mm per axis, tablet 0.02 mm per axis, flange positions 0.025 mm
ISO 9283 RP (≈ 0.0069 mm per axis).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robline.calibration.tcf.closed_form import camera_tcf, column_stats, population_stats, tool_tcf
from robline.calibration.tcf.lsq import fit_camera_tcf, fit_tool_tcf
from robline.errors import CalibrationError
from robline.geometry import se3

EXACT_TOL = 1e-12  # [m], [rad]: noise-free closed form
FIT_EXACT_TOL = 1e-10  # [m], [rad]: noise-free Gauss-Newton fit
SIGMA_DOT = 0.005e-3  # [m] per axis
SIGMA_TABLET = 0.02e-3  # [m] per axis
RP = 0.025e-3  # [m] ISO 9283 repeatability: mean + 3 std of the distance (3-D Gaussian)
SIGMA_ROBOT = RP / (2 * math.sqrt(2 / math.pi) + 3 * math.sqrt(3 - 8 / math.pi))
STD_RATIO_BAND = (0.8, 1.25)  # empirical / predicted standard deviation
MEAN_SIGMAS = 4.0  # bias bound in standard errors of the mean
TABLE_MEAN_TOL = 1e-6  # [mm], [deg]: the paper prints 6 decimals
TABLE_STD_TOL = 5e-6  # [mm], [deg]: printed std vs ddof=0 from the printed (rounded) rows

DOWN = se3.rot_x(math.pi)


def flange(psi: float, p: np.ndarray) -> np.ndarray:
    """SCARA flange pose: Z down, turned by psi about the vertical."""
    return se3.pose(se3.rot_z(psi) @ DOWN, p)


def true_camera(rng: np.random.Generator, z_sign: int) -> np.ndarray:
    x, y = rng.uniform(-0.12, 0.12, 2)
    R = se3.rot_z(rng.uniform(-math.pi, math.pi)) @ np.diag([1.0, z_sign, z_sign])
    return se3.pose(R, (x, y, rng.uniform(0.05, 0.3)))


def view(dot: np.ndarray, T_e_c: np.ndarray, psi: float, offset: np.ndarray) -> np.ndarray:
    """Flange pose turned by psi with the TCF origin at dot + offset (offset in m's x, y)."""
    R = se3.rot_z(psi) @ DOWN
    return se3.pose(R, dot + np.append(offset, 0.0) - R @ T_e_c[:3, 3])


def paper_triple(T1: np.ndarray, d: float, alpha: float, centre: np.ndarray) -> list[np.ndarray]:
    """Configurations 1, 2 (X move by d), 3 (turn by alpha about the flange Z through the
    e-frame point `centre`, so the dot stays in view)."""
    T3 = T1 @ se3.trans(*centre) @ se3.pose(se3.rot_z(alpha), (0, 0, 0)) @ se3.trans(*-centre)
    return [T1, T1 @ se3.trans(d, 0.0, 0.0), T3]


def measure_dot(
    T_m_e: np.ndarray, T_e_v: np.ndarray, dot: np.ndarray, exact: bool = True
) -> np.ndarray:
    v = se3.inv(T_m_e @ T_e_v) @ np.append(dot, 1.0)
    assert not exact or abs(v[2]) < EXACT_TOL  # the dot lies in the object plane
    return v[:2]


def measure_stylus(T_m_e: np.ndarray, T_e_t: np.ndarray, T_m_D: np.ndarray) -> np.ndarray:
    return (se3.inv(T_m_D) @ T_m_e @ T_e_t @ np.array([0, 0, 0, 1.0]))[:2]


def jitter(T: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The flange where it really is: the reported pose off by the robot's repeatability."""
    J = T.copy()
    J[:3, 3] += rng.normal(0.0, SIGMA_ROBOT, 3)
    return J


def camera_case(rng, z_sign, d=8e-3, alpha=None, centre_err=2e-3):
    """A true camera, a dot, and the three reported flange poses of the paper."""
    T_e_v = true_camera(rng, z_sign)
    dot = np.array([rng.uniform(0.2, 0.5), rng.uniform(-0.3, 0.3), rng.uniform(0.0, 0.1)])
    T1 = view(dot, T_e_v, rng.uniform(-math.pi, math.pi), rng.uniform(-2e-3, 2e-3, 2))
    if alpha is None:
        alpha = rng.choice([-1, 1]) * rng.uniform(math.radians(10), math.radians(170))
    centre = T_e_v[:3, 3] + np.append(rng.uniform(-centre_err, centre_err, 2), 0.0)
    return T_e_v, dot, paper_triple(T1, d, alpha, centre)


def tool_case(rng, z_sign, d=8e-3, alpha=None):
    T_e_t = se3.trans(*rng.uniform(-0.1, 0.1, 2), rng.uniform(0.05, 0.2))
    R_D = se3.rot_z(rng.uniform(-math.pi, math.pi)) @ (DOWN if z_sign == 1 else np.eye(3))
    T_m_D = se3.pose(R_D, (rng.uniform(0.2, 0.5), rng.uniform(-0.3, 0.3), rng.uniform(0, 0.1)))
    T1 = view(T_m_D[:3, 3], T_e_t, rng.uniform(-math.pi, math.pi), rng.uniform(-0.05, 0.05, 2))
    if alpha is None:
        alpha = rng.choice([-1, 1]) * rng.uniform(math.radians(10), math.radians(170))
    return T_e_t, T_m_D, paper_triple(T1, d, alpha, T_e_t[:3, 3])


def angle_err(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


# ---------------------------------------------------------------- exact recovery


@pytest.mark.parametrize("z_sign", [1, -1])
def test_camera_closed_form_recovers_truth_exactly(z_sign):
    rng = np.random.default_rng(5 + z_sign)
    for _ in range(300):
        T_e_v, dot, T = camera_case(rng, z_sign, d=rng.uniform(1e-3, 10e-3))
        v = [measure_dot(Ti, T_e_v, dot) for Ti in T]
        tcf = camera_tcf(T, v, T_e_v[2, 3], z_sign=z_sign)
        assert np.abs(tcf.pose() - T_e_v).max() < EXACT_TOL
        assert abs(tcf.residual) < EXACT_TOL and abs(tcf.scale_residual) < EXACT_TOL


def test_camera_theta_has_no_180_degree_ambiguity():
    rng = np.random.default_rng(11)
    for theta in np.linspace(-math.pi, math.pi, 13)[:-1]:
        T_e_v = se3.pose(se3.rot_z(theta), (0.05, -0.03, 0.2))
        dot = np.array([0.3, 0.1, 0.0])
        T = paper_triple(view(dot, T_e_v, rng.uniform(-3, 3), np.zeros(2)), 5e-3, 1.0, T_e_v[:3, 3])
        tcf = camera_tcf(T, [measure_dot(Ti, T_e_v, dot) for Ti in T], 0.2)
        assert angle_err(tcf.theta, theta) < EXACT_TOL
        # the paper's eq. 11 atan(dY/dX) would be off by pi for half of these angles
        dv = measure_dot(T[1], T_e_v, dot) - measure_dot(T[0], T_e_v, dot)
        assert angle_err(math.atan2(dv[1], -dv[0]), theta) < EXACT_TOL


def test_camera_closed_form_with_wrong_z_sign_is_wrong():
    rng = np.random.default_rng(2)
    T_e_v, dot, T = camera_case(rng, -1)
    v = [measure_dot(Ti, T_e_v, dot) for Ti in T]
    assert np.abs(camera_tcf(T, v, T_e_v[2, 3], z_sign=1).pose() - T_e_v).max() > 1e-3


@pytest.mark.parametrize("z_sign", [1, -1])
def test_tool_closed_form_recovers_truth_exactly_without_tablet_pose(z_sign):
    rng = np.random.default_rng(21 + z_sign)
    for _ in range(300):
        T_e_t, T_m_D, T = tool_case(rng, z_sign, d=rng.uniform(1e-3, 10e-3))
        r = [measure_stylus(Ti, T_e_t, T_m_D) for Ti in T]
        tcf = tool_tcf(T, r, T_e_t[2, 3], z_sign=z_sign)
        assert np.abs(tcf.pose() - T_e_t).max() < EXACT_TOL
        assert abs(tcf.residual) < EXACT_TOL and abs(tcf.scale_residual) < EXACT_TOL
        # any other tablet pose in the plane gives other readings and the same TCF
        T_m_D2 = se3.pose(se3.rot_z(rng.uniform(-3, 3)), rng.uniform(-0.2, 0.2, 3)) @ T_m_D
        r2 = [measure_stylus(Ti, T_e_t, T_m_D2) for Ti in T]
        assert np.abs(np.array(r2) - np.array(r)).max() > 1e-3
        assert np.abs(tool_tcf(T, r2, T_e_t[2, 3], z_sign=z_sign).pose() - T_e_t).max() < EXACT_TOL


def random_views(rng, T_e_c, centre, n, spread=math.radians(90), offset=3e-3):
    psi0 = rng.uniform(-math.pi, math.pi)
    return [
        view(centre, T_e_c, psi0 + rng.uniform(-spread, spread), rng.uniform(-offset, offset, 2))
        for _ in range(n)
    ]


@pytest.mark.parametrize("z_sign", [1, -1])
def test_camera_fit_recovers_truth_exactly(z_sign):
    rng = np.random.default_rng(31 + z_sign)
    for _ in range(50):
        T_e_v, dot, _ = camera_case(rng, z_sign)
        T = random_views(rng, T_e_v, dot, int(rng.integers(3, 40)))
        fit = fit_camera_tcf(
            T, [measure_dot(Ti, T_e_v, dot) for Ti in T], T_e_v[2, 3], z_sign=z_sign
        )
        assert np.abs(fit.pose() - T_e_v).max() < FIT_EXACT_TOL
        assert np.abs(fit.dot_m - dot).max() < FIT_EXACT_TOL
        assert fit.residual_rms < FIT_EXACT_TOL


@pytest.mark.parametrize("z_sign", [1, -1])
def test_tool_fit_recovers_truth_and_tablet_exactly(z_sign):
    rng = np.random.default_rng(41 + z_sign)
    for _ in range(50):
        T_e_t, T_m_D, _ = tool_case(rng, z_sign)
        T = random_views(rng, T_e_t, T_m_D[:3, 3], int(rng.integers(3, 40)), offset=0.05)
        r = [measure_stylus(Ti, T_e_t, T_m_D) for Ti in T]
        fit = fit_tool_tcf(T, r, T_e_t[2, 3], z_sign=z_sign)
        assert np.abs(fit.pose() - T_e_t).max() < FIT_EXACT_TOL
        assert np.abs(fit.T_m_D[:3, :3] - T_m_D[:3, :3]).max() < FIT_EXACT_TOL
        # the tablet origin is found in the plane (its height is not observable)
        assert np.abs(fit.T_m_D[:2, 3] - T_m_D[:2, 3]).max() < FIT_EXACT_TOL


# ---------------------------------------------------------------- noise


def noisy_camera_triple(rng, T_e_v, dot, T):
    """Dot readings at the reported poses T: flange off by repeatability, dot by noise."""
    return [
        measure_dot(jitter(Ti, rng), T_e_v, dot, exact=False) + rng.normal(0, SIGMA_DOT, 2)
        for Ti in T
    ]


def test_camera_closed_form_noise_matches_linear_propagation():
    """Over many seeds the error of eq. 9-11 is unbiased with the spread linear error
    propagation predicts from the dot and flange noise."""
    rng = np.random.default_rng(7)
    T_e_v, dot, T = camera_case(rng, 1, d=8e-3, alpha=math.radians(90))
    z = T_e_v[2, 3]
    v0 = np.array([measure_dot(Ti, T_e_v, dot) for Ti in T])
    truth = np.array([T_e_v[0, 3], T_e_v[1, 3], math.atan2(T_e_v[1, 0], T_e_v[0, 0])])

    def f(v, T):
        t = camera_tcf(T, v, z)
        return np.array([t.x, t.y, t.theta])

    h, var = 1e-7, np.zeros(3)
    for k in range(6):  # dot readings
        dv = v0.copy()
        dv.flat[k] += h
        var += ((f(dv, T) - truth) / h) ** 2 * SIGMA_DOT**2
    for i in range(3):  # flange positions (a displaced flange = a displaced reading)
        for a in range(3):
            Ti = [t.copy() for t in T]
            Ti[i][a, 3] += h
            var += ((f(v0, Ti) - truth) / h) ** 2 * SIGMA_ROBOT**2
    errs = np.array([f(noisy_camera_triple(rng, T_e_v, dot, T), T) - truth for _ in range(600)])
    ratio = errs.std(axis=0) / np.sqrt(var)
    assert np.all((ratio > STD_RATIO_BAND[0]) & (ratio < STD_RATIO_BAND[1])), ratio
    assert np.all(np.abs(errs.mean(axis=0)) < MEAN_SIGMAS * np.sqrt(var / len(errs)))


def camera_repeats(rng, T_e_v, dot, repeats=10, alpha=math.radians(90), d=8e-3):
    """Ten paper runs from slightly different starts: reported poses and noisy readings."""
    poses, dots = [], []
    for _ in range(repeats):
        T1 = view(dot, T_e_v, rng.uniform(-0.3, 0.3), rng.uniform(-1e-3, 1e-3, 2))
        T = paper_triple(T1, d, alpha, T_e_v[:3, 3] + np.append(rng.normal(0, 1e-3, 2), 0))
        poses += T
        dots += noisy_camera_triple(rng, T_e_v, dot, T)
    return poses, dots


def pair_views(rng, T_e_c, centre, n, radius=4e-3, spread=math.radians(90)):
    """n/2 turns spread over +-spread, each seen twice with the dot at opposite points
    `radius` from the view centre (the same excursion as the paper's 8 mm move)."""
    out = []
    for psi in np.linspace(-spread, spread, n // 2):
        f = rng.uniform(-math.pi, math.pi)
        o = radius * np.array([math.cos(f), math.sin(f)])
        out += [view(centre, T_e_c, psi, o), view(centre, T_e_c, psi, -o)]
    return out


CAMERA_TRUTH = se3.pose(se3.rot_z(math.radians(-27.0)), (-46.357e-3, -88.052e-3, 0.25))
CAMERA_DOT = np.array([0.35, 0.05, 0.02])
RUNS = 150


def rms(errors) -> np.ndarray:
    return np.sqrt(np.mean(np.square(errors), axis=0))


def test_camera_fit_against_mean_of_ten_closed_forms():
    """Per run: 10 paper triples (30 configurations) -> mean of the 10 closed forms, and
    the fit over the same 30; the fit over 24 / 48 designed configurations (turns over
    +-90°, dot at +-4 mm in the view). RMS true errors over RUNS runs."""
    rng = np.random.default_rng(3)
    truth = np.array([CAMERA_TRUTH[0, 3], CAMERA_TRUTH[1, 3], math.radians(-27.0)])
    cf_err, same_err, same_std, err24, err48 = [], [], [], [], []
    for _ in range(RUNS):
        poses, dots = camera_repeats(rng, CAMERA_TRUTH, CAMERA_DOT)
        cf = np.array(
            [
                [t.x, t.y, t.theta]
                for t in (
                    camera_tcf(poses[k : k + 3], dots[k : k + 3], 0.25) for k in range(0, 30, 3)
                )
            ]
        )
        cf_err.append(cf.mean(axis=0) - truth)
        fit = fit_camera_tcf(poses, dots, 0.25)
        assert fit.n_configurations == 30
        # the residuals kept are the ones the RMS is of
        assert fit.residuals.shape == (30, 2)
        assert math.sqrt(np.mean(fit.residuals**2)) == pytest.approx(fit.residual_rms)
        same_err.append(np.array([fit.x, fit.y, fit.theta]) - truth)
        same_std.append([fit.std_x, fit.std_y, fit.std_theta])
        for n, acc in ((24, err24), (48, err48)):
            T = pair_views(rng, CAMERA_TRUTH, CAMERA_DOT, n)
            fit = fit_camera_tcf(T, noisy_camera_triple(rng, CAMERA_TRUTH, CAMERA_DOT, T), 0.25)
            acc.append(np.array([fit.x, fit.y, fit.theta]) - truth)
    cf_rms = rms(cf_err)
    # same 30 configurations: x, y better; theta about as good (the mean of the paper's
    # theta from the 1 -> 2 moves is nearly efficient for that data)
    assert np.all(rms(same_err)[:2] < cf_rms[:2]), (rms(same_err), cf_rms)
    assert rms(same_err)[2] < 1.1 * cf_rms[2], (rms(same_err), cf_rms)
    # 24 designed configurations: x, y better with fewer configurations; 48: all better
    assert np.all(rms(err24)[:2] < cf_rms[:2]), (rms(err24), cf_rms)
    assert np.all(rms(err48) < cf_rms), (rms(err48), cf_rms)
    # the fit's own standard uncertainties match its true spread
    ratio = rms(same_err) / rms(same_std)
    assert np.all((ratio > STD_RATIO_BAND[0]) & (ratio < STD_RATIO_BAND[1])), ratio


def test_tool_fit_beats_mean_of_ten_closed_forms():
    rng = np.random.default_rng(4)
    T_e_t = se3.trans(-54.09e-3, -17.18e-3, 0.12)
    T_m_D = se3.pose(se3.rot_z(0.4), (0.3, -0.1, 0.0))
    cf_err, fit_err = [], []
    for _ in range(60):
        poses, reads = [], []
        for _ in range(10):
            T1 = view(T_m_D[:3, 3], T_e_t, rng.uniform(-0.3, 0.3), rng.uniform(-5e-3, 5e-3, 2))
            T = paper_triple(T1, 20e-3, math.radians(90), T_e_t[:3, 3])
            poses += T
            reads += [
                measure_stylus(jitter(Ti, rng), T_e_t, T_m_D) + rng.normal(0, SIGMA_TABLET, 2)
                for Ti in T
            ]
        cf = np.array(
            [
                [t.x, t.y]
                for t in (
                    tool_tcf(poses[k : k + 3], reads[k : k + 3], 0.12, z_sign=-1)
                    for k in range(0, 30, 3)
                )
            ]
        )
        fit = fit_tool_tcf(poses, reads, 0.12, z_sign=-1)
        cf_err.append(cf.mean(axis=0) - T_e_t[:2, 3])
        fit_err.append(np.array([fit.x, fit.y]) - T_e_t[:2, 3])
    cf_rms = np.sqrt(np.mean(np.square(cf_err), axis=0))
    fit_rms = np.sqrt(np.mean(np.square(fit_err), axis=0))
    assert np.all(fit_rms < cf_rms), (fit_rms, cf_rms)


# ---------------------------------------------------------------- degenerate set-ups


def exact_triple(d=8e-3, alpha=math.radians(90), z_sign=1):
    rng = np.random.default_rng(0)
    T_e_v, dot, T = camera_case(rng, z_sign, d=d, alpha=alpha)
    return T, [measure_dot(Ti, T_e_v, dot) for Ti in T], T_e_v


@pytest.mark.parametrize("solver", [camera_tcf, tool_tcf])
def test_closed_forms_refuse_degenerate_setups(solver):
    T, v, _T_e_v = exact_triple(alpha=math.radians(2))
    with pytest.raises(
        CalibrationError,
        match=r"rotation about the joint Z .* 2\.0000°.*by "
        r"3\.0000°",
    ):
        solver(T, v, 0.1)
    T, v, _ = exact_triple(d=0.1e-3)
    with pytest.raises(
        CalibrationError,
        match=r"move along the flange X .* 0\.1000 mm.*by "
        r"0\.4000 mm",
    ):
        solver(T, v, 0.1)
    T, v, _ = exact_triple()
    T2 = [T[0], T[1] @ se3.pose(se3.rot_z(0.01), (0, 0, 0)), T[2]]
    with pytest.raises(CalibrationError, match="configuration 2 must only translate"):
        solver(T2, v, 0.1)
    T3 = [T[0], T[1], T[2] @ se3.pose(se3.rot_x(0.05), (0, 0, 0))]
    with pytest.raises(CalibrationError, match="configuration 3 must turn about the joint Z"):
        solver(T3, v, 0.1)
    with pytest.raises(CalibrationError, match="expected 3 flange poses"):
        solver(T[:2], v, 0.1)
    with pytest.raises(CalibrationError, match=r"expected 3 finite"):
        solver(T, v[:2], 0.1)
    with pytest.raises(CalibrationError, match="z_sign"):
        solver(T, v, 0.1, z_sign=0)


@pytest.mark.parametrize("fit", [fit_camera_tcf, fit_tool_tcf])
def test_fits_refuse_degenerate_setups(fit):
    rng = np.random.default_rng(9)
    T_e_v, dot, _ = camera_case(rng, 1)
    meas = lambda T: [measure_dot(Ti, T_e_v, dot) for Ti in T]  # noqa: E731
    T = random_views(rng, T_e_v, dot, 10, spread=math.radians(1))
    with pytest.raises(CalibrationError, match=r"turn about the joint Z by at most"):
        fit(T, meas(T), 0.1)
    psi = 0.3
    T = [view(dot, T_e_v, psi + k * 0.5, np.zeros(2)) for k in range(3)]
    T = [se3.trans(*(T[0][:3, 3] - Ti[:3, 3])) @ Ti for Ti in T]  # pure turns of the flange
    with pytest.raises(CalibrationError, match=r"flange moves by at most 0\.0000 mm"):
        fit(T, meas(T), 0.1)
    T = random_views(rng, T_e_v, dot, 2)
    T = [T[0], T[1], T[0]]  # a repeated configuration adds nothing
    with pytest.raises(CalibrationError, match="rank-deficient"):
        fit(T, meas(T), 0.1)
    with pytest.raises(CalibrationError, match="at least 3 configurations"):
        fit(T[:2], meas(T[:2]), 0.1)
    tilted = random_views(rng, T_e_v, dot, 5)
    tilted[2] = tilted[2] @ se3.pose(se3.rot_y(0.1), (0, 0, 0))
    with pytest.raises(CalibrationError, match="flange Z axes must be parallel"):
        fit(tilted, meas(random_views(rng, T_e_v, dot, 5)), 0.1)


# ---------------------------------------------------------------- statistics

TABLE_I = np.array(
    [
        [-46.350300, -88.038078, -27.048596],
        [-46.356750, -88.047714, -26.946753],
        [-46.359779, -88.046516, -26.797978],
        [-46.354568, -88.052582, -27.017435],
        [-46.348026, -88.066490, -26.997996],
        [-46.363510, -88.061516, -26.992614],
        [-46.362331, -88.056442, -26.852039],
        [-46.364265, -88.041992, -26.900480],
        [-46.353237, -88.046227, -26.961149],
        [-46.357750, -88.059761, -27.009386],
    ]
)
TABLE_I_MEAN = (-46.357052, -88.051732, -26.952443)
TABLE_I_STD = (0.005264, 0.008692, 0.075597)
TABLE_II = np.array(
    [
        [-54.047077, -17.161591],
        [-54.063084, -17.177086],
        [-54.048439, -17.152706],
        [-54.140965, -17.193359],
        [-54.085217, -17.215057],
        [-54.137531, -17.248152],
        [-54.123566, -17.174816],
        [-54.116657, -17.165077],
        [-54.066551, -17.164625],
        [-54.066856, -17.141228],
    ]
)
TABLE_II_MEAN = (-54.089594, -17.179370)
TABLE_II_STD = (0.034777, 0.030215)


def test_population_stats_reproduce_table_i_x_column():
    mean, std = population_stats(TABLE_I[:, 0])
    assert isinstance(mean, float) and isinstance(std, float)
    assert abs(mean - TABLE_I_MEAN[0]) < TABLE_MEAN_TOL
    assert abs(std - TABLE_I_STD[0]) < TABLE_STD_TOL
    assert abs(np.std(TABLE_I[:, 0], ddof=1) - TABLE_I_STD[0]) > 10 * TABLE_STD_TOL


@pytest.mark.parametrize(
    "rows, mean, std",
    [(TABLE_I, TABLE_I_MEAN, TABLE_I_STD), (TABLE_II, TABLE_II_MEAN, TABLE_II_STD)],
)
def test_column_stats_reproduce_summary_rows(rows, mean, std):
    stats = column_stats(rows)
    assert np.abs(stats.mean - np.array(mean)).max() < TABLE_MEAN_TOL
    assert np.abs(stats.std - np.array(std)).max() < TABLE_STD_TOL


def test_population_stats_refuse_bad_samples():
    with pytest.raises(CalibrationError, match="non-empty"):
        population_stats([])
    with pytest.raises(CalibrationError, match="finite"):
        population_stats([1.0, math.nan])


def test_fits_expose_a_wrong_z_sign_in_their_residual():
    """Three configurations cannot tell a mirrored frame; a fit over more can."""
    rng = np.random.default_rng(13)
    T_e_v, dot, _ = camera_case(rng, -1)
    T = random_views(rng, T_e_v, dot, 12)
    v = [measure_dot(Ti, T_e_v, dot) for Ti in T]
    assert fit_camera_tcf(T, v, T_e_v[2, 3], z_sign=-1).residual_rms < FIT_EXACT_TOL
    assert fit_camera_tcf(T, v, T_e_v[2, 3], z_sign=1).residual_rms > 1e-4
    T_e_t, T_m_D, _ = tool_case(rng, -1)
    T = random_views(rng, T_e_t, T_m_D[:3, 3], 12, offset=0.05)
    r = [measure_stylus(Ti, T_e_t, T_m_D) for Ti in T]
    assert fit_tool_tcf(T, r, T_e_t[2, 3], z_sign=-1).residual_rms < FIT_EXACT_TOL
    assert fit_tool_tcf(T, r, T_e_t[2, 3], z_sign=1).residual_rms > 1e-4

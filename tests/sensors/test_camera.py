"""The camera: rendered dot images (robline.sim.camera) read back by the dot finder
(robline.sensors.camera) against the rendered centres, failure cases, and the vision frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from robline.errors import (
    CameraError,
    DotAtBorderError,
    DotNotFoundError,
    MultipleDotsError,
    RoblineError,
)
from robline.sensors.camera import (
    CameraModel,
    _components,
    _median,
    _plane_fit,
    _robust_level,
    find_dot,
    find_dot_near,
    find_dot_nearest,
    find_dot_of_pair,
)
from robline.sim.camera import render_dot, render_dots

#: the paper's low-resolution camera, (width, height) [px]
IMAGE_SIZE = (300, 240)
RADIUS_PX = 10.0
BLUR_PX = 0.8
#: moderate pixel noise [grey levels]
NOISE = 2.0
#: number of random sub-pixel positions for the accuracy statistics
N_POSITIONS = 240
#: the target: radial RMS centroid error at moderate noise [px]
RMS_TOL_PX = 0.02
#: no single position may miss by more than this at moderate noise [px] (≈ 5 sigma)
WORST_TOL_PX = 0.05
#: |mean error| per axis [px]: ≈ 5 standard errors of the mean at moderate noise
BIAS_TOL_PX = 0.002
#: noise-free error floor (renderer coverage + 8-bit quantisation) [px]
NOISE_FREE_TOL_PX = 0.005
#: the reported sigma must match the measured scatter within this factor
SIGMA_RATIO_TOL = 0.25
#: round-trip pixel ↔ vision [px]
ROUND_TRIP_TOL_PX = 1e-9


def _errors(
    rng: np.random.Generator, noise: float, n: int = N_POSITIONS, pixel_ratio: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) centroid errors [px] and (n, 2) reported sigmas [px] at random positions."""
    errs, sigmas = [], []
    for _ in range(n):
        c = (150.0 + rng.uniform(-60.0, 60.0), 120.0 + rng.uniform(-50.0, 50.0))
        img = render_dot(
            c,
            RADIUS_PX,
            IMAGE_SIZE,
            rng=rng,
            blur_sigma_px=BLUR_PX,
            noise_sigma=noise,
            pixel_ratio=pixel_ratio,
        )
        m = find_dot(img)
        errs.append((m.x_px - c[0], m.y_px - c[1]))
        sigmas.append((m.sigma_x_px, m.sigma_y_px))
    return np.array(errs), np.array(sigmas)


def _summary(e: np.ndarray) -> tuple[float, float]:
    r = np.hypot(e[:, 0], e[:, 1])
    return float(np.sqrt(np.mean(r**2))), float(r.max())


# --- the renderer ---------------------------------------------------------------------------


def test_render_is_a_real_uint8_image_reproducible_from_the_seed() -> None:
    a = render_dot((150.3, 120.6), RADIUS_PX, IMAGE_SIZE, rng=np.random.default_rng(7))
    b = render_dot((150.3, 120.6), RADIUS_PX, IMAGE_SIZE, rng=np.random.default_rng(7))
    assert a.shape == (240, 300) and a.dtype == np.uint8
    assert np.array_equal(a, b)
    assert abs(float(np.median(a)) - 40.0) <= 1.0 and a.max() >= 195


def test_render_coverage_integrates_to_the_disc_area_and_clips() -> None:
    rng = np.random.default_rng(0)
    img = render_dot(
        (100.37, 80.81),
        RADIUS_PX,
        IMAGE_SIZE,
        rng=rng,
        blur_sigma_px=0.0,
        noise_sigma=0.0,
        background=0.0,
        foreground=250.0,
    )
    area = img.astype(float).sum() / 250.0
    #: 8-bit rounding of ≈ 60 edge pixels, each off by at most 1/500 of a pixel area [px²]
    assert area == pytest.approx(np.pi * RADIUS_PX**2, abs=0.2)
    hot = render_dot(
        (100.0, 80.0), RADIUS_PX, IMAGE_SIZE, rng=rng, foreground=400.0, noise_sigma=20.0
    )
    assert hot.max() == 255 and hot.min() >= 0


def test_pixel_ratio_squeezes_the_dot_along_rows() -> None:
    img = render_dot(
        (150.5, 120.5),
        RADIUS_PX,
        IMAGE_SIZE,
        rng=np.random.default_rng(0),
        blur_sigma_px=0.0,
        noise_sigma=0.0,
        pixel_ratio=2.0,
    )
    rows = np.nonzero(img[:, 150] > 120)[0]
    cols = np.nonzero(img[120, :] > 120)[0]
    assert len(cols) == 20 and len(rows) == 10  # 2·r pixel widths, 2·r/ratio pixel heights


# --- the dot finder against the rendered centres -------------------------------------------


def test_centroid_accuracy_at_moderate_noise() -> None:
    e, _ = _errors(np.random.default_rng(20261213), NOISE)
    rms, worst = _summary(e)
    print(
        f"\ncentroid at noise {NOISE} grey levels, {N_POSITIONS} positions: "
        f"RMS {rms:.4f} px, worst {worst:.4f} px, mean {e.mean(axis=0)} px"
    )
    assert rms <= RMS_TOL_PX
    assert worst <= WORST_TOL_PX


def test_centroid_is_free_of_bias() -> None:
    e, _ = _errors(np.random.default_rng(11), NOISE)
    assert np.all(np.abs(e.mean(axis=0)) <= BIAS_TOL_PX), e.mean(axis=0)


def test_noise_free_error_floor_and_non_square_pixels() -> None:
    e, _ = _errors(np.random.default_rng(5), 0.0, n=60)
    assert _summary(e)[1] <= NOISE_FREE_TOL_PX
    e, _ = _errors(np.random.default_rng(6), 0.0, n=60, pixel_ratio=1.25)
    assert _summary(e)[1] <= NOISE_FREE_TOL_PX


def test_reported_sigma_matches_the_scatter_at_high_noise() -> None:
    e, s = _errors(np.random.default_rng(8), 5.0, n=160)
    rms, worst = _summary(e)
    print(
        f"\ncentroid at noise 5 grey levels, 160 positions: RMS {rms:.4f} px, worst {worst:.4f} px"
    )
    measured = np.sqrt(np.mean(e**2, axis=0))
    predicted = np.sqrt(np.mean(s**2, axis=0))
    assert np.all(np.abs(measured / predicted - 1.0) <= SIGMA_RATIO_TOL), (measured, predicted)


#: a strong shading gradient across the plate [grey levels per px] (60 levels over the image)
SHADING_PER_PX = (0.2, -0.1)


def test_shading_gradient_does_not_bias_the_centroid() -> None:
    rng = np.random.default_rng(14)
    yy, xx = np.mgrid[0:240, 0:300]
    shade = SHADING_PER_PX[0] * (xx - 150) + SHADING_PER_PX[1] * (yy - 120)
    errs = []
    for _ in range(40):
        c = (150.0 + rng.uniform(-60.0, 60.0), 120.0 + rng.uniform(-50.0, 50.0))
        img = render_dot(c, RADIUS_PX, IMAGE_SIZE, rng=rng, background=70.0, foreground=230.0)
        img = np.clip(img + shade, 0, 255).astype(np.uint8)
        m = find_dot(img)
        errs.append((m.x_px - c[0], m.y_px - c[1]))
    e = np.array(errs)
    assert _summary(e)[0] <= RMS_TOL_PX
    assert np.all(np.abs(e.mean(axis=0)) <= 3 * BIAS_TOL_PX)


def test_dark_dot_on_a_bright_plate() -> None:
    c = (141.27, 97.64)
    img = render_dot(
        c, RADIUS_PX, IMAGE_SIZE, rng=np.random.default_rng(3), background=200.0, foreground=40.0
    )
    m = find_dot(img, bright=False)
    assert np.hypot(m.x_px - c[0], m.y_px - c[1]) <= WORST_TOL_PX
    assert m.background == pytest.approx(200.0, abs=0.5)
    assert m.contrast == pytest.approx(160.0, abs=2.0)
    assert m.area_px == pytest.approx(np.pi * RADIUS_PX**2, rel=0.02)


# --- failures -------------------------------------------------------------------------------


def test_blank_images_have_no_dot() -> None:
    rng = np.random.default_rng(1)
    with pytest.raises(DotNotFoundError):
        find_dot(render_dots([], RADIUS_PX, IMAGE_SIZE, rng=rng))
    with pytest.raises(DotNotFoundError):
        find_dot(np.full((240, 300), 40, dtype=np.uint8))
    with pytest.raises(DotNotFoundError):  # a dot wholly outside the image
        find_dot(render_dot((-40.0, 120.0), RADIUS_PX, IMAGE_SIZE, rng=rng))


def test_two_dots_are_refused() -> None:
    img = render_dots(
        [(100.0, 120.0), (200.5, 110.2)], RADIUS_PX, IMAGE_SIZE, rng=np.random.default_rng(2)
    )
    with pytest.raises(MultipleDotsError) as err:
        find_dot(img)
    assert len(err.value.centres_px) == 2 and "2 blobs" in str(err.value)
    assert isinstance(err.value, CameraError) and isinstance(err.value, RoblineError)


@pytest.mark.parametrize("centre", [(4.0, 120.0), (150.0, 236.5), (296.0, 3.0), (13.0, 120.0)])
def test_a_dot_cut_by_the_border_is_refused(centre: tuple[float, float]) -> None:
    img = render_dot(centre, RADIUS_PX, IMAGE_SIZE, rng=np.random.default_rng(4))
    with pytest.raises(DotAtBorderError) as err:
        find_dot(img)
    assert "border" in str(err.value)


def test_a_dot_just_clear_of_the_border_is_measured() -> None:
    c = (16.3, 120.4)  # the window (edge + 3 px margin) ends 2 px from the border
    m = find_dot(render_dot(c, RADIUS_PX, IMAGE_SIZE, rng=np.random.default_rng(4)))
    assert np.hypot(m.x_px - c[0], m.y_px - c[1]) <= WORST_TOL_PX


def _with_specks(img: np.ndarray, spots: list[tuple[int, int]]) -> np.ndarray:
    out = img.copy()
    for x, y in spots:
        out[y : y + 2, x : x + 2] = 210  # 2×2 px noise specks
    return out


def test_noise_specks_are_not_dots() -> None:
    rng = np.random.default_rng(9)
    c = (150.4, 120.3)
    spots = [(30, 30), (250, 200), (60, 190), (280, 40)]
    m = find_dot(_with_specks(render_dot(c, RADIUS_PX, IMAGE_SIZE, rng=rng), spots))
    assert m.rejected_blobs == len(spots)
    assert np.hypot(m.x_px - c[0], m.y_px - c[1]) <= WORST_TOL_PX
    # a speck touching the dot's window is masked out of it
    m = find_dot(_with_specks(render_dot(c, RADIUS_PX, IMAGE_SIZE, rng=rng), [(163, 118)]))
    assert np.hypot(m.x_px - c[0], m.y_px - c[1]) <= WORST_TOL_PX
    blank = render_dots([], RADIUS_PX, IMAGE_SIZE, rng=rng)
    with pytest.raises(DotNotFoundError):
        find_dot(_with_specks(blank, spots))


def test_a_small_outlier_blob_beside_the_dot_is_ignored() -> None:
    c = (120.2, 100.7)
    img = render_dots([c, (220.0, 160.0)], RADIUS_PX, IMAGE_SIZE, rng=np.random.default_rng(10))
    small = render_dot((220.0, 160.0), 3.0, IMAGE_SIZE, rng=np.random.default_rng(10))
    img = np.where(np.abs(np.arange(300)[None, :] - 220) < 20, small, img).astype(np.uint8)
    m = find_dot(img)  # area ratio ≈ 0.09, below comparable_ratio
    assert m.rejected_blobs == 1
    assert np.hypot(m.x_px - c[0], m.y_px - c[1]) <= WORST_TOL_PX


def test_not_an_image() -> None:
    with pytest.raises(CameraError):
        find_dot(np.zeros((4, 4, 4, 4)))


# --- the camera model and the vision frame ------------------------------------------------

CAMERA = CameraModel(IMAGE_SIZE, pixel_size=0.05e-3, pixel_ratio=1.2)


def test_vision_frame_known_answers() -> None:
    cx, cy = CAMERA.centre_px
    assert (cx, cy) == (149.5, 119.5)
    assert CAMERA.pixel_to_vision(cx, cy) == (0.0, 0.0)
    xr, yr = CAMERA.pixel_to_vision(cx + 10.0, cy)  # right of centre in the image
    assert xr == pytest.approx(10 * 0.05e-3) and yr == 0.0
    xd, yd = CAMERA.pixel_to_vision(cx, cy + 10.0)  # below the centre (a larger row)
    assert xd == 0.0 and yd == pytest.approx(10 * 0.05e-3 * 1.2)
    # Z = X × Y points along the viewing direction (down, toward the work): right-handed
    ex = np.array([xr, yr, 0.0]) / xr
    ey = np.array([xd, yd, 0.0]) / yd
    assert np.allclose(np.cross(ex, ey), [0.0, 0.0, 1.0])
    assert CAMERA.field_of_view == pytest.approx((300 * 0.05e-3, 240 * 0.06e-3))


def test_pixel_vision_round_trip() -> None:
    rng = np.random.default_rng(12)
    pts = rng.uniform([-0.5, -0.5], [299.5, 239.5], size=(50, 2))
    xv, yv = CAMERA.pixel_to_vision(pts[:, 0], pts[:, 1])
    back = np.column_stack(CAMERA.vision_to_pixel(xv, yv))
    assert np.max(np.abs(back - pts)) <= ROUND_TRIP_TOL_PX
    assert CAMERA.in_view(0.0, 0.0, margin_px=100) and not CAMERA.in_view(0.01, 0.0)


def test_render_through_the_model_and_measure_in_metres() -> None:
    """The renderer places a dot from its vision-frame position; the reader gets it back."""
    truth_v = (1.234e-3, -0.987e-3)  # [m]
    px = CAMERA.vision_to_pixel(*truth_v)
    img = render_dot(
        px, RADIUS_PX, IMAGE_SIZE, rng=np.random.default_rng(13), pixel_ratio=CAMERA.pixel_ratio
    )
    got = CAMERA.measure(find_dot(img))
    #: WORST_TOL_PX in metres along the taller pixel side
    assert (
        np.hypot(got[0] - truth_v[0], got[1] - truth_v[1]) <= WORST_TOL_PX * CAMERA.pixel_size_xy[1]
    )


def test_bad_models_are_refused() -> None:
    with pytest.raises(CameraError):
        CameraModel((0, 240), 1e-4)
    with pytest.raises(CameraError):
        CameraModel(IMAGE_SIZE, 1e-4, pixel_ratio=0.0)


def test_find_dot_near_ignores_a_second_dot_outside_its_window() -> None:
    rng = np.random.default_rng(11)
    img = render_dots([(100.3, 120.7), (240.0, 118.0)], 10.0, rng=rng)
    with pytest.raises(MultipleDotsError):
        find_dot(img)
    m = find_dot_near(img, (110.0, 115.0), 60)
    assert abs(m.x_px - 100.3) < 0.05 and abs(m.y_px - 120.7) < 0.05


def test_a_fiducial_is_told_from_its_partner_by_the_pair() -> None:
    # a part's two fiducials 140 px apart (7 mm at 0.05 mm/px): the robot 4 mm off puts
    # the partner (at +140 px) nearer the image centre than the dot wanted
    dot, partner = (40.3, 131.2), (180.3, 128.6)
    img = render_dots([dot, partner], RADIUS_PX, IMAGE_SIZE, rng=np.random.default_rng(12))
    centre = (150.0, 120.0)
    assert np.hypot(find_dot_nearest(img, centre).x_px - partner[0], 0) <= WORST_TOL_PX
    m = find_dot_of_pair(img, centre, (140.0, 0.0), tol_px=10.0)
    assert np.hypot(m.x_px - dot[0], m.y_px - dot[1]) <= WORST_TOL_PX
    # the partner wanted instead: its partner lies at -140 px
    m = find_dot_of_pair(img, centre, (-140.0, 0.0), tol_px=10.0)
    assert np.hypot(m.x_px - partner[0], m.y_px - partner[1]) <= WORST_TOL_PX
    # no pair matches: the nearest, as before
    m = find_dot_of_pair(img, centre, (0.0, 140.0), tol_px=10.0)
    assert np.hypot(m.x_px - partner[0], m.y_px - partner[1]) <= WORST_TOL_PX


@given(
    hnp.arrays(
        st.sampled_from([np.uint8, np.uint16, np.int16, np.int32, np.int64, np.uint64]),
        st.integers(1, 60),
        elements=st.integers(0, 120),
    )
)
def test_the_counted_median_is_numpys(values: np.ndarray) -> None:
    assert _median(values) == np.median(values)
    assert _median(-values.astype(np.int64)) == np.median(-values.astype(np.int64))


def test_the_noise_of_an_integer_image_is_counted_as_the_float_image_gives() -> None:
    rng = np.random.default_rng(8)
    for shade in (0.0, 0.07):
        img = render_dot((150.3, 120.6), RADIUS_PX, IMAGE_SIZE, rng=rng, noise_sigma=3.0)
        img = np.clip(img + shade * np.arange(IMAGE_SIZE[0]), 0, 255).astype(np.uint8)
        assert _robust_level(img) == _robust_level(img.astype(np.float64))
        assert _robust_level(img)[1] == pytest.approx(3.0, rel=0.1)


def test_the_plane_fit_clips_the_outliers_off_a_known_plane() -> None:
    rng = np.random.default_rng(9)
    x, y = rng.uniform(0, 300, 500), rng.uniform(0, 240, 500)
    v = 40.0 + 0.05 * x - 0.02 * y + rng.normal(0.0, 1.0, 500)
    v[:40] += 150.0  # a dot's pixels
    coef, std = _plane_fit(x, y, v)
    assert coef == pytest.approx([40.0, 0.05, -0.02], abs=0.3)
    assert std == pytest.approx(1.0, rel=0.15)


def test_components_of_the_rectangle_are_opencvs_of_the_whole_image() -> None:
    rng = np.random.default_rng(12)
    for case in range(300):
        b = np.zeros((IMAGE_SIZE[1], IMAGE_SIZE[0]), np.uint8)
        for _ in range(int(rng.integers(0, 10))):  # blobs, at the borders too
            y, x = rng.integers(0, IMAGE_SIZE[1]), rng.integers(0, IMAGE_SIZE[0])
            b[y : y + int(rng.integers(1, 30)), x : x + int(rng.integers(1, 30))] = 1
        if case % 3 == 0:  # specks all over
            b |= (rng.random(b.shape) < 0.002).astype(np.uint8)
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(b, connectivity=8)
        got = _components(b)
        assert got[0] == n
        np.testing.assert_array_equal(got[1], labels)  # the same labels, in the same order
        np.testing.assert_array_equal(got[2][1:], stats[1:])
        np.testing.assert_allclose(got[3][1:], centroids[1:], rtol=0, atol=1e-9)


def test_the_median_of_sparse_integer_levels_is_numpys_without_counting() -> None:
    values = np.array([0, 7, 2**40, -(2**35), 12], dtype=np.int64)  # a range no count holds
    assert _median(values) == np.median(values) == 7.0

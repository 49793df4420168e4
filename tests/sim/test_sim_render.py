"""The camera's rendering (robline.sim.camera): the supersampled band and the blurred
patches give the pixels of supersampling and blurring the whole image."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from robline.sim.camera import (
    SUPERSAMPLE,
    blurred_coverage,
    blurred_patch,
    coverage,
    coverage_patch,
    grey_image,
)

SHAPE = (240, 300)  #: (rows, columns) of the paper's image [px]
#: the band's pixels average the same sub-samples in another order [-]
ORDER_TOL = 1e-15


def dense_coverage(
    shape_hw: tuple[int, int], centre: tuple[float, float], a: float, b: float, n: int
) -> np.ndarray:
    """Every pixel of the image supersampled (n² sub-samples each), the ramp of
    `coverage_patch` over one sub-sample width: the reference."""
    h, w = shape_hw
    offs = (np.arange(n) + 0.5) / n - 0.5
    xs = (np.arange(w)[:, None] + offs[None, :]).ravel() - centre[0]
    ys = (np.arange(h)[:, None] + offs[None, :]).ravel() - centre[1]
    dx, dy = np.meshgrid(xs, ys)
    u, v = dx / a, dy / b
    rho = np.sqrt(u * u + v * v)
    grad = np.sqrt((u / a) ** 2 + (v / b) ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = np.where(rho > 0, (rho - 1.0) * rho / np.maximum(grad, 1e-300), -np.inf)
    sub = np.clip(0.5 - dist * n, 0.0, 1.0)
    return sub.reshape(h, n, w, n).mean(axis=(1, 3))


def ellipses(count: int) -> list[tuple[tuple[float, float], float, float]]:
    """Seeded ellipses: centres in and beyond the image, semi-axes from under a pixel to
    25 px, ratios as a non-square pixel gives and more."""
    rng = np.random.default_rng(11)
    out = []
    for _ in range(count):
        centre = (float(rng.uniform(-20, 320)), float(rng.uniform(-20, 260)))
        a = float(rng.choice([rng.uniform(0.3, 1.5), rng.uniform(1.5, 25.0)]))
        out.append((centre, a, a / float(rng.uniform(0.6, 1.6))))
    return out


@pytest.mark.parametrize(("centre", "a", "b"), ellipses(40))
def test_the_band_is_the_whole_image_supersampled(
    centre: tuple[float, float], a: float, b: float
) -> None:
    want = dense_coverage(SHAPE, centre, a, b, SUPERSAMPLE)
    assert np.abs(coverage(SHAPE, centre, a, b, SUPERSAMPLE) - want).max() <= ORDER_TOL
    patch = coverage_patch(SHAPE, centre, a, b, SUPERSAMPLE)
    if patch is None:
        assert not want.any()
    else:  # nothing covered beyond the patch
        h, w = patch.values.shape
        outside = want.copy()
        outside[patch.y0 : patch.y0 + h, patch.x0 : patch.x0 + w] = 0.0
        assert not outside.any()


def test_a_disc_covers_its_area() -> None:
    cov = coverage(SHAPE, (150.3, 120.6), 10.0, 10.0, SUPERSAMPLE)
    assert cov.sum() == pytest.approx(np.pi * 100.0, rel=1e-4)
    assert cov[120, 150] == 1.0 and cov[0, 0] == 0.0


@pytest.mark.parametrize("sigma", [0.0, 0.5, 0.8, 2.3])
@pytest.mark.parametrize(("centre", "a", "b"), ellipses(12))
def test_a_blurred_patch_is_the_whole_image_blurred(
    centre: tuple[float, float], a: float, b: float, sigma: float
) -> None:
    full = coverage(SHAPE, centre, a, b, SUPERSAMPLE)
    if sigma > 0:
        k = 2 * int(np.ceil(4.0 * sigma)) + 1
        full = cv2.GaussianBlur(full, (k, k), sigma, sigmaY=sigma, borderType=cv2.BORDER_REPLICATE)
    got = blurred_coverage(SHAPE, centre, a, b, sigma)
    assert np.abs(got - full).max() <= ORDER_TOL
    patch = blurred_patch(SHAPE, centre, a, b, sigma)
    if patch is not None:  # the blur reaches no pixel beyond the patch
        h, w = patch.values.shape
        full[patch.y0 : patch.y0 + h, patch.x0 : patch.x0 + w] = 0.0
    assert not full.any()


def test_the_grey_image_draws_the_noise_of_rng_normal() -> None:
    cov = blurred_coverage(SHAPE, (150.3, 120.6), 10.0, 10.0, 0.8)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    want = np.clip(np.rint(40.0 + 160.0 * cov + a.normal(0.0, 2.0, size=SHAPE)), 0, 255)
    scratch = np.empty(SHAPE)
    got = grey_image(cov.copy(), 40.0, 200.0, 2.0, b, scratch)
    assert got.dtype == np.uint8 and np.array_equal(got, want.astype(np.uint8))
    assert a.random() == b.random()  # the stream is where rng.normal leaves it
    quiet = grey_image(cov.copy(), 40.0, 200.0, 0.0, b)
    assert np.array_equal(quiet, np.clip(np.rint(40.0 + 160.0 * cov), 0, 255).astype(np.uint8))

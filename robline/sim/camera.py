"""Rendering side of the camera: grey-scale images of calibration dots (the virtual cell's view).

Pixel coordinates follow OpenCV: pixel (column i, row j) has its centre at (x, y) = (i, j)
[px]; x grows along the columns (to the right), y along the rows (down the image), so the
image covers x in [-0.5, width - 0.5] and y in [-0.5, height - 0.5].

A dot is a disc in the object plane. With non-square pixels (`pixel_ratio` = pixel height /
pixel width, as in the paper) it spans `radius_px` pixels along x and
`radius_px / pixel_ratio` pixels along y. The image is formed as a camera would form it:
exact pixel-area coverage of the disc (supersampled, with a signed-distance ramp inside each
sub-sample, so the coverage is accurate to far below 0.001 px of edge position), optics blur
(a Gaussian point-spread function, cv2.GaussianBlur), additive Gaussian pixel noise, then
rounding to grey levels and clipping to 0..255.

These functions are pure (no cell, no state): the virtual cell places the dot (its pose in the
camera's true vision frame, through the true pixel size and ratio) and calls them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from robline.tolerances import BAND_SLACK

#: sub-samples per pixel along each axis for the coverage of the disc edge
SUPERSAMPLE = 8
#: extra pixels around a dot's bounding box rendered at full resolution
_PAD_PX = 2


@dataclass(frozen=True)
class Patch:
    """A rectangle of an image: `values` (rows, columns) whose top-left pixel is (x0, y0)
    [px]; every pixel outside it is zero."""

    x0: int
    y0: int
    values: np.ndarray

    def max_into(self, image: np.ndarray) -> None:
        """image = max(image, this patch) in place (the patch's pixels zero elsewhere)."""
        h, w = self.values.shape
        view = image[self.y0 : self.y0 + h, self.x0 : self.x0 + w]
        np.maximum(view, self.values, out=view)


def coverage_patch(
    shape_hw: tuple[int, int],
    centre_xy: tuple[float, float],
    semi_x: float,
    semi_y: float,
    supersample: int,
    pad_px: int = 0,
) -> Patch | None:
    """`coverage` of the pixels within the ellipse's bounding box plus `_PAD_PX` + `pad_px`
    (clipped to the image), as a `Patch`; None if the ellipse lies wholly outside the image.

    Each pixel is split into `supersample`² sub-samples whose coverage ramps linearly with
    the first-order signed distance to the edge over one sub-sample width (anti-aliased
    supersampling); pixels beyond the box are not covered at all.
    """
    h, w = shape_hw
    cx, cy = centre_xy
    bx0 = int(np.floor(cx - semi_x)) - _PAD_PX
    bx1 = int(np.ceil(cx + semi_x)) + _PAD_PX
    by0 = int(np.floor(cy - semi_y)) - _PAD_PX
    by1 = int(np.ceil(cy + semi_y)) + _PAD_PX
    x0, x1 = max(bx0, 0), min(bx1, w - 1)
    y0, y1 = max(by0, 0), min(by1, h - 1)
    if x1 < x0 or y1 < y0:
        return None  # the dot lies entirely outside the image
    n = supersample
    step = 1.0 / n
    offs = (np.arange(n) + 0.5) * step - 0.5  # sub-sample centres within a pixel [px]
    cols, rows = np.arange(x0, x1 + 1), np.arange(y0, y1 + 1)
    # rho = |diag(1/semi_x, 1/semi_y) p| is 1 on the edge and changes by at most
    # |dp| / min(semi) (a norm), and the first-order distance below lies within
    # (rho - 1) * [min(semi), max(semi)]: a pixel whose centre's rho is farther than
    # `slack` from 1 has every sub-sample more than half a sub-sample inside (coverage 1)
    # or outside (0); only the band between is supersampled.
    slack = (0.5 * step + np.sqrt(0.5)) / min(semi_x, semi_y) + BAND_SLACK
    rho_c = np.hypot(((cols - cx) / semi_x)[None, :], ((rows - cy) / semi_y)[:, None])
    inner = (rho_c < 1.0 - slack).astype(np.float64)
    jb, ib = np.nonzero(np.abs(rho_c - 1.0) <= slack)
    dx = ((cols[ib][:, None] + offs[None, :]) - cx)[:, None, :]  # (band, 1, n) [px]
    dy = ((rows[jb][:, None] + offs[None, :]) - cy)[:, :, None]  # (band, n, 1) [px]
    u, v = dx / semi_x, dy / semi_y
    rho = np.sqrt(u * u + v * v)
    grad = np.sqrt((u / semi_x) ** 2 + (v / semi_y) ** 2)  # |∇rho| * rho
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = np.where(rho > 0, (rho - 1.0) * rho / np.maximum(grad, 1e-300), -np.inf)
    sub = np.clip(0.5 - dist / step, 0.0, 1.0)  # 1 inside, 0 outside, ramp over one sub-sample
    inner[jb, ib] = sub.reshape(len(jb), n * n).mean(axis=1)
    # the pad beyond the box: zeros, as far as the image reaches
    px0, px1 = max(bx0 - pad_px, 0), min(bx1 + pad_px, w - 1)
    py0, py1 = max(by0 - pad_px, 0), min(by1 + pad_px, h - 1)
    values = np.zeros((py1 - py0 + 1, px1 - px0 + 1))
    values[y0 - py0 : y1 - py0 + 1, x0 - px0 : x1 - px0 + 1] = inner
    return Patch(px0, py0, values)


def coverage(
    shape_hw: tuple[int, int],
    centre_xy: tuple[float, float],
    semi_x: float,
    semi_y: float,
    supersample: int,
) -> np.ndarray:
    """Fraction of each pixel's area covered by the ellipse (semi-axes in px), float64 (h, w):
    `coverage_patch` placed in a zero image (`blurred_coverage` without a blur)."""
    return blurred_coverage(shape_hw, centre_xy, semi_x, semi_y, 0.0, supersample)


def _kernel_size(blur_sigma_px: float) -> int:
    """The Gaussian blur's kernel width, to ±4 sigma [px]."""
    return 2 * int(np.ceil(4.0 * blur_sigma_px)) + 1


def blurred_patch(
    shape_hw: tuple[int, int],
    centre_xy: tuple[float, float],
    semi_x: float,
    semi_y: float,
    blur_sigma_px: float,
    supersample: int = SUPERSAMPLE,
) -> Patch | None:
    """`coverage_patch` of one ellipse blurred by a Gaussian of `blur_sigma_px` [px] (0: none;
    the kernel to ±4 sigma): one dot at its own focus, as a camera images a dot at its own
    depth. The patch reaches half a kernel beyond the coverage, so that it holds every pixel
    the blur reaches, and its border (zeros, or the image's own border) replicates as the
    whole image's would: the pixels are those of blurring the whole image. None if the dot
    lies wholly outside the image."""
    if blur_sigma_px <= 0:
        return coverage_patch(shape_hw, centre_xy, semi_x, semi_y, supersample)
    k = _kernel_size(blur_sigma_px)
    patch = coverage_patch(shape_hw, centre_xy, semi_x, semi_y, supersample, pad_px=k // 2)
    if patch is None:
        return None
    blurred = cv2.GaussianBlur(
        patch.values,
        (k, k),
        sigmaX=blur_sigma_px,
        sigmaY=blur_sigma_px,
        borderType=cv2.BORDER_REPLICATE,
    )
    return Patch(patch.x0, patch.y0, np.asarray(blurred, dtype=np.float64))


def blurred_coverage(
    shape_hw: tuple[int, int],
    centre_xy: tuple[float, float],
    semi_x: float,
    semi_y: float,
    blur_sigma_px: float,
    supersample: int = SUPERSAMPLE,
) -> np.ndarray:
    """`blurred_patch` placed in a zero image: float64 (h, w) in [0, 1]."""
    cov = np.zeros(shape_hw, dtype=np.float64)
    patch = blurred_patch(shape_hw, centre_xy, semi_x, semi_y, blur_sigma_px, supersample)
    if patch is not None:
        patch.max_into(cov)
    return cov


def grey_image(
    coverage: np.ndarray,
    background: float,
    foreground: float,
    noise_sigma: float,
    rng: np.random.Generator,
    scratch: np.ndarray | None = None,
) -> np.ndarray:
    """The uint8 image of a coverage map (consumed: its array is reused): grey levels from
    `background` to `foreground`, additive Gaussian noise of `noise_sigma` [grey levels]
    drawn from `rng` for every pixel (`scratch`, float64 of the same shape, holds it if
    given), rounded and clipped to 0..255."""
    img = coverage
    np.multiply(img, foreground - background, out=img)
    np.add(img, background, out=img)  # background + (foreground - background) * coverage
    if noise_sigma > 0:
        # rng.normal(0, sigma) draws 0 + sigma * standard_normal: the same numbers, in place
        noise = rng.standard_normal(size=img.shape, out=scratch)
        noise *= noise_sigma
        img += noise
    np.rint(img, out=img)
    np.clip(img, 0, 255, out=img)
    return img.astype(np.uint8)


def render_dots(
    centres_xy_px: Sequence[tuple[float, float]],
    radius_px: float,
    image_size: tuple[int, int] = (300, 240),
    *,
    rng: np.random.Generator,
    blur_sigma_px: float = 0.8,
    background: float = 40.0,
    foreground: float = 200.0,
    noise_sigma: float = 2.0,
    pixel_ratio: float = 1.0,
    supersample: int = SUPERSAMPLE,
) -> np.ndarray:
    """Render bright (or dark, if foreground < background) dots on a uniform background.

    centres_xy_px: sub-pixel dot centres (x along columns, y along rows) [px]; may be empty
        (a blank image) and may lie partly or wholly outside the image.
    radius_px: the dot radius in pixel widths [px]; along y it spans radius_px / pixel_ratio.
    image_size: (width, height) [px]; the returned array has shape (height, width).
    rng: the only source of randomness (the pixel noise).
    blur_sigma_px: standard deviation of the Gaussian optics blur [px]; 0 for none.
    background, foreground: grey levels of the plate and of the dot [0..255].
    noise_sigma: standard deviation of the additive pixel noise [grey levels].
    pixel_ratio: pixel height / pixel width [-].
    Overlapping dots do not add: the coverage saturates at 1.
    Returns a uint8 image (height, width).
    """
    width, height = int(image_size[0]), int(image_size[1])
    if width <= 0 or height <= 0:
        raise ValueError(f"image_size must be positive (width, height), got {image_size}")
    if radius_px <= 0 or pixel_ratio <= 0:
        raise ValueError(f"radius_px and pixel_ratio must be > 0, got {radius_px}, {pixel_ratio}")
    if blur_sigma_px < 0 or noise_sigma < 0:
        raise ValueError("blur_sigma_px and noise_sigma must be >= 0")
    cov = np.zeros((height, width), dtype=np.float64)
    for cx, cy in centres_xy_px:
        patch = coverage_patch(
            (height, width), (float(cx), float(cy)), radius_px, radius_px / pixel_ratio, supersample
        )
        if patch is not None:
            patch.max_into(cov)
    img = background + (foreground - background) * cov
    if blur_sigma_px > 0:
        k = _kernel_size(blur_sigma_px)
        img = np.asarray(
            cv2.GaussianBlur(
                img,
                (k, k),
                sigmaX=blur_sigma_px,
                sigmaY=blur_sigma_px,
                borderType=cv2.BORDER_REPLICATE,
            ),
            dtype=np.float64,
        )
    if noise_sigma > 0:
        img = img + rng.normal(0.0, noise_sigma, size=img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def render_dot(
    dot_xy_px: tuple[float, float],
    radius_px: float,
    image_size: tuple[int, int] = (300, 240),
    *,
    rng: np.random.Generator,
    blur_sigma_px: float = 0.8,
    background: float = 40.0,
    foreground: float = 200.0,
    noise_sigma: float = 2.0,
    pixel_ratio: float = 1.0,
    supersample: int = SUPERSAMPLE,
) -> np.ndarray:
    """Render one dot centred at `dot_xy_px` [px]: see `render_dots` for every parameter."""
    return render_dots(
        [dot_xy_px],
        radius_px,
        image_size,
        rng=rng,
        blur_sigma_px=blur_sigma_px,
        background=background,
        foreground=foreground,
        noise_sigma=noise_sigma,
        pixel_ratio=pixel_ratio,
        supersample=supersample,
    )

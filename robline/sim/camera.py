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

import cv2
import numpy as np

#: sub-samples per pixel along each axis for the coverage of the disc edge
SUPERSAMPLE = 8
#: extra pixels around a dot's bounding box rendered at full resolution
_PAD_PX = 2


def coverage(
    shape_hw: tuple[int, int],
    centre_xy: tuple[float, float],
    semi_x: float,
    semi_y: float,
    supersample: int,
) -> np.ndarray:
    """Fraction of each pixel's area covered by the ellipse (semi-axes in px), float64 (h, w).

    Only the pixels within the ellipse's bounding box (plus a pad) are computed; each is split
    into `supersample`² sub-samples whose coverage ramps linearly with the first-order signed
    distance to the edge over one sub-sample width (anti-aliased supersampling).
    """
    h, w = shape_hw
    cx, cy = centre_xy
    cov = np.zeros((h, w), dtype=np.float64)
    x0 = max(int(np.floor(cx - semi_x)) - _PAD_PX, 0)
    x1 = min(int(np.ceil(cx + semi_x)) + _PAD_PX, w - 1)
    y0 = max(int(np.floor(cy - semi_y)) - _PAD_PX, 0)
    y1 = min(int(np.ceil(cy + semi_y)) + _PAD_PX, h - 1)
    if x1 < x0 or y1 < y0:
        return cov  # the dot lies entirely outside the image
    n = supersample
    step = 1.0 / n
    offs = (np.arange(n) + 0.5) * step - 0.5  # sub-sample centres within a pixel [px]
    xs = (np.arange(x0, x1 + 1)[:, None] + offs[None, :]).ravel() - cx
    ys = (np.arange(y0, y1 + 1)[:, None] + offs[None, :]).ravel() - cy
    dx, dy = np.meshgrid(xs, ys)  # (rows, cols) of sub-samples
    u, v = dx / semi_x, dy / semi_y
    rho = np.sqrt(u * u + v * v)
    grad = np.sqrt((u / semi_x) ** 2 + (v / semi_y) ** 2)  # |∇rho| * rho
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = np.where(rho > 0, (rho - 1.0) * rho / np.maximum(grad, 1e-300), -np.inf)
    sub = np.clip(0.5 - dist / step, 0.0, 1.0)  # 1 inside, 0 outside, ramp over one sub-sample
    ny, nx = y1 - y0 + 1, x1 - x0 + 1
    cov[y0 : y1 + 1, x0 : x1 + 1] = sub.reshape(ny, n, nx, n).mean(axis=(1, 3))
    return cov


def blurred_coverage(
    shape_hw: tuple[int, int],
    centre_xy: tuple[float, float],
    semi_x: float,
    semi_y: float,
    blur_sigma_px: float,
    supersample: int = SUPERSAMPLE,
) -> np.ndarray:
    """`coverage` of one ellipse, blurred by a Gaussian of `blur_sigma_px` [px] (0: none;
    the kernel to ±4 sigma): one dot at its own focus, as a camera images a dot at its own
    depth. float64 (h, w) in [0, 1]."""
    c = coverage(shape_hw, centre_xy, semi_x, semi_y, supersample)
    if blur_sigma_px <= 0:
        return c
    k = 2 * int(np.ceil(4.0 * blur_sigma_px)) + 1
    return np.asarray(
        cv2.GaussianBlur(
            c, (k, k), sigmaX=blur_sigma_px, sigmaY=blur_sigma_px, borderType=cv2.BORDER_REPLICATE
        ),
        dtype=np.float64,
    )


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
        cov = np.maximum(
            cov,
            coverage(
                (height, width),
                (float(cx), float(cy)),
                radius_px,
                radius_px / pixel_ratio,
                supersample,
            ),
        )
    img = background + (foreground - background) * cov
    if blur_sigma_px > 0:
        k = 2 * int(np.ceil(4.0 * blur_sigma_px)) + 1  # kernel to ±4 sigma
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

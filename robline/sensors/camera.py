"""Reader side of the camera: find the calibration dot in an image and turn pixels into metres.

This module sees only what a real camera gives: a grey-scale image and the camera's nominal
(or calibrated) intrinsic model. It knows nothing of how the image was made.

Pixel coordinates (OpenCV's): pixel (column i, row j) has its centre at (x, y) = (i, j) [px];
x grows along the columns (to the right in the image), y along the rows (down the image).

Vision frame v (docs/calibration.md, camera_tcf): it lies in the object plane, with
  - origin at the image centre, pixel coordinates ((width - 1) / 2, (height - 1) / 2);
  - X_v along increasing columns (x_px), Y_v along increasing rows (y_px);
  - Z_v = X_v × Y_v, pointing away from the camera along its viewing direction, down toward
    the work: the same sense as a TCF's Z along its approach. The frame is right-handed and is
    OpenCV's camera frame moved to the object plane (z = 0 there).
So a dot right of the image centre has X_v > 0 and a dot below it (larger row) has Y_v > 0.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, TypedDict, runtime_checkable

import cv2
import numpy as np

from robline.errors import (
    CameraError,
    DotAtBorderError,
    DotNotFoundError,
    MultipleDotsError,
)

if TYPE_CHECKING:
    from typing import Unpack  # Python 3.11: annotations only (they are not evaluated)


@runtime_checkable
class Camera(Protocol):
    """A camera as a calibration stage uses it (`controller.sensor(CAMERA_TOOL)`): one
    grey-scale image of what it sees now; a real camera's driver implements the same."""

    def capture(self) -> np.ndarray:
        """An image now: (rows, columns) uint8 grey levels."""
        ...


@dataclass(frozen=True)
class DotMeasurement:
    """One dot found in an image.

    x_px, y_px: sub-pixel centroid (x along columns, y along rows) [px].
    area_px: effective area, the integrated contrast over the dot divided by its plateau
        contrast [px²]; pixel_count: pixels above the threshold [px].
    sigma_x_px, sigma_y_px: 1-sigma uncertainty of the centroid from the pixel noise [px].
    background, contrast, noise_sigma: plate level, dot plateau minus plate, and the
        noise standard deviation, all estimated from the image [grey levels].
    threshold: the segmentation level used, above the plate [grey levels].
    rejected_blobs: small blobs (noise specks) that were ignored.
    """

    x_px: float
    y_px: float
    area_px: float
    pixel_count: int
    sigma_x_px: float
    sigma_y_px: float
    background: float
    contrast: float
    noise_sigma: float
    threshold: float
    rejected_blobs: int

    @property
    def xy_px(self) -> tuple[float, float]:
        """The centroid (x, y) [px]."""
        return (self.x_px, self.y_px)


#: width of the ring around the measurement window that gives the local background [px]:
#: wide, so that the fitted shading slope adds little noise to the centroid
_RING_PX = 10
#: spacing of the coarse pixel grid that fits the plate's plane [px]
_GRID_PX = 4
#: robust noise floor [grey levels]: uint8 quantisation alone has sigma 1/sqrt(12)
_MIN_NOISE = 0.29
#: `_median` counts integer levels spread over up to this many values (16-bit images)
_COUNTED_RANGE = 1 << 17


def _median(values: np.ndarray) -> float:
    """`np.median` of an array, the same number; by counting when it holds integers (grey
    levels and their differences), which is linear in their count."""
    if values.dtype.kind not in "iu" or values.size == 0:
        return float(np.median(values))
    flat = values.ravel()
    if flat.dtype == np.uint64:  # bincount takes no uint64
        flat = flat.astype(np.int64)
    lo, hi = int(flat.min()), int(flat.max())
    if hi - lo > max(4 * flat.size, _COUNTED_RANGE):  # sparse levels: counting costs more
        return float(np.median(values))
    cum = np.cumsum(np.bincount(flat - lo if lo else flat))
    k = flat.size // 2
    upper = int(np.searchsorted(cum, k, side="right"))  # the k-th smallest (0-based)
    if flat.size % 2:
        return float(upper + lo)
    lower = int(np.searchsorted(cum, k - 1, side="right"))
    return ((lower + lo) + (upper + lo)) / 2.0  # the mean of the middle two, as np.median


def _signed(dtype: np.dtype) -> type[np.signedinteger]:
    """The signed integers that hold differences of integer grey levels of `dtype`."""
    return np.int32 if dtype.itemsize <= 2 else np.int64


def _robust_level(image: np.ndarray) -> tuple[float, float]:
    """(median grey level, pixel noise sigma) of an image [grey levels]. The noise comes from
    the median absolute difference of horizontal neighbours, so shading gradients and the
    dots themselves do not inflate it. An integer image is counted exactly in integers
    (differences from a half-integer median doubled)."""
    med = _median(image[::_GRID_PX, ::_GRID_PX])
    if image.dtype.kind in "iu":
        rows = image[::2].astype(_signed(image.dtype), copy=False)  # every other row is plenty
        diff = np.diff(rows, axis=1)
        twice = round(2.0 * _median(diff))
        mad = _median(np.abs(2 * diff - twice)) / 2.0
    else:
        diff = np.diff(image[::2], axis=1).ravel()
        mad = float(np.median(np.abs(diff - np.median(diff))))
    return med, max(1.4826 * mad / np.sqrt(2.0), _MIN_NOISE)


def _plane_fit(
    xs: np.ndarray, ys: np.ndarray, values: np.ndarray, k: float = 3.0, rounds: int = 3
) -> tuple[np.ndarray, float]:
    """Least-squares plane a + b·x + c·y through grey values, with iterative k-sigma
    clipping of outliers: ((a, b, c), residual sigma) [grey levels, per px]. Each round's
    normal equations are the kept points' sums of the products of 1, x, y and the value,
    one product with the keep mask."""
    x = np.asarray(xs, dtype=np.float64).ravel()
    y = np.asarray(ys, dtype=np.float64).ravel()
    v = np.asarray(values, dtype=np.float64).ravel()
    a = np.column_stack([np.ones(len(x)), x, y])
    products = np.column_stack([a, x * x, x * y, y * y, v, x * v, y * v])
    keep = np.ones(len(v), dtype=bool)
    coef: np.ndarray = np.zeros(3)
    std = _MIN_NOISE
    for _ in range(rounds + 1):
        w = keep.astype(np.float64)
        n1, sx, sy, sxx, sxy, syy, sv, sxv, syv = w @ products
        normal = np.array([[n1, sx, sy], [sx, sxx, sxy], [sy, sxy, syy]])
        coef = np.linalg.solve(normal, np.array([sv, sxv, syv]))  # 3×3 normal equations
        res = v - a @ coef
        kept = res[keep]
        dev = kept - kept.mean()
        std = max(float(np.sqrt(dev @ dev / len(dev))), _MIN_NOISE)
        new = np.abs(res) <= k * std
        if np.array_equal(new, keep) or new.sum() < 10:
            break
        keep = new
    return coef, std


def _plane(coef: np.ndarray, h: int, w: int) -> np.ndarray:
    """The plane a + b·x + c·y (coef (a, b, c)) at the pixels of an h × w image, x and y
    counted from its top-left pixel [px]: float64 (h, w)."""
    xs = np.arange(w, dtype=np.float64)[None, :]
    ys = np.arange(h, dtype=np.float64)[:, None]
    return (coef[0] + coef[1] * xs) + coef[2] * ys


def _components(binary: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """`cv2.connectedComponentsWithStats` (8-connected) of a 0/1 image, run only on the
    rectangle that holds its ones (two pixels more around them, its corner on an even row
    and column): the same labels in the same order, their statistics and centroids in the
    whole image's pixels; the background's (label 0) statistics are the rectangle's."""
    rows, cols = np.flatnonzero(binary.any(axis=1)), np.flatnonzero(binary.any(axis=0))
    if not len(rows):
        return cv2.connectedComponentsWithStats(binary, connectivity=8)
    h, w = binary.shape
    # OpenCV labels by 2 x 2 blocks: the rectangle starts on an even row and column, so
    # that its blocks are the whole image's and the labels come in the same order
    r0, r1 = max(int(rows[0]) - 2, 0) // 2 * 2, min(int(rows[-1]) + 2, h)
    c0, c1 = max(int(cols[0]) - 2, 0) // 2 * 2, min(int(cols[-1]) + 2, w)
    n, inner, stats, centroids = cv2.connectedComponentsWithStats(
        np.ascontiguousarray(binary[r0:r1, c0:c1]), connectivity=8
    )
    labels = np.zeros(binary.shape, dtype=inner.dtype)
    labels[r0:r1, c0:c1] = inner
    stats[1:, cv2.CC_STAT_LEFT] += c0
    stats[1:, cv2.CC_STAT_TOP] += r0
    centroids[1:] += (c0, r0)
    return n, labels, stats, centroids


class DotOptions(TypedDict, total=False):
    """`find_dot`'s options, as `find_dot_near` and `find_dot_nearest` pass them on."""

    bright: bool
    min_area_px: int
    comparable_ratio: float
    margin_px: int
    min_snr: float
    border_clearance_px: int


def find_dot(
    image: np.ndarray,
    *,
    bright: bool = True,
    min_area_px: int = 12,
    comparable_ratio: float = 0.25,
    margin_px: int = 3,
    min_snr: float = 8.0,
    border_clearance_px: int = 1,
) -> DotMeasurement:
    """Find the single calibration dot in a grey-scale image, to sub-pixel accuracy.

    Steps: the pixel noise (MAD of neighbour differences) and the plate (a plane fitted to a
    coarse pixel grid with outliers clipped, so shading does not matter) → threshold of the
    flattened image (Otsu, but never below `min_snr`·noise above the plate) → connected
    components (8-connected) → blobs smaller than `min_area_px` or than `comparable_ratio` ×
    the largest are outliers (noise specks, dust) and are ignored; two or more blobs above
    both raise MultipleDotsError → the dot's blob dilated by `margin_px` [px] is its
    measurement window (other blobs and a 1 px rim masked out) → the local background is a
    plane fitted (with outlier clipping) to a ring around the window, so shading gradients
    cancel → centroid of the background-subtracted grey levels (I - background, not clipped
    at zero, so that the background noise adds no bias) over the window.

    image: 2-D uint8 (or any real) array (height, width); a 3-channel image is converted to grey.
    bright: True for a dot brighter than the plate, False for a dark dot.
    margin_px: must cover the blur tail, about 3 optics-blur sigmas beyond the edge (the
        default 3 px suits blur sigmas up to about 1 px; more margin admits more noise).
    border_clearance_px: the window must keep this many pixels from the border.
    Raises DotNotFoundError, MultipleDotsError, DotAtBorderError (all CameraError).
    """
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] in (3, 4):
        img = cv2.cvtColor(
            img.astype(np.uint8), cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        )
    if img.ndim != 2 or img.size == 0:
        raise CameraError(f"expected a 2-D grey-scale image, got an array of shape {img.shape}")
    # grey levels as integers (wide enough for their differences) when they are integers
    levels: np.ndarray = img.astype(_signed(img.dtype) if img.dtype.kind in "iub" else np.float64)
    if not bright:
        levels = np.negative(levels)
    f = levels.astype(np.float64)
    h, w = f.shape
    bg0, noise = _robust_level(levels)
    # the plate: a plane through a coarse grid of pixels, the dots clipped out as outliers
    gy, gx = np.mgrid[0:h:_GRID_PX, 0:w:_GRID_PX]
    coef0, _ = _plane_fit(gx.ravel(), gy.ravel(), f[gy, gx].ravel(), rounds=6)
    plate = _plane(coef0, h, w)
    g = f - plate  # grey levels above the plate
    hi = float(g.max())
    if hi < min_snr * noise:
        raise DotNotFoundError(
            f"no dot in the image: nothing stands more than {hi:.1f} grey levels above the "
            f"plate ({abs(bg0):.1f}, noise {noise:.2f}); a dot needs a contrast of at least "
            f"{min_snr:g} noise sigmas; check lighting, focus and that the dot is in view",
            contrast=hi,
            noise_sigma=noise,
        )
    # Otsu on an 8-bit copy of the flattened image, never below min_snr noise sigmas
    lo = float(g.min())
    scaled = g - lo
    scaled *= 255.0 / (hi - lo)
    scaled = np.rint(scaled, out=scaled).astype(np.uint8)
    otsu, _ = cv2.threshold(scaled, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    thr = max(lo + otsu * (hi - lo) / 255.0, min_snr * noise)
    binary = (g > thr).astype(np.uint8)
    n, labels, stats, centroids = _components(binary)
    areas = stats[1:, cv2.CC_STAT_AREA]
    order = np.argsort(areas)[::-1] + 1  # labels, largest blob first
    if n <= 1 or stats[order[0], cv2.CC_STAT_AREA] < min_area_px:
        biggest = int(stats[order[0], cv2.CC_STAT_AREA]) if n > 1 else 0
        raise DotNotFoundError(
            f"no dot in the image: the largest blob {thr:.1f} grey levels above the plate has "
            f"{biggest} px, fewer than min_area_px={min_area_px}; only noise specks were seen",
            contrast=hi,
            noise_sigma=noise,
        )
    largest = int(stats[order[0], cv2.CC_STAT_AREA])
    dots = [
        int(k)
        for k in order
        if stats[k, cv2.CC_STAT_AREA] >= max(min_area_px, comparable_ratio * largest)
    ]
    if len(dots) > 1:
        centres = [(float(centroids[k][0]), float(centroids[k][1])) for k in dots]
        areas_l = [int(stats[k, cv2.CC_STAT_AREA]) for k in dots]
        raise MultipleDotsError(
            f"expected one dot, found {len(dots)} blobs of comparable size (areas "
            f"{areas_l} px at {[(round(x, 1), round(y, 1)) for x, y in centres]}); "
            "move so that only the calibration dot is in view",
            centres,
            areas_l,
        )
    k = dots[0]
    rejected = n - 2
    x0, y0 = int(stats[k, cv2.CC_STAT_LEFT]), int(stats[k, cv2.CC_STAT_TOP])
    bw, bh = int(stats[k, cv2.CC_STAT_WIDTH]), int(stats[k, cv2.CC_STAT_HEIGHT])
    clearance = min(x0, y0, w - (x0 + bw), h - (y0 + bh))
    rough = (float(centroids[k][0]), float(centroids[k][1]))
    if clearance < margin_px + border_clearance_px:
        raise DotAtBorderError(
            f"the dot at about ({rough[0]:.1f}, {rough[1]:.1f}) px is {clearance} px from the "
            f"image border (need {margin_px + border_clearance_px} px for its measurement "
            "window): it is cut by the border; move it toward the image centre",
            rough,
            clearance,
        )
    # measurement window: the blob dilated by margin_px; the background ring beyond it
    pad = 2 * margin_px + _RING_PX + 2
    ya, yb = max(y0 - pad, 0), min(y0 + bh + pad, h)
    xa, xb = max(x0 - pad, 0), min(x0 + bw + pad, w)
    sub = f[ya:yb, xa:xb]
    lab = labels[ya:yb, xa:xb]
    kern = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * margin_px + 1, 2 * margin_px + 1))
    blob = (lab == k).astype(np.uint8)
    window = cv2.dilate(blob, kern).astype(bool)
    other = ((lab != k) & (lab != 0)).astype(np.uint8)
    others = cv2.dilate(other, kern).astype(bool)
    ring_kern = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * _RING_PX + 1,) * 2)
    ring = cv2.dilate(window.astype(np.uint8), ring_kern).astype(bool) & ~window & ~others
    # an outlier blob inside the window loses its pixels and a 1 px rim, never the dot's own
    others = cv2.dilate(other, np.ones((3, 3), np.uint8)).astype(bool) & (blob == 0)
    if ring.sum() >= 20:  # local background: a plane through the ring (shading gradients)
        ry, rx = np.nonzero(ring)
        coef, noise_local = _plane_fit(rx, ry, sub[ring])
        bg_map = _plane(coef, *sub.shape)
        bg = float(bg_map[blob.astype(bool)].mean())  # the plate level under the dot
    else:
        bg_map = plate[ya:yb, xa:xb]
        bg, noise_local = float(bg_map[blob.astype(bool)].mean()), noise
    window &= ~others
    wgt = np.where(window, sub - bg_map, 0.0)
    total = float(wgt.sum())
    inner = cv2.erode(blob, kern).astype(bool)
    plateau = (
        _median(levels[ya:yb, xa:xb][inner]) if inner.any() else float(sub[blob.astype(bool)].max())
    )
    contrast = plateau - bg
    if total <= 0 or contrast <= 0:
        raise DotNotFoundError(
            "the blob has no positive contrast over its background",
            contrast=contrast,
            noise_sigma=noise_local,
        )
    ys, xs = np.nonzero(window)
    wv = wgt[ys, xs]
    col, row = xs + xa, ys + ya  # image pixel coordinates of the window's pixels
    cx = float((wv * col).sum() / total)
    cy = float((wv * row).sum() / total)
    # 1-sigma from independent pixel noise: sqrt(sum (x - cx)^2) * sigma / total weight
    sx = float(np.sqrt(((col - cx) ** 2).sum()) * noise_local / total)
    sy = float(np.sqrt(((row - cy) ** 2).sum()) * noise_local / total)
    return DotMeasurement(
        x_px=cx,
        y_px=cy,
        area_px=total / contrast,
        pixel_count=int(stats[k, cv2.CC_STAT_AREA]),
        sigma_x_px=sx,
        sigma_y_px=sy,
        background=abs(bg),
        contrast=contrast,
        noise_sigma=noise_local,
        threshold=thr,
        rejected_blobs=rejected,
    )


def find_dot_near(
    image: np.ndarray,
    near_px: tuple[float, float],
    half_window_px: int,
    **options: Unpack[DotOptions],
) -> DotMeasurement:
    """`find_dot` within a window of +-`half_window_px` [px] around `near_px` (x, y) [px],
    where the dot is expected: other dots farther away (a second fiducial on a small part)
    do not count. The measurement is in the whole image's pixel coordinates."""
    img = np.asarray(image)
    h, w = img.shape[:2]
    x0 = max(round(near_px[0]) - half_window_px, 0)
    y0 = max(round(near_px[1]) - half_window_px, 0)
    x1 = min(round(near_px[0]) + half_window_px + 1, w)
    y1 = min(round(near_px[1]) + half_window_px + 1, h)
    if x1 - x0 < 8 or y1 - y0 < 8:
        raise DotNotFoundError(
            f"the window around ({near_px[0]:.1f}, {near_px[1]:.1f}) px lies outside the image"
        )
    try:
        m = find_dot(img[y0:y1, x0:x1], **options)
    except MultipleDotsError as exc:
        raise MultipleDotsError(
            f"{exc} (in the window around ({near_px[0]:.1f}, {near_px[1]:.1f}) px)",
            [(x + x0, y + y0) for x, y in exc.centres_px],
            exc.areas_px,
        ) from exc
    except DotAtBorderError as exc:
        c = (exc.centre_px[0] + x0, exc.centre_px[1] + y0)
        raise DotAtBorderError(
            f"the dot at about ({c[0]:.1f}, {c[1]:.1f}) px is cut by the edge "
            f"of the +-{half_window_px} px search window around "
            f"({near_px[0]:.1f}, {near_px[1]:.1f}) px: it is farther from "
            "where it was expected",
            c,
            exc.clearance_px,
        ) from exc
    return dataclasses.replace(m, x_px=m.x_px + x0, y_px=m.y_px + y0)


def find_dot_nearest(
    image: np.ndarray,
    expected_px: tuple[float, float],
    min_half_window_px: int = 20,
    **options: Unpack[DotOptions],
) -> DotMeasurement:
    """The dot nearest `expected_px` (x, y) [px] when several may be in view (the other
    fiducial of a small part): the only dot if there is one, else the nearest blob measured
    in a window reaching halfway to the next one (at least `min_half_window_px`)."""
    try:
        return find_dot(image, **options)
    except MultipleDotsError as exc:
        c = sorted(
            exc.centres_px, key=lambda p: math.hypot(p[0] - expected_px[0], p[1] - expected_px[1])
        )
        half = max(min_half_window_px, int(0.5 * math.hypot(c[1][0] - c[0][0], c[1][1] - c[0][1])))
        return find_dot_near(image, c[0], half, **options)


def find_dot_of_pair(
    image: np.ndarray,
    expected_px: tuple[float, float],
    partner_px: tuple[float, float],
    tol_px: float,
    min_half_window_px: int = 20,
    **options: Unpack[DotOptions],
) -> DotMeasurement:
    """The dot whose partner (another dot of the same part, `partner_px` (x, y) [px] from it
    in the image) is in view with it, within `tol_px`: a robot or part off by more than
    half their spacing puts the partner nearer `expected_px`, and the pair tells them apart.
    Without such a pair, `find_dot_nearest`."""
    try:
        return find_dot(image, **options)
    except MultipleDotsError as exc:
        c = exc.centres_px
        paired = [
            a
            for a in c
            if any(
                math.hypot(b[0] - a[0] - partner_px[0], b[1] - a[1] - partner_px[1]) <= tol_px
                for b in c
                if b is not a
            )
        ]
        if len(paired) != 1:
            return find_dot_nearest(image, expected_px, min_half_window_px, **options)
        a = paired[0]
        others = [b for b in c if b is not a]
        gap = min(math.hypot(b[0] - a[0], b[1] - a[1]) for b in others)
        return find_dot_near(image, a, max(min_half_window_px, int(0.5 * gap)), **options)


@dataclass(frozen=True)
class CameraModel:
    """Intrinsic model of the camera as seen in its object plane (see the module docstring
    for the pixel and vision-frame conventions).

    image_size: (width, height) [px], e.g. the paper's (300, 240).
    pixel_size: width of one pixel in the object plane, along X_v [m per px].
    pixel_ratio: pixel height / pixel width [-] (the paper's pixel ratio); the height of a
        pixel, along Y_v, is pixel_size * pixel_ratio [m per px].
    Methods take floats or numpy arrays (element-wise).
    """

    image_size: tuple[int, int]
    pixel_size: float
    pixel_ratio: float = 1.0

    def __post_init__(self) -> None:
        w, h = self.image_size
        if w <= 0 or h <= 0:
            raise CameraError(
                f"image_size must be positive (width, height) px, got {self.image_size}"
            )
        if not (self.pixel_size > 0 and self.pixel_ratio > 0):
            raise CameraError(
                f"pixel_size and pixel_ratio must be > 0, got {self.pixel_size} "
                f"m/px and {self.pixel_ratio}"
            )

    @classmethod
    def from_tool(cls, params: dict) -> CameraModel:
        """The model a camera tool's cell-file params give (`image_size` [px], `pixel_size`
        [m/px] along x and y)."""
        w, h = (int(v) for v in params["image_size"])
        sx, sy = (float(v) for v in params["pixel_size"])
        return cls((w, h), sx, sy / sx)

    @property
    def pixel_size_xy(self) -> tuple[float, float]:
        """(sx, sy): pixel width and height in the object plane [m per px]."""
        return (self.pixel_size, self.pixel_size * self.pixel_ratio)

    @property
    def centre_px(self) -> tuple[float, float]:
        """Pixel coordinates (x, y) of the vision frame's origin, the image centre [px]."""
        return ((self.image_size[0] - 1) / 2.0, (self.image_size[1] - 1) / 2.0)

    @property
    def field_of_view(self) -> tuple[float, float]:
        """Width and height of the imaged area in the object plane [m]."""
        sx, sy = self.pixel_size_xy
        return (self.image_size[0] * sx, self.image_size[1] * sy)

    def pixel_to_vision(self, x_px: float, y_px: float) -> tuple[float, float]:
        """Pixel coordinates [px] → (X_v, Y_v) in the vision frame [m]."""
        cx, cy = self.centre_px
        sx, sy = self.pixel_size_xy
        return ((x_px - cx) * sx, (y_px - cy) * sy)

    def vision_to_pixel(self, x_v: float, y_v: float) -> tuple[float, float]:
        """(X_v, Y_v) in the vision frame [m] → pixel coordinates (x, y) [px]."""
        cx, cy = self.centre_px
        sx, sy = self.pixel_size_xy
        return (x_v / sx + cx, y_v / sy + cy)

    def measure(self, dot: DotMeasurement) -> tuple[float, float]:
        """A found dot's centroid in the vision frame (X_v, Y_v) [m]."""
        return self.pixel_to_vision(dot.x_px, dot.y_px)

    def in_view(self, x_v: float, y_v: float, margin_px: float = 0.0) -> bool:
        """Whether the vision-frame point [m] lies at least `margin_px` [px] inside the image
        (pixel centres span 0..width-1, 0..height-1)."""
        x, y = self.vision_to_pixel(x_v, y_v)
        w, h = self.image_size
        return bool(margin_px <= x <= w - 1 - margin_px and margin_px <= y <= h - 1 - margin_px)

"""The peer's camera for `benchmarks/handeye.py`: a pinhole camera imaging a chessboard.

Pixel coordinates are OpenCV's (and `robline.sensors.camera`'s): pixel (column i, row j)
has its centre at (x, y) = (i, j) [px]. The camera frame c is OpenCV's: X along the
columns, Y along the rows, Z along the view; a point (X, Y, Z) in c images at
(f X / Z + cx, f Y / Z + cy). The board frame b has the board in its z = 0 plane: with
(nx, ny) squares of side s, square (i, j) covers [i s, (i + 1) s] x [j s, (j + 1) s], the
inner corners are (i s, j s, 0) for i = 1..nx - 1, j = 1..ny - 1, and the board is light
beyond the squares.

Image formation, as `robline.sim.camera.render_dots` forms a dot image: each pixel's grey
level is the area average of the scene over the pixel, then a Gaussian optics blur,
additive Gaussian noise, rounding and clipping to 0..255. The area average: a pixel
within a pixel of an edge is split into `SUPERSAMPLE`² sub-samples, each with a
signed-distance ramp one sub-sample wide across the edge (symmetric, so edges are not
shifted); the corners OpenCV then finds lie within 0.006 px (RMS 0.001 px) of those in a
16 x 16-sub-sampled rendering, against 0.02 px of corner noise. The pinhole projection
is exact (the board plane maps to the image by a homography); no lens distortion, no
depth of field.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: sub-samples per pixel along each axis, for the pixels an edge may cross
SUPERSAMPLE = 4


@dataclass(frozen=True)
class Pinhole:
    """A distortion-free pinhole camera: focal length `f` [px], principal point (cx, cy)
    [px], `image_size` (width, height) [px]."""

    f: float
    cx: float
    cy: float
    image_size: tuple[int, int]

    @property
    def K(self) -> np.ndarray:
        """The 3x3 intrinsic matrix."""
        return np.array([[self.f, 0.0, self.cx], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    def project(self, T_c_b: np.ndarray, points_b: np.ndarray) -> np.ndarray:
        """Pixel coordinates (n, 2) [px] of points (n, 3) given in frame b [m]."""
        p = points_b @ T_c_b[:3, :3].T + T_c_b[:3, 3]
        return (p[:, :2] / p[:, 2:3]) @ np.diag([self.f, self.f]) + (self.cx, self.cy)


@dataclass(frozen=True)
class Chessboard:
    """`squares` (along x, along y) of side `square` [m]; its inner corners form the
    pattern OpenCV looks for, (squares_x - 1, squares_y - 1)."""

    squares: tuple[int, int]
    square: float

    @property
    def pattern_size(self) -> tuple[int, int]:
        """Inner corners per row and per column, as `cv2.findChessboardCorners` wants them."""
        return (self.squares[0] - 1, self.squares[1] - 1)

    @property
    def centre(self) -> np.ndarray:
        """The middle of the squares in frame b [m]."""
        return np.array([self.squares[0] * self.square / 2, self.squares[1] * self.square / 2,
                         0.0])

    def corners(self) -> np.ndarray:
        """The inner corners (n, 3) in frame b [m], row by row (x fastest)."""
        nx, ny = self.pattern_size
        j, i = np.mgrid[1:ny + 1, 1:nx + 1]
        return np.column_stack([i.ravel(), j.ravel(), np.zeros(i.size)]) * self.square


def _ramp(dist_px: np.ndarray, step: float) -> np.ndarray:
    """Coverage 0..1 of a sub-sample whose centre lies `dist_px` inside an edge [px]."""
    return np.clip(0.5 + dist_px / step, 0.0, 1.0)


def _light_at(G: np.ndarray, board: Chessboard, x: np.ndarray, y: np.ndarray, step: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """Light share of sub-samples `step` px wide centred at pixel coordinates (x, y), and
    each one's distance to the nearest edge [px]. `G` maps image to board (homogeneous)."""
    a = G[0, 0] * x + G[0, 1] * y + G[0, 2]
    b = G[1, 0] * x + G[1, 1] * y + G[1, 2]
    c = G[2, 0] * x + G[2, 1] * y + G[2, 2]
    u, v = a / c, b / c  # board coordinates [m]
    # |grad u|, |grad v| [m per px]: distances in the board over these are pixels
    gu = np.hypot(G[0, 0] - u * G[2, 0], G[0, 1] - u * G[2, 1]) / np.abs(c)
    gv = np.hypot(G[1, 0] - v * G[2, 0], G[1, 1] - v * G[2, 1]) / np.abs(c)
    s = board.square
    (nu, nv), (lu, lv) = board.squares, (board.squares[0] * s, board.squares[1] * s)
    ku = np.clip(np.rint(u / s), 0, nu)  # the nearest grid lines
    kv = np.clip(np.rint(v / s), 0, nv)
    du, dv = (u - ku * s) / gu, (v - kv * s) / gv  # signed, past the line [px]
    # (-1)^k: square k lies just past line k; square (i, j) is dark when i + j is even
    su = (1.0 - 2.0 * np.mod(ku, 2.0)) * (2.0 * _ramp(du, step) - 1.0)
    sv = (1.0 - 2.0 * np.mod(kv, 2.0)) * (2.0 * _ramp(dv, step) - 1.0)
    iu, iv = np.minimum(u, lu - u) / gu, np.minimum(v, lv - v) / gv  # inside the squares [px]
    inside = _ramp(iu, step) * _ramp(iv, step)
    light = 1.0 - inside + inside * 0.5 * (1.0 - su * sv)
    near = np.minimum(np.abs(du), np.abs(dv))
    near = np.where((iu > -near) & (iv > -near), near, np.minimum(np.abs(iu), np.abs(iv)))
    return light, near


def light_fraction(camera: Pinhole, board: Chessboard, T_c_b: np.ndarray,
                   supersample: int = SUPERSAMPLE) -> np.ndarray:
    """The share of each pixel's area that is light (height, width), before blur and noise.

    The squares with i + j even are dark; everything else (the other squares, the board's
    margin, the plate beyond) is light. Pixels within a pixel of an edge are sub-sampled.
    """
    w, h = camera.image_size
    light = np.ones((h, w))
    sx, sy = board.squares
    outline = np.array([[0, 0, 0], [sx, 0, 0], [sx, sy, 0], [0, sy, 0]]) * board.square
    box = camera.project(T_c_b, outline)  # the squares' bounding box, plus 2 px
    x0, y0 = np.maximum(np.floor(box.min(axis=0)).astype(int) - 2, 0)
    x1, y1 = np.minimum(np.ceil(box.max(axis=0)).astype(int) + 2, (w - 1, h - 1))
    if x1 < x0 or y1 < y0:
        return light  # the board is out of view
    H = camera.K @ np.column_stack([T_c_b[:3, 0], T_c_b[:3, 1], T_c_b[:3, 3]])
    G = np.linalg.inv(H)  # image -> board plane
    y, x = (a.astype(float) for a in np.mgrid[y0:y1 + 1, x0:x1 + 1])
    crop, near = _light_at(G, board, x, y, 1.0)
    edge = near < 1.0  # [px]: the pixel's area may hold an edge
    n = supersample
    offs = (np.arange(n) + 0.5) / n - 0.5
    oy, ox = (a.ravel() for a in np.meshgrid(offs, offs, indexing="ij"))
    sub, _ = _light_at(G, board, x[edge][:, None] + ox, y[edge][:, None] + oy, 1.0 / n)
    crop[edge] = sub.mean(axis=1)
    light[y0:y1 + 1, x0:x1 + 1] = crop
    return light


def render_board(camera: Pinhole, board: Chessboard, T_c_b: np.ndarray, *,
                 rng: np.random.Generator, blur_sigma_px: float = 0.8, dark: float = 40.0,
                 light: float = 200.0, noise_sigma: float = 2.0,
                 supersample: int = SUPERSAMPLE) -> np.ndarray:
    """A uint8 image (height, width) of `board` seen with pose `T_c_b` (b in c) [m]
    (`light_fraction` in grey levels `dark`..`light`, blurred, with noise from `rng`)."""
    img = dark + (light - dark) * light_fraction(camera, board, T_c_b, supersample)
    if blur_sigma_px > 0:  # as robline.sim.camera.render_dots: kernel to +-4 sigma
        k = 2 * int(np.ceil(4.0 * blur_sigma_px)) + 1
        img = cv2.GaussianBlur(img, (k, k), sigmaX=blur_sigma_px, sigmaY=blur_sigma_px,
                               borderType=cv2.BORDER_REPLICATE)
    if noise_sigma > 0:
        img = img + rng.normal(0.0, noise_sigma, size=img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


#: cornerSubPix search half-window [px] (the squares are about 20 px: stay within one)
SUBPIX_WINDOW = (6, 6)
SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4)


def find_corners(image: np.ndarray, board: Chessboard, predicted_px: np.ndarray
                 ) -> np.ndarray | None:
    """The board's inner corners (n, 2) [px] in `Chessboard.corners` order, or None.

    OpenCV's own detection (`findChessboardCorners`, then `cornerSubPix`). A chessboard
    pattern is symmetric: OpenCV may list its corners from any of the four outer corners.
    That labelling is settled against `predicted_px` (where the robot's reported pose and
    the nominal camera put them; a real set-up would use an asymmetric target): the one of
    the four orderings nearest the prediction. It never moves a corner.
    """
    nx, ny = board.pattern_size
    found, corners = cv2.findChessboardCorners(image, (nx, ny),
                                               flags=cv2.CALIB_CB_ADAPTIVE_THRESH
                                               | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found or corners is None or len(corners) != nx * ny:
        return None
    corners = cv2.cornerSubPix(image, corners, SUBPIX_WINDOW, (-1, -1), SUBPIX_CRITERIA)
    grid = corners.reshape(ny, nx, 2)
    target = predicted_px.reshape(ny, nx, 2)
    options = (grid, grid[::-1], grid[:, ::-1], grid[::-1, ::-1])
    best = min(options, key=lambda g: float(np.sum((g - target) ** 2)))
    return best.reshape(-1, 2).astype(float)

"""`VirtualCamera`: the virtual cell's camera, imaging the TRUE feature dots under the TRUE TCF.

`capture()` looks from the camera's true TCF (the true flange pose, repeatability noise
included, times the true `T_e_tcf`): every fixed frame of kind `feature` (cal_dot, p1..a8;
a fiducial on a part goes where the part is now, as delivered, held or placed) is
projected orthographically into the true vision frame v (the TCF: object plane at z = 0,
X_v along columns, Y_v along rows, Z_v down the view), converted to pixels with the TRUE
camera model (nominal pixel size times 1 + `simulation.camera.pixel_size_error`) and rendered
(as `robline.sim.camera.render_dots` renders, but with a blur per dot) as a disc of radius
`dot_radius` (or the feature's own `shape` radius, if it has one).

The camera reads the cell's true state (`robline.sim.state.TrueState`), handed to it by the
`VirtualCell` that owns it.

Focus, kept simple: a dot with |z_v| <= depth_of_field is sharp (blur `blur_sigma`); beyond,
the blur sigma grows by `defocus_blur` [px per mm] of |z_v| - depth_of_field; a dot with
|z_v| > view_depth is not imaged at all. The disc is not foreshortened by a tilted view.

`model` is the NOMINAL `CameraModel` (the cell file's): what robline knows. The pixel noise
comes from the camera's own stream of the cell's seed, so images never shift the robot's noise.
"""

from __future__ import annotations

import numpy as np

from robline.cell.spec import WORLD, CellSpec, ToolSpec
from robline.geometry import inv
from robline.sensors.camera import CameraModel
from robline.sim.camera import blurred_patch, grey_image
from robline.sim.state import TrueState
from robline.sim.world import root_of


def camera_model(tool: ToolSpec, scale: tuple[float, float] = (1.0, 1.0)) -> CameraModel:
    """The `CameraModel` of a camera tool's params, pixel sizes scaled by `scale` (x, y)."""
    w, h = (int(v) for v in tool.params["image_size"])
    sx, sy = (float(v) for v in tool.params["pixel_size"])
    sx, sy = sx * scale[0], sy * scale[1]
    return CameraModel((w, h), sx, sy / sx)


def _shape_radius(shape: object) -> float | None:
    if isinstance(shape, dict):
        if "sphere" in shape:
            return float(shape["sphere"])
        cyl = shape.get("cylinder")
        if isinstance(cyl, dict):
            return float(cyl["radius"])
        if isinstance(cyl, (list, tuple)):
            return float(cyl[0])
    return None


def _part_of(spec: CellSpec, name: str) -> str | None:
    """The part a frame hangs on (a fiducial on a part), or None."""
    frames = spec.frames
    parent: str | None = frames[name].parent
    while parent is not None and parent in frames:
        if frames[parent].kind == "part":
            return parent
        parent = frames[parent].parent
    return None


class VirtualCamera:
    """The camera tool `tool` of a virtual cell, imaging its true state `state` (see the
    module docstring); `rng` the camera's own pixel-noise stream."""

    def __init__(self, state: TrueState, tool: str, rng: np.random.Generator) -> None:
        self.name = tool
        self._state = state
        self._rng = rng
        spec = state.spec
        self.model: CameraModel = camera_model(spec.tools[tool])  #: the NOMINAL model
        optics = state.truth.config.camera
        self._optics = optics
        self._true_model = camera_model(
            spec.tools[tool], (1.0 + optics.pixel_size_error[0], 1.0 + optics.pixel_size_error[1])
        )
        w, h = self.model.image_size
        self._canvas = np.zeros((h, w))  # the coverage, reused by every capture
        self._noise = np.empty((h, w))  # the pixel noise, reused by every capture
        self._dots: dict[str, float] = {}  # feature name -> radius [m]
        self._on_part: dict[str, tuple[str, np.ndarray]] = {}  # feature -> (part, T_part_f)
        for name, f in spec.frames.items():
            if f.kind == "feature" and root_of(spec, name) == WORLD:
                r = _shape_radius(f.attrs.get("shape"))
                self._dots[name] = optics.dot_radius if r is None else r
                part = _part_of(spec, name)
                if part is not None:  # a fiducial: it goes where its part goes
                    truth = state.truth
                    self._on_part[name] = (part, inv(truth.T_w(part)) @ truth.T_w(name))

    def dots_in_view(self) -> list[tuple[str, float, float, float]]:
        """(name, x_v, y_v, z_v) [m] of each feature dot imaged now, TRUE (simulation only)."""
        T_v_w = inv(self._state.T_w_tcf(self.name))
        m, o = self._true_model, self._optics
        w, h = m.image_size
        parts = self._state.part_poses() if self._on_part else {}
        poses = self._state.truth.poses  # the fixed frames' true poses in world
        names = list(self._dots)
        P = np.empty((4, len(names)))  # every dot's true position in world (homogeneous)
        for i, name in enumerate(names):
            on_part = self._on_part.get(name)
            if on_part is not None:
                P[:, i] = (parts[on_part[0]] @ on_part[1])[:, 3]
            else:
                P[:, i] = poses[name][:, 3]
        V = T_v_w @ P  # in the true vision frame [m]
        x, y = m.vision_to_pixel(V[0], V[1])
        radius = np.array([self._dots[n] for n in names])
        blur = o.blur_sigma + o.defocus_blur * np.maximum(0.0, np.abs(V[2]) - o.depth_of_field)
        reach = radius / m.pixel_size_xy[0] + 4 * blur + 2  # [px], generous
        seen = (np.abs(V[2]) <= o.view_depth) & (-reach <= x) & (x <= w - 1 + reach)
        seen &= (-reach <= y) & (y <= h - 1 + reach)
        return [
            (names[i], float(V[0, i]), float(V[1, i]), float(V[2, i])) for i in np.flatnonzero(seen)
        ]

    def _blur(self, z: float) -> float:
        o = self._optics
        return o.blur_sigma + o.defocus_blur * max(0.0, abs(z) - o.depth_of_field)

    def capture(self) -> np.ndarray:
        """A grey-scale image (height, width) uint8 of what lies under the camera now."""
        m, o = self._true_model, self._optics
        w, h = m.image_size
        cov = self._canvas
        cov.fill(0.0)
        for name, x_v, y_v, z_v in self.dots_in_view():
            x, y = m.vision_to_pixel(x_v, y_v)
            r_px = self._dots[name] / m.pixel_size_xy[0]
            patch = blurred_patch((h, w), (x, y), r_px, r_px / m.pixel_ratio, self._blur(z_v))
            if patch is not None:
                patch.max_into(cov)
        return grey_image(cov, o.background, o.foreground, o.noise_sigma, self._rng, self._noise)

"""The robot's stated repeatability as a noise model, and what it does to a point of the
tool: the covariance [m²] in the base plane of a point carried by a perturbed flange.

The cell states the robot's repeatability RP [m] (`robot.repeatability`, an ISO 9283 ±
band: 3 sigma). Each arrival at a pose perturbs the flange by a translation delta ~ N(0,
sigma_p² I) and a rotation omega ~ N(0, sigma_r² I) in the base axes, sigma_p = RP / 3,
sigma_r = sigma_p / `NOISE_ARM` (the cell gives no angular repeatability: the band over an
arm of 0.3 m, as docs/cells.md states for the virtual cell's default). A point at r from
the flange origin (base axes) then moves by delta + omega x r, whose plane part has

    C = sigma_p² I2 + sigma_r² [[r_y² + r_z², -r_x r_y], [-r_x r_y, r_x² + r_z²]]

(the x, y block of [r]x [r]x^T). A look with a camera, a pick and a place each are one
arrival; the mean of n arrivals has C / n.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["NOISE_ARM", "Repeatability", "plane_covariance"]

NOISE_ARM = 0.3  #: [m] the arm over which the positional band is taken as the angular one


@dataclass(frozen=True)
class Repeatability:
    """The flange's noise per arrival: sigma_p [m] per axis, sigma_r [rad] per axis."""

    sigma_p: float
    sigma_r: float

    @classmethod
    def stated(cls, repeatability: float) -> Repeatability:
        """From the cell's stated repeatability (a 3 sigma band) [m]."""
        sigma_p = float(repeatability) / 3.0
        return cls(sigma_p, sigma_p / NOISE_ARM)


def plane_covariance(noise: Repeatability, r: np.ndarray) -> np.ndarray:
    """The 2 x 2 covariance [m²] in the base plane of a point at `r` (3,) [m] from the
    flange origin (base axes), for one arrival (module docstring)."""
    rx, ry, rz = (float(v) for v in np.asarray(r, dtype=float)[:3])
    lever = np.array([[ry * ry + rz * rz, -rx * ry], [-rx * ry, rx * rx + rz * rz]])
    out: np.ndarray = noise.sigma_p**2 * np.eye(2) + noise.sigma_r**2 * lever
    return out

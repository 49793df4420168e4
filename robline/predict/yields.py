"""The probability that a zero-mean 2-D Gaussian error lies within a circle.

With the covariance's eigenvalues s1², s2² and, along the direction phi from the first
principal axis, a(phi) = cos² phi / s1² + sin² phi / s2², the radial integral is closed:

    P(|e| <= t) = 1 / (2 pi s1 s2) * integral over phi of (1 - exp(-t² a / 2)) / a

and the angular one is taken by the midpoint rule over `STEPS` angles (exact to ~1e-12
for the ratios of axes met here: the integrand is smooth and periodic).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["STEPS", "within_circle"]

STEPS = 720  #: angles of the midpoint rule


def within_circle(C: np.ndarray, t: float) -> float:
    """P(|e| <= t) for e ~ N(0, C), C 2 x 2 [m²], t [m] (module docstring)."""
    if t <= 0.0:
        return 0.0
    w = np.linalg.eigvalsh(np.asarray(C, dtype=float))
    if w[0] <= 0.0:  # degenerate: a line (or a point), the 1-D answer along it
        return 1.0 if w[1] <= 0.0 else math.erf(t / math.sqrt(2.0 * w[1]))
    phi = (np.arange(STEPS) + 0.5) * (2.0 * math.pi / STEPS)
    a = np.cos(phi) ** 2 / w[0] + np.sin(phi) ** 2 / w[1]
    inner = -np.expm1(-0.5 * t * t * a) / a
    return float(inner.mean() / math.sqrt(w[0] * w[1]))

"""Least-squares circle and conic of a circular-test path (ISO 230-4 LSQ circle, the 45° ellipse of §7.2)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ballscrew_ros.analysis.dbb.types import CircleFit, EllipseFit, as_path


def fit_circle(x: ArrayLike, y: ArrayLike) -> CircleFit:
    """Algebraic least-squares circle (Kåsa): x² + y² = 2a·x + 2b·y + c solved with ``numpy.linalg.lstsq``.

    Exact for points on a circle; for the small deviations of a circular test it equals the ISO 230-4 LSQ
    circle to second order. Coordinates are centred on their mean first for conditioning.
    """
    x = as_path("x", x)
    y = as_path("y", y)
    if x.shape != y.shape:
        raise ValueError(f"x and y differ in length: {x.size} vs {y.size}")
    x0, y0 = float(np.mean(x)), float(np.mean(y))
    u, v = x - x0, y - y0
    scale = float(np.sqrt(np.mean(u * u + v * v)))
    if not scale > 0.0:
        raise ValueError("the path is a single point; no circle can be fitted")
    u, v = u / scale, v / scale
    design = np.column_stack([2.0 * u, 2.0 * v, np.ones_like(u)])
    (a, b, c), *_ = np.linalg.lstsq(design, u * u + v * v, rcond=None)
    r2 = c + a * a + b * b
    if not r2 > 0.0:
        raise ValueError("the path is degenerate (collinear points); no circle can be fitted")
    cx, cy, radius = x0 + a * scale, y0 + b * scale, math.sqrt(r2) * scale
    resid = np.hypot(x - cx, y - cy) - radius
    return CircleFit(float(cx), float(cy), float(radius), float(np.sqrt(np.mean(resid * resid))))


def fit_ellipse(x: ArrayLike, y: ArrayLike, centre: tuple[float, float]) -> EllipseFit:
    """Least-squares conic A·u² + B·uv + C·v² + D·u + E·v = 1 in u = x − x_c, v = y − y_c (``lstsq``).

    Semi-axes from the eigenvalues of [[A, B/2], [B/2, C]] after moving to the conic's own centre.
    """
    x = as_path("x", x)
    y = as_path("y", y)
    u, v = x - centre[0], y - centre[1]
    scale = float(np.sqrt(np.mean(u * u + v * v)))
    if not scale > 0.0:
        raise ValueError("the path is a single point; no ellipse can be fitted")
    u, v = u / scale, v / scale
    design = np.column_stack([u * u, u * v, v * v, u, v])
    (A, B, C, D, E), *_ = np.linalg.lstsq(design, np.ones_like(u), rcond=None)
    M = np.array([[A, 0.5 * B], [0.5 * B, C]])
    lam, vec = np.linalg.eigh(M)
    if not lam[0] > 0.0:
        raise ValueError("the path is not elliptical (fitted conic is not an ellipse)")
    c = -0.5 * np.linalg.solve(M, np.array([D, E]))
    k = 1.0 + float(c @ M @ c)
    semi = np.sqrt(k / lam) * scale  # lam ascending -> semi descending: semi[0] is the major semi-axis
    major_dir = vec[:, 0]
    orientation = math.atan2(major_dir[1], major_dir[0]) % math.pi
    return EllipseFit(
        orientation=float(orientation),
        major=float(semi[0]),
        minor=float(semi[1]),
        xy_coupling=float(B / (A + C)),
        scale_ratio=float(math.sqrt(C / A)) if A > 0.0 and C > 0.0 else math.nan,
    )

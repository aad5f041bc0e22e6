"""Encoder quantization of the measured screw angle, shared by the offline simulator and the ROS plant node.

An ideal incremental encoder reports θ rounded to a whole number of counts: θ_q = q·round(θ/q) with the
resolution q = 2π / counts_per_rev (rad). The velocity the plant publishes is left unquantized (a drive's
velocity estimate is a separate filter design, not modelled here).
"""

from __future__ import annotations

import math

from ballscrew_ros import bounds


def resolution(counts_per_rev: float) -> float:
    """Angle per count q = 2π / counts_per_rev (rad); ValueError unless counts_per_rev is finite and > 0."""
    bounds.positive("counts_per_rev", counts_per_rev)
    return 2.0 * math.pi / counts_per_rev


def quantize(theta: float, q: float | None) -> float:
    """θ rounded to the nearest multiple of ``q`` (rad); ``None`` or 0 = ideal (unquantized) measurement."""
    if q is None or q == 0.0:
        return float(theta)
    bounds.positive("encoder resolution", q)
    return q * round(theta / q)

"""Conventional sliding-mode control with a boundary layer, eqs (9)-(11): u = û + v_c, v_c = −K·sat(s/φ)."""

from __future__ import annotations

from typing import ClassVar

from ballscrew_ros.control.base import Controller


class SMC(Controller):
    """Eq (11) on s = (d/dt + λ)²ξ; K = F̃ + η (§6: λ = 150, η = 120, φ = 0.1) (:func:`~ballscrew_ros.control.
    kernel.robust`)."""

    name: ClassVar[str] = "smc"
    default_sampling_c: ClassVar[float] = 1.0

"""Complementary sliding-mode control, eqs (14)-(15): v_c = −K·sat((s + s_c)/φ), s + s_c = 2(ė + λe)."""

from __future__ import annotations

from typing import ClassVar

from ballscrew_ros.control.base import Controller


class CSMC(Controller):
    """Eq (15); K = F̃ + η (§6: λ = 150, η = 20, φ = 0.1). d(s + s_c)/dt ≈ 2ë, hence sampling c = 2
    (:func:`~ballscrew_ros.control.kernel.robust`)."""

    name: ClassVar[str] = "csmc"
    default_sampling_c: ClassVar[float] = 2.0

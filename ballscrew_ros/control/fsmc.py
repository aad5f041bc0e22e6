"""Fuzzy sliding-mode control, eq (17): u = û + K_f(s, s_c), K_f from the 9 Mamdani rules of §6."""

from __future__ import annotations

from typing import ClassVar

from ballscrew_ros.control.base import Controller


class FSMC(Controller):
    """K_f = fuzzy_out_scale · centroid(s / fuzzy_s_scale, s_c / fuzzy_sc_scale) (N·m); §6: λ = 150
    (:func:`~ballscrew_ros.control.kernel.robust`, the inference of :mod:`~ballscrew_ros.control.fuzzy`).

    With ``sampling_aware`` the input scales are widened like the boundary layer: S_eff = max(S, c·T·K_out/J_law).
    """

    name: ClassVar[str] = "fsmc"
    default_sampling_c: ClassVar[float] = 2.0

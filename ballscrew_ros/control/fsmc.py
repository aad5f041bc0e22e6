"""Fuzzy sliding-mode control, eq (17): u = û + K_f(s, s_c), K_f from the 9 Mamdani rules of §6."""

from __future__ import annotations

from typing import ClassVar

from ballscrew_ros.control.base import Controller
from ballscrew_ros.control.config import ControllerConfig
from ballscrew_ros.control.fuzzy import FuzzyInference


class FSMC(Controller):
    """K_f = fuzzy_out_scale · centroid(s / fuzzy_s_scale, s_c / fuzzy_sc_scale) (N·m); §6: λ = 150.

    With ``sampling_aware`` the input scales are widened like the boundary layer: S_eff = max(S, c·T·K_out/J_law).
    """

    name: ClassVar[str] = "fsmc"
    default_sampling_c: ClassVar[float] = 2.0

    def __init__(self, config: ControllerConfig) -> None:
        super().__init__(config)
        self.fuzzy = FuzzyInference(
            config.fuzzy_input_mf,
            config.fuzzy_output_mf,
            config.fuzzy_s_scale,
            config.fuzzy_sc_scale,
            config.fuzzy_out_scale,
        )
        self._s_scale = config.fuzzy_s_scale
        self._sc_scale = config.fuzzy_sc_scale
        if config.sampling_aware:
            floor = self._c * config.dt * config.fuzzy_out_scale / self._J
            self._s_scale = max(self._s_scale, floor)
            self._sc_scale = max(self._sc_scale, floor)

    def robust(self, s: float, s_c: float, v: float) -> float:
        return self.fuzzy(s, s_c, self._s_scale, self._sc_scale)

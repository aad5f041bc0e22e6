"""Measured facts of the readings at 1 kHz that hold robustly (doc/control_design.md, "Every reading at 1 kHz").

Each is checked unperturbed and with θ(0) moved by 2e-12 rad, because the chattering loops are chaotic.
"""

import pytest

from ballscrew_ros.analysis.metrics import scenario_figures
from ballscrew_ros.control import ControllerConfig
from ballscrew_ros.control.friction import bound_torque
from ballscrew_ros.loop.sim import run
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.physics import BOUND

pytestmark = pytest.mark.numeric


def figures(name: str, scenario: str, duration: float, offset: float, **overrides) -> dict:
    cfg = ControllerConfig.for_controller(name, **overrides)
    ref = SCENARIOS[scenario]
    res = run(name, ref, duration, 1000.0, cfg, start_on_reference=ref.kind == "sine", initial_offset=offset)
    return scenario_figures(res)


@pytest.mark.parametrize("offset", [0.0, 2e-12])
def test_eta_in_newton_metres_makes_smc_a_large_relay(offset):
    """eta_torque: K = F̃ + 120 N·m instead of F̃ + Ĵ·120 = F̃ + 0.044 N·m, so the 1 kHz relay is ~14× bigger."""
    ratio = (bound_torque(0.0, BOUND) + 120.0) / (bound_torque(0.0, BOUND) + 120.0 * ControllerConfig().inertia)
    eta = figures("smc", "sine_5mm", 0.5, offset, reading="eta_torque")
    cons = figures("smc", "sine_5mm", 0.5, offset)
    assert eta["chatter"] > 0.5 * ratio * cons["chatter"], (eta["chatter"], cons["chatter"], ratio)
    assert eta["rms_error_um"] > 5.0 * cons["rms_error_um"]


@pytest.mark.parametrize("offset", [0.0, 2e-12])
def test_smc_tracks_the_slow_sine_better_without_the_friction_feedforward(offset):
    """The feedforward f̂ (hat parameters of Table 2) costs SMC ≥ 10× in RMS error on 0.01 sin t: why ``auto``
    (the default) runs SMC without it."""
    none = figures("smc", "sine_0.01mm", 2.0, offset)
    ff = figures("smc", "sine_0.01mm", 2.0, offset, friction_estimate="feedforward")
    assert ControllerConfig.for_controller("smc").friction_estimate_for("smc") == "none"
    assert none["rms_error_um"] < 0.1 * ff["rms_error_um"], (none["rms_error_um"], ff["rms_error_um"])

"""Offline closed loop: the shared code path, result arrays, divergence reporting, start on the reference."""

import numpy as np
import pytest

from ballscrew_ros.control import ControllerConfig, make_controller
from ballscrew_ros.physics.plant import BallScrewPlant
from ballscrew_ros.reference import SCENARIOS
from ballscrew_ros.sim import SimulationDiverged, run, simulate


def test_result_is_the_same_as_stepping_by_hand():
    ref = SCENARIOS["sine_5mm"]
    res = run("fsmc", ref, 0.05, 1000.0, start_on_reference=True)
    assert len(res.t) == 50 and res.t[1] == pytest.approx(1e-3)
    c = make_controller("fsmc")
    p = BallScrewPlant()
    r0 = ref.sample(0.0)
    from ballscrew_ros.physics import lugre

    p.reset((r0.theta, r0.omega, float(lugre.steady_state_z(r0.omega, p.friction))))
    c.reset(float(lugre.steady_state_z(r0.omega, c.config.nominal_params)))
    for k in range(50):
        out = c.compute(k * 1e-3, p.state.theta, p.state.omega, ref.sample(k * 1e-3))
        assert out.torque == res.torque[k]
        p.step(out.torque, 1e-3)
    assert np.allclose(res.x, res.l_p * res.theta) and np.allclose(res.error, res.theta - res.reference)


def test_divergence_names_controller_reading_and_rate():
    cfg = ControllerConfig.for_controller("smc", reading="literal")
    with pytest.raises(SimulationDiverged, match=r"smc \(reading=literal.*rate=1000 Hz"):
        run("smc", SCENARIOS["step_1mm"], 0.5, 1000.0, cfg)


def test_rate_mismatch_is_an_error():
    with pytest.raises(ValueError, match="rate_hz"):
        simulate(make_controller("smc"), SCENARIOS["step_1mm"], 0.01, rate_hz=10_000.0)


def test_start_on_reference_removes_the_start_up_transient():
    ref = SCENARIOS["sine_5mm"]
    on = run("csmc", ref, 0.1, 1000.0, start_on_reference=True)
    rest = run("csmc", ref, 0.1, 1000.0)
    assert on.error[0] == 0.0 and np.max(np.abs(on.error_travel)) < 0.2 * np.max(np.abs(rest.error_travel))


def test_near_continuous_smc_holds_the_boundary_layer_precision():
    """Eq (13): inside |s| ≤ φ, |e| ≤ φ/λ; at 100 kHz the SMC step reaches and keeps it."""
    res = run("smc", SCENARIOS["step_1mm"], 0.3, 100_000.0)
    late = res.t > 0.2
    assert np.max(np.abs(res.s[late])) <= 0.1 * 1.01
    assert np.max(np.abs(res.error[late])) <= 0.1 / 150.0

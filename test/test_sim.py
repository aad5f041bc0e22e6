"""Offline closed loop: the shared code path, result arrays, divergence reporting, start on the reference."""

import numpy as np
import pytest

from ballscrew_ros.control import ControllerConfig, make_controller
from ballscrew_ros.control.config import READINGS
from ballscrew_ros.loop.sim import SimulationDiverged, run, simulate
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.encoder import resolution

pytestmark = pytest.mark.numeric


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
        assert (res.theta[k], res.omega[k], res.z[k]) == tuple(p.state)  # the true plant state (θ, ω, z)
        out = c.compute(k * 1e-3, p.state.theta, p.state.omega, ref.sample(k * 1e-3))
        assert out.torque == res.torque[k]
        p.step(out.torque, 1e-3)
    assert np.array_equal(res.theta_measured, res.theta)  # no encoder: the controller sees the true θ
    assert np.allclose(res.x, res.l_p * res.theta) and np.allclose(res.error, res.theta - res.reference)


def test_divergence_names_controller_reading_and_rate():
    cfg = ControllerConfig.for_controller("smc", reading="literal")
    with pytest.raises(SimulationDiverged, match=r"smc \(reading=literal.*rate=1000 Hz"):
        run("smc", SCENARIOS["step_1mm"], 0.5, 1000.0, cfg)


def test_rate_mismatch_is_an_error():
    with pytest.raises(ValueError, match="rate_hz"):
        simulate(make_controller("smc"), SCENARIOS["step_1mm"], 0.01, rate_hz=10_000.0)


def test_start_on_reference_removes_the_start_up_transient():
    """Near-continuous SMC (no f̂) on 5 sin t: from rest, ė(0) = −θ̇_r(0) winds up ξ (≈ 16 µm); on the reference,
    none. (At 1 kHz the loop's own chatter, 20–50 µm max, hides the start either way.)"""
    ref = SCENARIOS["sine_5mm"]
    cfg = ControllerConfig.for_controller("smc", friction_estimate="none", dt=1e-5)
    on = run("smc", ref, 0.05, 100_000.0, cfg, start_on_reference=True)
    rest = run("smc", ref, 0.05, 100_000.0, cfg)
    assert on.error[0] == 0.0 and np.max(np.abs(on.error_travel)) < 0.2 * np.max(np.abs(rest.error_travel))


def test_near_continuous_smc_holds_the_boundary_layer_precision():
    """Eq (13): inside |s| ≤ φ, |e| ≤ φ/λ; at 100 kHz the SMC step reaches and keeps it."""
    res = run("smc", SCENARIOS["step_1mm"], 0.3, 100_000.0)
    late = res.t > 0.2
    assert np.max(np.abs(res.s[late])) <= 0.1 * 1.01
    assert np.max(np.abs(res.error[late])) <= 0.1 / 150.0


def test_encoder_quantizes_what_the_controller_sees_not_the_plant():
    q = resolution(4096)  # 1.53e-3 rad = 2.44 µm of travel per count
    ref = SCENARIOS["step_1mm"]
    res = run("smc", ref, 0.2, 1000.0, encoder_resolution=q)
    assert np.array_equal(res.theta_measured, q * np.round(res.theta / q))
    off_grid = np.abs(res.theta / q - np.round(res.theta / q)) > 1e-3
    assert off_grid.mean() > 0.9  # the true θ is not quantized
    c = make_controller("smc")  # the recorded torques are the law applied to the quantized θ
    for k in range(len(res.t)):
        out = c.compute(res.t[k], res.theta_measured[k], res.omega[k], ref.sample(res.t[k]))
        assert out.torque == res.torque[k]
    ideal = run("smc", ref, 0.2, 1000.0)
    assert not np.array_equal(ideal.torque, res.torque)


def test_bad_encoder_resolution_is_an_error():
    with pytest.raises(ValueError, match="encoder_resolution"):
        run("smc", SCENARIOS["step_1mm"], 0.01, 1000.0, encoder_resolution=-1e-3)


@pytest.mark.parametrize("name", ["smc", "csmc", "fsmc"])
@pytest.mark.parametrize("reading", READINGS)
def test_observer_friction_estimate_diverges_with_a_clear_error_at_1khz(name, reading):
    """f̂ from the measured ω feeds back σ̂₁·dẑ/dt ≈ 632 N·m·s/rad ≫ 2J/T = 0.74: it blows up within 20 ms."""
    cfg = ControllerConfig.for_controller(name, reading=reading, friction_estimate="observer")
    what = rf"{name} \(reading={reading}, f_hat=observer, rate=1000 Hz\)"
    for scenario in ("step_1mm", "sine_5mm"):
        ref = SCENARIOS[scenario]
        with pytest.raises(SimulationDiverged, match=what):
            run(name, ref, 0.1, 1000.0, cfg, start_on_reference=ref.kind == "sine")


def test_initial_offset_moves_only_the_initial_angle():
    ref = SCENARIOS["sine_5mm"]
    base = run("smc", ref, 0.002, 1000.0, start_on_reference=True)
    moved = run("smc", ref, 0.002, 1000.0, start_on_reference=True, initial_offset=1e-9)
    assert moved.theta[0] - base.theta[0] == pytest.approx(1e-9, rel=1e-6)
    assert (moved.omega[0], moved.z[0]) == (base.omega[0], base.z[0])
    with pytest.raises(ValueError, match="initial_offset"):
        run("smc", ref, 0.002, 1000.0, initial_offset=float("nan"))

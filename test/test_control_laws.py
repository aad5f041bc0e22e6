"""The laws compute eqs (8)-(17) as written, readings scale them as documented, switching is bumpless."""

import math

import pytest

from ballscrew_ros.control import ControllerConfig, limit_torque, make_controller, switch_controller
from ballscrew_ros.control.friction import bound_torque, hold_average
from ballscrew_ros.loop.trajectory import ReferenceSample
from ballscrew_ros.physics import BOUND

pytestmark = pytest.mark.numeric

REF = ReferenceSample(0.3, 2.0, -1.5)


@pytest.mark.parametrize("reading", ["consistent", "eta_torque", "literal"])
def test_smc_is_eqs_8_to_11(reading):
    cfg = ControllerConfig.for_controller("smc", reading=reading, friction_estimate="none", dt=1e-3)
    c = make_controller("smc", cfg)
    c.compute(0.0, 0.3, 2.0, REF)  # e = 0: ξ stays 0
    theta, omega = 0.3 + 1e-4, 2.0 - 3e-3
    out = c.compute(1e-3, theta, omega, REF)
    lam, T = 150.0, 1e-3
    e, ed = theta - REF.theta, omega - REF.omega
    xi = 0.5 * T * e  # trapezoid from e_0 = 0
    J = 1.0 if reading == "literal" else cfg.inertia
    eta = cfg.inertia * 120.0 if reading == "consistent" else 120.0
    s = ed + 2 * lam * e + lam**2 * xi
    assert out.s == pytest.approx(s)
    assert out.s_c == pytest.approx(ed - lam**2 * xi)
    assert out.u_eq == pytest.approx(J * (REF.alpha - 3 * lam**2 * e - 3 * lam * ed - lam**3 * xi))
    K = bound_torque(REF.omega, BOUND) + eta
    assert out.u_switch == pytest.approx(-K * max(-1.0, min(1.0, s / 0.1)))
    assert out.torque == pytest.approx(out.u_eq + out.u_switch)


def test_csmc_switches_on_s_plus_sc_and_sampling_aware_widens_phi():
    cfg = ControllerConfig.for_controller("csmc", friction_estimate="none")
    c = make_controller("csmc", cfg)
    out = c.compute(0.0, 0.3 + 1e-6, 2.0, REF)
    K = bound_torque(REF.omega, BOUND) + cfg.inertia * 20.0
    assert out.u_switch == pytest.approx(-K * max(-1.0, min(1.0, (out.s + out.s_c) / 0.1)))
    wide = make_controller("csmc", cfg.replace(sampling_aware=True))
    assert wide.layer(K) == pytest.approx(2 * 1e-3 * K / cfg.inertia)
    assert abs(wide.compute(0.0, 0.3 + 1e-6, 2.0, REF).u_switch) < abs(out.u_switch)


def test_switch_is_bumpless_and_carries_state():
    smc = make_controller("smc")
    for k in range(50):
        smc.compute(k * 1e-3, 0.3 + 1e-5 * k, 1.9, REF)
    fsmc = switch_controller(smc, "fsmc")
    assert fsmc.state == smc.state
    fresh = make_controller("fsmc")
    fresh.load_state(smc.state)
    assert fsmc.compute(0.05, 0.3005, 1.9, REF) == fresh.compute(0.05, 0.3005, 1.9, REF)
    with pytest.raises(ValueError, match="dt"):
        switch_controller(smc, "csmc", ControllerConfig.for_controller("csmc", dt=1e-4))


def test_guard_and_bad_measurements():
    assert limit_torque(50.0, 20.0) == 20.0 and limit_torque(-50.0, 20.0) == -20.0
    with pytest.raises(ValueError, match="finite"):
        limit_torque(math.nan)
    c = make_controller("fsmc", ControllerConfig.for_controller("fsmc", max_torque=5.0))
    assert abs(c.compute(0.0, 0.0, 0.0, ReferenceSample(0.628, 0.0, 0.0)).torque) == 5.0
    with pytest.raises(ValueError, match="omega"):
        c.compute(0.0, 0.0, math.inf, REF)


@pytest.mark.parametrize("name", ["smc", "csmc", "fsmc"])
def test_skipped_samples_integrate_over_the_gap(name):
    """compute(..., steps=n): ξ's trapezoid and ẑ's frozen-velocity hold span n·T (a controller that skipped
    states); steps=1 is the plain call, bit for bit."""
    T = 1e-3
    ref = ReferenceSample(0.0, 0.2, 0.0)
    plain, gap = (make_controller(name, ControllerConfig.for_controller(name)) for _ in range(2))
    for law in (plain, gap):
        law.compute(0.0, 1e-5, 0.1, ref)
    a = plain.compute(T, 2e-5, 0.1, ref)
    assert gap.compute(T, 2e-5, 0.1, ref, 1) == a and gap.state == plain.state
    z = gap.z_hat
    gap.compute(4 * T, 3e-5, 0.1, ref, steps=3)
    assert gap.xi == pytest.approx(plain.xi + 0.5 * 3 * T * (2e-5 + 3e-5), rel=1e-12)
    nominal = ControllerConfig.for_controller(name).nominal_params
    for _ in range(3):  # frozen v over 3 holds = one hold of 3T (the exact solution of eq (1))
        z = hold_average(z, 0.2, T, nominal).z_next
    assert gap.z_hat == pytest.approx(z, rel=1e-12)
    with pytest.raises(ValueError, match="steps"):
        gap.compute(5 * T, 0.0, 0.0, ref, steps=0)

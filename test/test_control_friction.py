"""The friction feedforward holds the average of eq (2) along the exact solution of eq (1) over each sample."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp, trapezoid

from ballscrew_ros.control import ControllerConfig, make_controller
from ballscrew_ros.control.friction import hold_average
from ballscrew_ros.loop.sim import run
from ballscrew_ros.loop.trajectory import ReferenceSample, Sine
from ballscrew_ros.physics import NOMINAL
from ballscrew_ros.physics.lugre import friction, z_dot

pytestmark = pytest.mark.numeric

DT = 1e-3


def numerical_hold(z0: float, v: float, dt: float = DT, n: int = 200_001) -> tuple[float, float]:
    """ẑ(dt) and mean F̂ over [0, dt] by integrating eq (1) (LSODA, rtol 1e-12) and eq (2) on a fine grid."""
    tau = np.linspace(0.0, dt, n)
    sol = solve_ivp(
        lambda _t, z: z_dot(v, z, NOMINAL), (0.0, dt), [z0], method="LSODA", t_eval=tau, rtol=1e-12, atol=1e-18
    )
    z = sol.y[0]
    return float(z[-1]), float(trapezoid(friction(v, z, NOMINAL), tau) / dt)


G0 = 6.24 / 2e5  # ĝ(v) for |v| ≫ v̂_s (rad)


@pytest.mark.parametrize(
    ("z0", "v"),
    [
        (G0, -0.124),  # the first sample after the reversal of sin 2πt · 5 mm: ẑ flips within the hold
        (0.0, 2.0),  # break-away from rest at a fast reference
        (-G0, 1e-3),  # slow reversal: x = aT ≈ 0.03, the transient spans many samples
        (2e-5, -4e-3),  # inside the Stribeck region (v̂_s = 5e-3)
        (1e-5, 1e-9),  # x ≈ 3e-8: the small-x limit
    ],
)
def test_hold_average_equals_a_fine_numerical_average(z0, v):
    z_next, mean_f = numerical_hold(z0, v)
    h = hold_average(z0, v, DT, NOMINAL)
    assert h.z_next == pytest.approx(z_next, rel=1e-9, abs=1e-16)
    assert h.torque == pytest.approx(mean_f, rel=1e-6, abs=1e-9)
    law = make_controller("smc", ControllerConfig.for_controller("smc", friction_estimate="feedforward"))
    law.reset(z0)
    out = law.compute(0.0, 0.0, v, ReferenceSample(0.0, v, 0.0))  # e = ė = ξ = θ̈_r = 0: û is F̂ alone
    assert out.u_eq == h.torque and law.z_hat == h.z_next


def test_hold_average_at_rest_and_bounds_the_reversal_impulse():
    assert hold_average(G0, 0.0, DT, NOMINAL) == (G0, G0, NOMINAL.sigma0 * G0)
    for v in (-0.01, -0.124, -2.0, -50.0):  # any v: the σ̂₁ part of the held torque is at most σ̂₁·2ĝ/T
        h = hold_average(G0, v, DT, NOMINAL)
        assert abs(h.torque - NOMINAL.sigma0 * h.z_mean - NOMINAL.sigma2 * v) <= NOMINAL.sigma1 * 2 * G0 / DT
    instantaneous = NOMINAL.sigma1 * (-0.124 - 0.124 * G0 / G0)  # σ̂₁·dẑ/dt at t_k: the old one-sample kick
    assert instantaneous == pytest.approx(-156.8, abs=0.1)
    assert abs(hold_average(G0, -0.124, DT, NOMINAL).torque) < 0.3 * abs(instantaneous)


def test_feedforward_holds_the_average_in_the_law():
    ref = ReferenceSample(0.3, 2.0, -1.5)
    ff = make_controller("smc", ControllerConfig.for_controller("smc", friction_estimate="feedforward"))
    none = make_controller("smc", ControllerConfig.for_controller("smc", friction_estimate="none"))
    a, b = ff.compute(0.0, 0.3, 0.0, ref), none.compute(0.0, 0.3, 0.0, ref)
    assert a.u_eq - b.u_eq == pytest.approx(numerical_hold(0.0, 2.0)[1], rel=1e-6)
    for _ in range(20):  # ẑ relaxes to its steady deflection sgn(v)·ĝ(v) under a constant v_r
        ff.compute(0.0, 0.3, 0.0, ref)
    assert ff.z_hat == pytest.approx(G0, rel=1e-9)
    assert ff.compute(0.0, 0.3, 0.0, ref).u_eq - none.compute(0.0, 0.3, 0.0, ref).u_eq == pytest.approx(
        6.24 + 1.2 * 2.0, rel=1e-9
    )


def test_no_one_sample_kick_at_the_reversal_of_a_fast_sine():
    """FSMC on sin 2πt · 5 mm at 1 kHz: u_eq at the first sample after the reversal stays within the held
    friction-transient bound (σ̂₁·2ĝ/T + F̂ + the law's own linear part), not the old −150.7 N·m."""
    cfg = ControllerConfig.for_controller("fsmc", friction_estimate="feedforward")
    res = run("fsmc", Sine(5.0, 1.0), 0.3, 1000.0, cfg, start_on_reference=True)
    k = int(np.argmin(np.abs(res.t - 0.251)))
    assert res.t[k] == pytest.approx(0.251)
    bound = NOMINAL.sigma1 * 2 * G0 / DT + NOMINAL.Fs + 5.0  # 39.5 + 9.4 + a few N·m of the linear part
    assert abs(res.u_eq[k]) <= bound < 60.0
    assert math.isfinite(res.u_eq[k])

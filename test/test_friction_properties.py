"""Physical properties of the simulated LuGre axis, eqs (1)-(5): Stribeck curve, presliding, break-away."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from ballscrew_ros.physics import integrator, lugre
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.params import TRUE

pytestmark = pytest.mark.numeric

P = TRUE
Z_PRESLIDE = P.Fs / P.sigma0  # presliding range at rest (rad)


def stribeck(v: float) -> float:
    """F_ss(v) = sgn(v)(F_c + (F_s − F_c)e^{−(v/v_s)²}) + σ₂v, written out independently of lugre.py."""
    return math.copysign(P.Fc + (P.Fs - P.Fc) * math.exp(-((v / P.vs) ** 2)), v) + P.sigma2 * v


@pytest.mark.parametrize("v", [1e-4, 5e-4, 1e-3, 2e-3, 5e-3, 0.1, 3.0, -1e-4, -1e-3, -0.1, -3.0])
def test_stribeck_curve_is_the_equilibrium_of_eq_1(v):
    z_star = brentq(lambda z: float(lugre.z_dot(v, z, P)), -2 * Z_PRESLIDE, 2 * Z_PRESLIDE, xtol=1e-20)
    assert float(lugre.friction(v, z_star, P)) == pytest.approx(stribeck(v), rel=1e-10)


@pytest.mark.parametrize("u", [6.5, 8.0, 12.0, -8.0])
def test_constant_torque_settles_on_the_stribeck_curve(u):
    """A long run under constant torque above F_c ends at the constant velocity where F_ss(v) = u."""
    plant = BallScrewPlant()
    for _ in range(100):  # 100 ms ≫ J/σ₂ = 0.93 ms
        plant.step(u)
    v = plant.state.omega
    assert v == pytest.approx((u - math.copysign(P.Fc, u)) / P.sigma2, rel=1e-6)  # e^{-(v/v_s)²} ≈ 0 here
    assert stribeck(v) == pytest.approx(u, rel=1e-9)
    assert plant.friction_torque() == pytest.approx(u, rel=1e-9)
    assert plant.state.z == pytest.approx(math.copysign(P.Fc, u) / P.sigma0, rel=1e-6)


def test_half_static_torque_gives_only_presliding():
    u = 0.5 * P.Fs
    plant = BallScrewPlant()
    for _ in range(300):
        plant.step(u)
    theta_300, stats_300 = plant.state.theta, plant.stats.copy()
    for _ in range(700):
        plant.step(u)
    theta, omega, z = plant.state
    # the bristles carry the load as a spring (eq 2 at rest): z = u/σ₀, a sub-µm displacement of order u/σ₀
    assert z == pytest.approx(u / P.sigma0, rel=1e-9)
    assert u / P.sigma0 < theta < 2.0 * u / P.sigma0
    assert abs(omega) < 1e-12
    assert abs(theta - theta_300) < 1e-9 * u / P.sigma0  # no sustained sliding
    assert plant.friction_torque() == pytest.approx(u, rel=1e-9)
    # sticking must not make the stepper crawl: about one substep per 1 ms hold
    held = plant.stats - stats_300
    assert held[integrator.ACCEPTED] <= 2 * 700


def ramp_then_hold(
    level: float, rate: float = 0.1, hold_s: float = 1.0
) -> tuple[BallScrewPlant, np.ndarray, np.ndarray]:
    """Quickly to 0.6·F_s (< F_c: no sliding possible), then slowly (rate N·m/s) to level·F_s, then hold."""
    plant = BallScrewPlant()
    fast = np.linspace(0.0, 0.6 * P.Fs, 101)[1:]
    slow = np.arange(0.6 * P.Fs, level * P.Fs, rate * 1e-3)[1:]
    torques = np.concatenate([fast, slow, np.full(round(hold_s / 1e-3), level * P.Fs)])
    states = np.array([plant.step(float(u)) for u in torques])
    return plant, torques, states


def test_torque_held_below_static_friction_sticks():
    plant, _, states = ramp_then_hold(0.97, hold_s=1.0)
    hold = states[-1000:]
    assert np.max(np.abs(states[:, 1])) < 10 * P.vs  # creeps (presliding), never slides: F_ss needs v ≈ 2 rad/s
    assert abs(hold[-1, 1]) < 1e-6 * P.vs
    assert abs(hold[-1, 0] - hold[-500, 0]) < 1e-3 * Z_PRESLIDE  # came to rest
    assert hold[-1, 0] < 10.0 * Z_PRESLIDE  # presliding only (< 1.5 µm of travel)
    assert plant.friction_torque() == pytest.approx(0.97 * P.Fs, rel=1e-6)


def test_torque_held_above_static_friction_breaks_away():
    _, torques, states = ramp_then_hold(1.02, hold_s=0.1)
    k = int(np.argmax(np.abs(states[:, 1]) > 100 * P.vs))
    assert k > 0 and torques[k] > 0.95 * P.Fs  # break-away at the end of the ramp (≈ F_s when slow enough)
    assert states[-1, 1] == pytest.approx((1.02 * P.Fs - P.Fc) / P.sigma2, rel=1e-3)  # slides on F_ss
    assert states[-1, 0] > 1e4 * Z_PRESLIDE

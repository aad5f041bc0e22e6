"""The compiled laws (:mod:`ballscrew_ros.control.kernel`) equal the plain-Python oracle (test/law_oracle.py)
sample for sample and bit for bit on random states: every law, every option that changes the arithmetic (readings,
friction estimates, bound velocity, the sampling-aware layer, saturation, 1 kHz and 100 kHz, skipped samples), and
the guards: a non-finite input or torque is refused with the same message and leaves the state as it was."""

from __future__ import annotations

import math

import numpy as np
import pytest
from law_oracle import OracleLaw

from ballscrew_ros.control import CONTROLLERS, ControllerConfig, make_controller
from ballscrew_ros.control.samples import ReferenceSample

pytestmark = pytest.mark.numeric

LAWS = tuple(CONTROLLERS)
OPTIONS = [
    {},
    {"sampling_aware": True},
    {"friction_estimate": "none"},
    {"friction_estimate": "feedforward"},
    {"friction_estimate": "observer"},
    {"bound_velocity": "measured"},
    {"reading": "eta_torque"},
    {"reading": "literal"},
    {"max_torque": 3.0},  # saturates most samples
    {"dt": 1e-5, "sampling_aware": True},
    {"sampling_aware": True, "sampling_c": 0.7, "friction_estimate": "observer"},
]


def _samples(rng: np.random.Generator, n: int):
    """(t, θ, ω, reference, steps): small errors, fast and slow speeds (the Stribeck region), rests (v = 0) and
    skipped samples."""
    t = 0.0
    for k in range(n):
        scale = 10.0 ** rng.uniform(-9, -2)
        w_r = 0.0 if k % 7 == 0 else float(rng.choice([-1, 1]) * 10.0 ** rng.uniform(-5, 1))
        ref = ReferenceSample(float(rng.normal(0, 1e-2)), w_r, float(rng.normal(0, 5.0)))
        theta = ref.theta + float(rng.normal(0, scale))
        omega = w_r + float(rng.normal(0, 10 * scale)) if k % 5 else 0.0
        steps = 1 if k % 11 else int(rng.integers(2, 4))
        t += 1e-3 * steps
        yield t, theta, omega, ref, steps


@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()) or "default")
@pytest.mark.parametrize("name", LAWS)
def test_the_kernel_equals_the_oracle_on_random_states(name: str, options: dict) -> None:
    config = ControllerConfig.for_controller(name, **options)
    law, oracle = make_controller(name, config), OracleLaw(name, config)
    rng = np.random.default_rng(abs(hash((name, tuple(sorted(options.items()))))) % 2**32)
    for t, theta, omega, ref, steps in _samples(rng, 400):
        got, want = law.compute(t, theta, omega, ref, steps), oracle.compute(t, theta, omega, ref, steps)
        assert np.array(got).tobytes() == np.array(want).tobytes(), (t, got, want)
        assert law.state == (oracle.xi, oracle.e_prev, oracle.z)


@pytest.mark.parametrize("name", LAWS)
def test_refused_samples_say_why_and_leave_the_state(name: str) -> None:
    config = ControllerConfig.for_controller(name)
    law, oracle = make_controller(name, config), OracleLaw(name, config)
    ref = ReferenceSample(1e-3, 0.2, 0.0)
    law.compute(0.0, 0.9e-3, 0.19, ref)
    oracle.compute(0.0, 0.9e-3, 0.19, ref)
    before = law.state
    good = [1e-3, 1e-3, 0.2, 1e-3, 0.2, 0.0]
    for i in range(6):  # each input non-finite in turn: t, θ, ω, θ_r, θ̇_r, θ̈_r
        for bad in (math.nan, math.inf, -math.inf):
            values = list(good)
            values[i] = bad
            args = (*values[:3], ReferenceSample(*values[3:]))
            with pytest.raises(ValueError) as kernel_error:
                law.compute(*args)
            with pytest.raises(ValueError) as oracle_error:
                oracle.compute(*args)
            assert str(kernel_error.value) == str(oracle_error.value), (i, bad)
            assert law.state == before, (i, bad)
    # finite inputs whose torque overflows (θ far off the reference): refused, the state kept
    with pytest.raises(ValueError, match="torque must be finite, got") as overflow:
        law.compute(2e-3, 1e306, 0.2, ref)
    with pytest.raises(ValueError) as oracle_overflow:
        oracle.compute(2e-3, 1e306, 0.2, ref)
    assert str(overflow.value) == str(oracle_overflow.value) and law.state == before


def test_a_switch_carries_the_kernel_state_over() -> None:
    """Bumpless: the state vector the new law starts from is the old one's, to the bit."""
    from ballscrew_ros.control import switch_controller

    smc = make_controller("smc")
    for k in range(30):
        smc.compute(k * 1e-3, 1e-4 * k, 0.1, ReferenceSample(1e-4 * k + 1e-6, 0.1, 0.0))
    fsmc = switch_controller(smc, "fsmc")
    assert fsmc.X.tobytes() == smc.X.tobytes() and fsmc.X is not smc.X

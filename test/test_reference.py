"""References: analytic derivatives, units (mm of travel → rad of screw), registry and input validation."""

import math

import numpy as np
import pytest

from ballscrew_ros.loop.trajectory import REFERENCES, SCENARIOS, Sine, Step, make_reference
from ballscrew_ros.physics import MECHANICS

pytestmark = pytest.mark.numeric


def test_step_is_one_mm_of_travel_in_screw_angle():
    ref = Step(amplitude_mm=1.0, start_time=0.5)
    assert ref.sample(0.49) == (0.0, 0.0, 0.0)
    theta, omega, alpha = ref.sample(0.5)
    assert theta == pytest.approx(1.0 / 1.5923)
    assert MECHANICS.travel(theta) == pytest.approx(1e-3)
    assert omega == alpha == 0.0


@pytest.mark.parametrize(
    "ref", [Sine(5.0, 1 / (2 * math.pi)), Sine(1.0, 1.0, phase=0.3), SCENARIOS["sine_0.01mm"]]
)
def test_sine_derivatives_match_finite_differences(ref):
    t = np.linspace(0.1, 3.0, 41)
    h = 1e-6
    for ti in t:
        _, om, al = ref.sample(ti)
        th_p, om_p, _ = ref.sample(ti + h)
        th_m, om_m, _ = ref.sample(ti - h)
        assert om == pytest.approx((th_p - th_m) / (2 * h), rel=1e-6, abs=1e-9)
        assert al == pytest.approx((om_p - om_m) / (2 * h), rel=1e-5, abs=1e-7)


def test_chapter_scenarios_amplitudes():
    assert SCENARIOS["sine_5mm"].sample(math.pi / 2).theta == pytest.approx(5e-3 / MECHANICS.l_p)
    assert SCENARIOS["sine_1mm_1hz"].sample(0.25).theta == pytest.approx(1e-3 / MECHANICS.l_p)


def test_registry_builds_by_name_and_rejects_bad_input():
    assert set(REFERENCES) >= {"step", "sine"}
    assert make_reference("sine", amplitude_mm=2.0, frequency_hz=3.0) == Sine(2.0, 3.0)
    with pytest.raises(ValueError, match="unknown reference type"):
        make_reference("ramp")
    with pytest.raises(ValueError, match="takes"):
        make_reference("step", frequency_hz=1.0)
    with pytest.raises(ValueError, match="frequency_hz"):
        Sine(1.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        Step(float("nan"))

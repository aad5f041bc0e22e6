"""The compiled offline loop (:mod:`ballscrew_ros.loop.compiled`) equals the Python loop it replaces, array for
array and bit for bit: every law on the chapter's scenarios at 1 kHz and 100 kHz, encoder quantization, the
two-mass axis with backlash fed back from the motor and from the table, a divergence stopped with the same message;
and the references' sample arrays equal their samples."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ballscrew_ros.control import CONTROLLERS, make_controller
from ballscrew_ros.control.config import ControllerConfig
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS, Sine, Step
from ballscrew_ros.physics.backlash import make_plant
from ballscrew_ros.physics.encoder import resolution
from ballscrew_ros.physics.params import BacklashParams

pytestmark = pytest.mark.numeric

LAWS = tuple(CONTROLLERS)
BACKLASH = BacklashParams(backlash=5e-6, asymmetry=0.2)


def _both(name: str, reference, duration: float, rate_hz: float = 1000.0, **kwargs):
    """(compiled, Python) runs of law ``name``, each with its own plant and law; and their plants and laws."""
    runs = []
    for compiled in (True, False):
        law = make_controller(name, ControllerConfig.for_controller(name, dt=1.0 / rate_hz))
        plant = make_plant(coupling=kwargs.get("coupling"))
        extra = {k: v for k, v in kwargs.items() if k != "coupling"}
        result = sim.simulate(law, reference, duration, rate_hz, plant=plant, compiled=compiled, **extra)
        runs.append((result, plant, law))
    return runs


def _assert_identical(a, b) -> None:
    (ra, pa, la), (rb, pb, lb) = a, b
    for f in dataclasses.fields(ra):
        x, y = getattr(ra, f.name), getattr(rb, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
            assert x.tobytes() == y.tobytes(), f.name  # bit for bit (-0.0, NaN payloads)
        else:
            assert x == y, f.name
    assert pa.save().tobytes() == pb.save().tobytes()  # the plants end in the same state, to the integrator's h
    np.testing.assert_array_equal(pa.stats, pb.stats)
    assert la.X.tobytes() == lb.X.tobytes()  # and the laws with the same ξ, e_{k−1}, ẑ


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_every_law_on_every_scenario_at_1khz(name: str, scenario: str) -> None:
    reference = SCENARIOS[scenario]
    _assert_identical(*_both(name, reference, 2.0, start_on_reference=reference.kind == "sine"))


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("scenario", ["step_1mm", "sine_1mm_1hz"])
def test_near_continuous_runs_at_100khz(name: str, scenario: str) -> None:
    reference = SCENARIOS[scenario]
    _assert_identical(*_both(name, reference, 0.2, 100_000.0, start_on_reference=reference.kind == "sine"))


@pytest.mark.parametrize("name", LAWS)
def test_encoder_quantization(name: str) -> None:
    q = resolution(4096)
    _assert_identical(*_both(name, Sine(amplitude_mm=1.0, frequency_hz=1.0), 1.5, encoder_resolution=q))


@pytest.mark.parametrize("feedback", ["motor", "table"])
@pytest.mark.parametrize("name", LAWS)
def test_the_two_mass_axis_with_backlash(name: str, feedback: str) -> None:
    a, b = _both(name, Sine(amplitude_mm=1.0, frequency_hz=1.0), 1.5, coupling=BACKLASH, feedback=feedback,
                 start_on_reference=True, encoder_resolution=resolution(4096))  # fmt: skip
    assert a[0].v_table.size == a[0].t.size and a[1].stats[-1] > 0  # a two-mass run that met the gap's edges
    _assert_identical(a, b)


def test_a_divergence_stops_both_at_the_same_sample_with_the_same_message() -> None:
    messages = []
    for compiled in (True, False):
        law = make_controller("smc")
        with pytest.raises(sim.SimulationDiverged) as info:
            sim.simulate(law, Step(amplitude_mm=1.0), 1.0, divergence_limit=1e-4, compiled=compiled)
        messages.append(str(info.value))
    assert messages[0] == messages[1] and "diverged at t=0 s" in messages[0], messages


def test_a_law_of_its_own_runs_the_python_loop() -> None:
    """A Controller subclass with its own ``compute`` is not a kernel law: simulate runs it sample by sample."""
    from ballscrew_ros.control.smc import SMC

    class Halved(SMC):
        def compute(self, t, theta, omega, ref, steps=1):
            out = super().compute(t, theta, omega, ref, steps)
            return out._replace(torque=0.5 * out.torque)

    config = ControllerConfig.for_controller("smc")
    halved = sim.simulate(Halved(config), Step(amplitude_mm=1.0), 0.2)
    plain = sim.simulate(make_controller("smc", config), Step(amplitude_mm=1.0), 0.2)
    assert halved.torque[0] == 0.5 * plain.torque[0]


@pytest.mark.parametrize(
    "reference",
    [
        SCENARIOS["step_1mm"],
        Step(amplitude_mm=-2.0, start_time=0.0105),
        Sine(amplitude_mm=5.0, frequency_hz=3.0, phase=0.3, start_time=0.02),
        *(r for r in SCENARIOS.values() if r.kind == "sine"),
    ],
    ids=lambda r: repr(r),
)
def test_sample_arrays_equal_the_samples(reference) -> None:
    t = 0.0 + np.arange(50_000, dtype=np.float64) * 1e-5
    got = reference.samples(t)
    want = np.array([reference.sample(ti) for ti in t.tolist()]).T
    assert got.shape == (3, t.size) and got.tobytes() == np.ascontiguousarray(want).tobytes()

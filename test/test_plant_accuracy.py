"""BallScrewPlant against a scipy ground truth: open-loop replays of recorded 1 kHz torque sequences.

The fixtures ``test/data/replay_*.npz`` are made by ``test/data/make_replays.py`` (LSODA, rtol 1e-10,
atol 1e-13); two segments are recomputed live here (one with an independent method) so they are checked,
not trusted.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.physics import integrator
from ballscrew_ros.physics.axis import BallScrewPlant, PlantState
from ballscrew_ros.physics.ground_truth import replay
from ballscrew_ros.physics.params import MECHANICS, TRUE

pytestmark = pytest.mark.numeric

DATA = Path(__file__).parent / "data"
FIXTURES = sorted(DATA.glob("replay_*.npz"))
NM = 1e-9
EXPECTED = {"step_1mm", "sine_0.01mm", "sine_5mm", "sine_1mm_1hz", "stick_slip", "stick_slip_harsh"}


def load(name: str) -> dict[str, np.ndarray]:
    with np.load(DATA / f"replay_{name}.npz") as d:
        return {k: d[k] for k in d.files}


def travel_error(states: np.ndarray, truth: np.ndarray) -> float:
    """Worst |Δx| of table travel (m) between two state histories."""
    return float(np.max(np.abs(states[:, 0] - truth[:, 0])) * MECHANICS.l_p)


def test_all_fixtures_present_and_made_with_true_friction():
    assert {p.stem.removeprefix("replay_") for p in FIXTURES} == EXPECTED
    for path in FIXTURES:
        d = load(path.stem.removeprefix("replay_"))
        assert np.array_equal(d["friction"], list(TRUE.as_dict().values()))
        assert float(d["dt"]) == 1e-3
        assert d["states"].shape == (len(d["torques"]) + 1, 3)
        assert 300 <= len(d["torques"]) <= 1000
        assert np.array_equal(d["states"][0], d["y0"])


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_replay_within_1nm_of_ground_truth(name):
    d = load(name)
    plant = BallScrewPlant(state=tuple(d["y0"]))
    states = np.array([d["y0"], *(plant.step(float(u), 1e-3) for u in d["torques"])])
    err = travel_error(states, d["states"])
    assert err <= 1.0 * NM, f"{name}: travel off the ground truth by {err / NM:.3f} nm"
    # the replay must actually exercise the physics: it moves (> 5 µm) and reverses or sticks
    assert np.ptp(d["states"][:, 0]) * MECHANICS.l_p > 5e-6
    assert plant.t == pytest.approx(len(d["torques"]) * 1e-3)


def test_compiled_replay_matches_plant_step():
    d = load("stick_slip_harsh")
    p = integrator.pack_params(TRUE, MECHANICS)
    out, stats = integrator.replay(
        d["torques"],
        1e-3,
        d["y0"],
        p,
        integrator.DEFAULT_TOL,
        integrator.DEFAULT_V_WEIGHT,
        integrator.H_JUMP_FACTOR,
    )
    plant = BallScrewPlant(state=tuple(d["y0"]))
    states = np.array([d["y0"], *(plant.step(float(u)) for u in d["torques"])])
    np.testing.assert_array_equal(out, states)
    np.testing.assert_array_equal(stats, plant.stats)
    assert stats[integrator.EVENTS] > 10  # the harsh profile reverses many times: v = 0 events are exercised


def test_fixture_segment_recomputed_live_with_independent_radau():
    d = load("stick_slip_harsh")
    n = 10  # 10 ms of ramp + ±8 N·m chatter from rest, ~0.6 s of Radau
    truth = replay(d["torques"][:n], 1e-3, tuple(d["y0"]), method="Radau", rtol=1e-10, atol=1e-13)
    assert travel_error(truth, d["states"][: n + 1]) <= 0.01 * NM


def test_fixture_segment_recomputed_live_mid_run():
    d = load("sine_0.01mm")
    speed = np.abs(d["states"][:-20, 1])
    k = int(np.argmin(speed[50:])) + 50  # a window starting near a velocity reversal
    truth = replay(d["torques"][k : k + 20], 1e-3, tuple(d["states"][k]), method="LSODA", rtol=1e-10, atol=1e-13)
    assert travel_error(truth, d["states"][k : k + 21]) <= 0.01 * NM


def test_substeps_are_consistent_with_one_hold():
    a, b = BallScrewPlant(), BallScrewPlant()
    for u in (3.0, 11.0, -11.0, 0.0):
        a.step(u, 1e-3)
        for _ in range(10):
            b.step(u, 1e-4)
    assert abs(a.x - b.x) <= 1.0 * NM
    assert b.t == pytest.approx(a.t)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "abc", None])
def test_bad_torque_is_rejected_before_the_physics(bad):
    plant = BallScrewPlant()
    plant.step(12.0)
    before, t, stats = plant.state, plant.t, plant.stats.copy()
    with pytest.raises(ValueError, match=r"torque|real"):
        plant.step(bad)
    assert plant.state == before and plant.t == t
    np.testing.assert_array_equal(plant.stats, stats)


@pytest.mark.parametrize("dt", [0.0, -1e-3, math.nan, math.inf])
def test_bad_dt_is_rejected(dt):
    plant = BallScrewPlant()
    with pytest.raises(ValueError, match="dt"):
        plant.step(1.0, dt)
    assert plant.state == PlantState(0.0, 0.0, 0.0)


def test_reset_and_options_validated():
    plant = BallScrewPlant(state=(1.0, 2.0, 3e-5))
    assert plant.x == pytest.approx(MECHANICS.l_p * 1.0)
    plant.step(5.0)
    assert plant.accepted_steps > 0
    plant.reset((0.5, 0.0, 0.0), t=2.0)
    assert plant.state == PlantState(0.5, 0.0, 0.0) and plant.t == 2.0 and plant.accepted_steps == 0
    with pytest.raises(ValueError, match="state"):
        plant.reset((0.0, math.nan, 0.0))
    with pytest.raises(ValueError, match="tol"):
        BallScrewPlant(tol=0.0)

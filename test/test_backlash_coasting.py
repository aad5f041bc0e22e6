"""Two-mass accuracy while the table coasts (§2.1 backlash, ``physics/twomass_stage.py: TABLE_SPEED_TIME``).

A 1 s torque profile that crosses the gap, then 1 s of zero torque: the screw sticks and the free table keeps the
speed its last impact left (c_t = 0), so a table-speed error turns into travel error for the whole second. Checked
against scipy's LSODA at rtol 1e-13 (``ground_truth.replay_two_mass``, restarted at the same contact events) for
the default, critically damped contact and the nearly elastic c_a = 6e3 N·s/m.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew_ros.physics import twomass
from ballscrew_ros.physics.backlash import TwoMassPlant
from ballscrew_ros.physics.ground_truth import replay_two_mass
from ballscrew_ros.physics.params import MECHANICS, BacklashParams

pytestmark = [pytest.mark.numeric, pytest.mark.slow]  # the long runs: ./scripts/test -m slow

NM = 1e-9
L_P = MECHANICS.l_p


def profile_then_coast(seed: int = 1) -> np.ndarray:
    """1 s of 11·sin(2π·1 Hz·t) N·m (beyond break-away: the screw reverses, the table crosses the gap) plus
    ±1 N·m chatter at 1 kHz, then 1 s of zero torque (N·m, one value per 1 ms hold)."""
    t = np.arange(1000) * 1e-3
    u = 11.0 * np.sin(2.0 * math.pi * t) + np.random.default_rng(seed).uniform(-1.0, 1.0, t.size)
    return np.concatenate([u, np.zeros(1000)])


@pytest.mark.parametrize("damping", [BacklashParams().damping, 6e3], ids=["plastic", "elastic"])
def test_coasting_table_stays_within_1nm_of_lsoda(damping):
    coupling = BacklashParams(backlash=5e-6, asymmetry=0.2, damping=damping)
    bp, bm = coupling.edges
    d0 = 0.5 * (bp - bm)  # at rest, centred in the gap
    torques = profile_then_coast()
    plant = TwoMassPlant(coupling, state=(0.0, 0.0, 0.0, -d0, 0.0))
    rows = [(plant.state.theta, *plant.table)]
    for u in torques:
        plant.step(float(u))
        rows.append((plant.state.theta, *plant.table))
    got = np.array(rows)
    truth, times = replay_two_mass(torques, coupling, y0=(0.0, 0.0, 0.0, d0, 0.0), rtol=1e-13)
    assert times.size >= 200 and plant.stats[twomass.CONTACTS] == times.size  # the same contact events
    assert (times > 1.0).any()  # impacts while coasting
    x_truth = L_P * truth[:, 0] - truth[:, 3]
    assert np.max(np.abs(got[:, 1] - x_truth)) <= 1.0 * NM  # the table, over 1 s of profile + 1 s coasting
    assert np.max(np.abs(L_P * (got[:, 0] - truth[:, 0]))) <= 1.0 * NM  # the screw
    assert abs(got[-1, 2] - truth[-1, 4]) <= 0.5 * NM  # the coasting table's speed (m/s): ≤ 0.5 nm/s

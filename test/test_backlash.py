"""The two-mass axis with backlash (physics/backlash.py, §2.1) and the offline loop's feedback choice.

Open-loop checks against physics (a slow reversal loses exactly the deadband) and against scipy's LSODA / Radau
with the same contact events; the default plant and loop against a golden recorded with the code before the
option existed (``test/data/plant_default_golden.npz``: 0.25 s closed-loop runs and 200-sample replays).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.loop.sim import run
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.physics import integrator, twomass
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.backlash import TwoMassPlant, make_plant, pack_coupling, table_state
from ballscrew_ros.physics.ground_truth import replay_two_mass
from ballscrew_ros.physics.params import MECHANICS, TRUE, BacklashParams

pytestmark = pytest.mark.numeric

DATA = Path(__file__).parent / "data"
GOLDEN = DATA / "plant_default_golden.npz"
NM = 1e-9
L_P = MECHANICS.l_p


def golden() -> dict[str, np.ndarray]:
    with np.load(GOLDEN) as d:
        return {k: d[k] for k in d.files}


def chatter_torques(n: int, seed: int = 1) -> np.ndarray:
    """±11 N·m at 20 Hz (beyond break-away: the screw reverses, crosses the gap) plus ±3 N·m 1 kHz chatter."""
    t = np.arange(n) * 1e-3
    return 11.0 * np.sin(2.0 * math.pi * 20.0 * t) + np.random.default_rng(seed).uniform(-3.0, 3.0, n)


def compiled_replay(torques: np.ndarray, coupling: BacklashParams, y0: tuple, log_rows: int = 0):
    p = integrator.pack_params(TRUE, MECHANICS)
    p[6] = MECHANICS.J_rot
    log = np.full((log_rows, 3), np.nan)
    out, stats = twomass.replay(
        torques,
        1e-3,
        np.asarray(y0, dtype=float),
        p,
        pack_coupling(coupling, MECHANICS),
        integrator.DEFAULT_TOL,
        integrator.DEFAULT_V_WEIGHT,
        integrator.H_JUMP_FACTOR,
        log,
    )
    return out, stats, log


# ----------------------------------------------------------------------------------------- default: unchanged
@pytest.mark.parametrize("name", ["stick_slip_harsh", "sine_1mm_1hz"])
def test_default_and_rigid_plants_replay_todays_plant_bit_for_bit(name):
    want = golden()[f"replay/{name}"]
    with np.load(DATA / f"replay_{name}.npz") as d:
        torques, y0 = d["torques"][: len(want) - 1], tuple(d["y0"])
    for plant in (make_plant(state=y0), make_plant(coupling=BacklashParams(stiffness=math.inf), state=y0)):
        assert type(plant) is BallScrewPlant
        got = np.array([y0, *(tuple(plant.step(float(u))) for u in torques)])
        np.testing.assert_array_equal(got, want)
        assert table_state(plant) == (L_P * plant.state.theta, L_P * plant.state.omega)


def test_rigid_coupling_takes_the_guides_viscous_friction_into_sigma2():
    plant = make_plant(coupling=BacklashParams(stiffness=math.inf, table_viscous=100.0))
    assert plant.friction.sigma2 == pytest.approx(TRUE.sigma2 + 100.0 * L_P**2)
    with pytest.raises(ValueError, match="finite stiffness"):
        BacklashParams(backlash=1e-6, stiffness=math.inf)


# ----------------------------------------------------------------------------------------------- physics
def test_slow_reversal_loses_exactly_the_deadband_at_the_table():
    """Forward at constant speed, then backward: the screw travels backlash + the guides' elastic share further
    than the table, and each steady contact sits on its (asymmetric) edge."""
    coupling = BacklashParams(backlash=5e-6, asymmetry=0.3, table_viscous=500.0)
    plant = TwoMassPlant(coupling)
    hold = TRUE.Fc + TRUE.sigma2 * 0.05  # the Stribeck torque of 0.05 rad/s (80 µm/s)

    def move(sign: float) -> tuple[float, float, float]:
        for k in range(400):
            plant.step(sign * (10.0 if k < 3 else hold))  # break away, then hold
        return plant.state.theta, plant.x, plant.table.v

    theta_f, x_f, v_f = move(+1.0)
    assert plant.contact == 1
    theta_b, x_b, v_b = move(-1.0)
    assert plant.contact == -1
    bm = coupling.edges[1]
    elastic = coupling.table_viscous * (v_f - v_b) / coupling.stiffness  # F_c = c_t·ẋ_t on each side
    lost = L_P * (theta_f - theta_b) - (x_f - x_b)
    assert abs(lost - (coupling.backlash + elastic)) <= 1e-14  # 0.01 pm: the integrator's tolerance
    assert plant.delta == pytest.approx(-bm - coupling.table_viscous * abs(v_b) / coupling.stiffness, abs=1e-14)
    assert abs(x_f - x_b) > 20e-6  # the table did move both ways
    assert plant.stats[twomass.CONTACTS] >= 2


def test_contact_events_land_on_the_gap_edges_where_lsoda_finds_them():
    coupling = BacklashParams(backlash=5e-6, asymmetry=0.2)
    torques = chatter_torques(100)
    bp, bm = coupling.edges
    y0 = (0.0, 0.0, 0.0, 0.5 * (bp - bm), 0.0)
    _, stats, log = compiled_replay(torques, coupling, y0, log_rows=200)
    n = int(stats[twomass.CONTACTS])
    assert 10 <= n <= 200
    edges = log[:n, 2]
    assert set(np.unique(edges)) == {bp, -bm}
    d_eps = 1e-4 * integrator.DEFAULT_TOL * L_P  # the event dead band, 1.6e-18 m
    assert np.max(np.abs(log[:n, 1] - edges)) <= 2.0 * d_eps
    _, times = replay_two_mass(torques, coupling, y0=y0)
    assert times.size == n
    np.testing.assert_allclose(log[:n, 0], times, rtol=0.0, atol=1e-9)


def test_replays_crossing_the_deadband_stay_within_1nm_of_lsoda_and_radau():
    coupling = BacklashParams(backlash=5e-6, asymmetry=0.2, table_viscous=200.0)
    torques = chatter_torques(150, seed=2)
    y0 = (0.0, 0.0, 0.0, 0.0, 0.0)
    plant = TwoMassPlant(coupling, state=(0.0, 0.0, 0.0, 0.0, 0.0))
    rows = [(plant.state.theta, *plant.table)]
    for u in torques:
        plant.step(float(u))
        rows.append((plant.state.theta, *plant.table))
    got = np.array(rows)
    truth, times = replay_two_mass(torques, coupling, y0=y0)
    assert times.size >= 20 and plant.stats[twomass.CONTACTS] == times.size  # many crossings, the same events
    x_truth = L_P * truth[:, 0] - truth[:, 3]
    assert np.max(np.abs(got[:, 1] - x_truth)) <= 1.0 * NM
    assert np.max(np.abs(L_P * (got[:, 0] - truth[:, 0]))) <= 1.0 * NM
    assert np.ptp(got[:, 1]) > 50e-6
    # an independent method on a stretch with crossings
    radau, r_times = replay_two_mass(torques[:25], coupling, y0=y0, method="Radau")
    assert r_times.size >= 3
    assert np.max(np.abs(got[:26, 1] - (L_P * radau[:, 0] - radau[:, 3]))) <= 1.0 * NM


def test_plant_step_matches_the_compiled_replay_and_rejects_bad_input():
    coupling = BacklashParams(backlash=2e-6)
    torques = chatter_torques(40, seed=3)
    out, stats, _ = compiled_replay(torques, coupling, (0.0, 0.0, 0.0, 0.0, 0.0))
    plant = TwoMassPlant(coupling, state=(0.0, 0.0, 0.0, 0.0, 0.0))
    for u in torques:
        plant.step(float(u))
    assert (plant.state.theta, plant.state.omega, plant.state.z, plant.delta) == tuple(out[-1, :4])
    np.testing.assert_array_equal(plant.stats, stats)
    assert plant.t == pytest.approx(0.04)
    with pytest.raises(ValueError, match="finite"):
        plant.step(math.nan)
    with pytest.raises(ValueError, match="3 or 5"):
        plant.reset((0.0, 0.0))
    with pytest.raises(ValueError, match="asymmetry"):
        BacklashParams(backlash=1e-6, asymmetry=1.0)


# ------------------------------------------------------------------------------------- the loop's feedback
@pytest.mark.parametrize("law", ["smc", "fsmc"])
@pytest.mark.parametrize("name", ["step_1mm", "sine_5mm", "sine_1mm_1hz"])
def test_default_offline_loop_is_todays_bit_for_bit(name, law):
    want = golden()
    kwargs = {"start_on_reference": name != "step_1mm"}
    for extra in ({}, {"feedback": "motor", "coupling": None}):
        res = run(law, SCENARIOS[name], 0.25, 1000.0, **kwargs, **extra)
        for key in ("theta", "omega", "x", "torque", "z", "error"):
            np.testing.assert_array_equal(getattr(res, key), want[f"sim/{name}/{law}/{key}"], err_msg=key)
        assert res.feedback == "motor" and res.coupling is None and res.v_table.size == 0


def test_semi_closed_loop_table_lags_by_the_edge_full_closed_loop_tracks_with_the_table():
    """5 sin t mm at 10 kHz: fed back from the screw, the table trails it by b₊ going forward and leads by b₋ going
    back; fed back from the linear scale, the table is on the reference and the screw takes the gap."""
    coupling = BacklashParams(backlash=5e-6, asymmetry=0.2, table_viscous=500.0)
    bp, bm = coupling.edges
    forward, backward = {}, {}
    for feedback in ("motor", "table"):
        res = run("fsmc", SCENARIOS["sine_5mm"], 2.5, 10_000.0, start_on_reference=True, coupling=coupling,
                  feedback=feedback)  # fmt: skip
        fwd, bwd = (res.t > 0.3) & (res.t < 1.2), (res.t > 1.9) & (res.t < 2.4)  # ẋ_r > 0, then < 0
        forward[feedback], backward[feedback] = res.table_error[fwd].mean(), res.table_error[bwd].mean()
        measured = res.x / L_P if feedback == "table" else res.theta
        np.testing.assert_array_equal(res.theta_measured, measured)
        assert res.feedback == feedback and res.coupling == coupling.as_dict()
        assert res.v_table.size == res.t.size
    assert forward["motor"] == pytest.approx(-bp, abs=0.3e-6)
    assert backward["motor"] == pytest.approx(bm, abs=0.3e-6)
    assert abs(forward["table"]) < 0.1e-6 and abs(backward["table"]) < 0.1e-6


def test_loop_rejects_a_bad_feedback_and_a_plant_with_a_coupling():
    with pytest.raises(ValueError, match="feedback must be one of motor, table"):
        run("smc", SCENARIOS["step_1mm"], 0.01, feedback="scale")
    with pytest.raises(ValueError, match="not both"):
        run("smc", SCENARIOS["step_1mm"], 0.01, plant=BallScrewPlant(), coupling=BacklashParams())

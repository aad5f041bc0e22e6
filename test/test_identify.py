"""identify (analysis/identify.py, cli/identify.py) on the friction experiment of a made-up axis A (not a preset;
encoder 1 nm of travel). The parts are run offline (studies/friction_offline.py: the plans of
studies/friction_experiment.py, the plant node's alignment and run description), not through ROS: targets F_C,
F_S within 2 %, σ₂ and J within 5 %, v_s and σ₀ within 10 %, σ₁ within 30 %, ≥ 6 of the 7 95 % intervals holding
the true value; a presliding-free data set leaves σ₁ not determined; ``-o`` writes a loadable axis file and
``--json`` parses."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ballscrew_ros.analysis import identify as idf
from ballscrew_ros.cli import identify as cli
from ballscrew_ros.physics.axis_file import AxisDescription, Encoder, load_axis
from ballscrew_ros.physics.params import FrictionParams, MechanicalParams
from ballscrew_ros.studies import friction_offline

pytestmark = pytest.mark.slow  # the long runs: ./scripts/test -m slow

L_P = 8.0e-4
AXIS_A = AxisDescription(
    MechanicalParams(J_rot=3.0e-4, m=40.0, l_p=L_P),
    FrictionParams(sigma0=5.0e4, sigma1=1.5 * math.sqrt(5.0e4), sigma2=0.6, Fc=4.0, Fs=5.5, vs=0.002),
    encoder=Encoder(2.0 * math.pi * L_P / 1e-9),  # 1 nm of travel a count
)
TOLERANCE = {"Fc": 0.02, "Fs": 0.02, "sigma2": 0.05, "J": 0.05, "vs": 0.10, "sigma0": 0.10, "sigma1": 0.30}


@pytest.fixture(scope="module")
def parts() -> dict:
    return {s.description["experiment"]["part"]: s for s in friction_offline.run_experiment(AXIS_A)}


@pytest.fixture(scope="module")
def result(parts: dict) -> idf.Identification:
    return idf.identify(parts)


def test_every_estimate_is_within_its_target_and_the_intervals_hold_the_truth(result: idf.Identification) -> None:
    est = result.estimates
    assert set(est) == set(TOLERANCE)
    for name, tol in TOLERANCE.items():
        e = est[name]
        assert e.determined, (name, e.note)
        assert abs(e.error) <= tol, (name, e.value, e.true)
    # target: >= 6 of 7 (σ₁, -0.37 %, lies ~3 stderr out: presliding read through a 1 nm encoder)
    assert sum(bool(e.covers_true) for e in est.values()) >= 6, {
        k: (e.low, e.true, e.high) for k, e in est.items()
    }
    assert est["J"].step == "sliding samples (IV)" and est["J"].covers_true


def test_under_a_torque_disturbance_every_estimate_is_within_twice_its_target() -> None:
    """A white torque disturbance of 1 % of F_C in the plant (not in the recorded effort): its RMS read back from
    the sliding samples' residuals; σ₀, σ₁, F_S, v_s then by the prediction error of the presliding speed (the
    simulation error took the dither for a 15 % lower F_S); every estimate determined, within twice its target,
    and at least 6 of the 7 intervals holding the truth (measured: 7, on six seeds)."""
    rms = 0.01 * AXIS_A.friction.Fc
    noisy = {s.description["experiment"]["part"]: s
             for s in friction_offline.run_experiment(AXIS_A, disturbance=rms, seed=3)}  # fmt: skip
    res = idf.identify(noisy)
    est = res.estimates
    for name, tol in TOLERANCE.items():
        assert est[name].determined and abs(est[name].error) <= 2 * tol, (name, est[name])
    covered = {k: (e.low, e.true, e.high) for k, e in est.items()}
    assert sum(bool(e.covers_true) for e in est.values()) >= 6, covered
    assert res.residuals["sliding samples"]["unexplained_torque_rms_N_m"] == pytest.approx(rms, rel=0.05)
    assert {est[n].step for n in ("sigma0", "sigma1", "Fs", "vs")} == {"prediction error"}
    assert any("torque disturbance" in n for n in res.notes)


def test_the_one_step_inverse_recovers_the_disturbance_draws(parts: dict) -> None:
    """physics/inverse.py on the true axis: the disturbance each period needs is the plant's own draw."""
    import numpy as np

    from ballscrew_ros.physics import integrator, inverse

    rms = 0.01 * AXIS_A.friction.Fc
    part = friction_offline.friction_parts(AXIS_A, ("presliding",))[0]
    series = friction_offline.run_part(AXIS_A, part, disturbance=rms, seed=11)
    packed = integrator.pack_params(AXIS_A.friction, AXIS_A.mechanics)
    w, _, gain, found, ok = inverse.disturbances(series.velocity, idf._held(series)[:-1], 1e-3, packed)
    draws = rms * np.random.default_rng(11).standard_normal(len(series))[: w.size]
    assert ok and found.all() and (gain > 0).all()
    assert np.max(np.abs(w - draws)) < 1e-9 * rms


def test_the_simulation_residuals_reach_the_encoders_floor(result: idf.Identification) -> None:
    floor = AXIS_A.encoder.resolution / math.sqrt(12.0)  # rad: uniform quantization of 1 nm
    assert result.residuals["simulation presliding"]["rms_rad"] < 1.5 * floor
    assert result.residuals["simulation breakaway"]["rms_rad"] < 2.0 * floor


def test_a_presliding_free_data_set_leaves_the_damping_undetermined(parts: dict) -> None:
    res = idf.identify({k: parts[k] for k in ("plateaus", "breakaway")})
    assert not res.estimates["sigma1"].determined
    assert "presliding" in res.estimates["sigma1"].note
    for name in ("J", "Fc", "sigma2"):  # what the plateaus show stays determined
        assert res.estimates[name].determined and abs(res.estimates[name].error) < TOLERANCE[name]


def test_plateaus_alone_determine_neither_the_stribeck_curve_nor_the_bristles(parts: dict) -> None:
    res = idf.identify({"plateaus": parts["plateaus"]})
    for name in ("Fs", "vs", "sigma0", "sigma1"):
        assert not res.estimates[name].determined, name
        assert res.estimates[name].note


def test_a_flat_direction_is_reported_not_a_confident_number() -> None:
    import numpy as np

    x = np.linspace(0.0, 1.0, 50)

    def residual(p: np.ndarray) -> np.ndarray:  # only the product a·b is seen
        return p[0] * p[1] * x - 2.0 * x

    fit = idf.least_squares_fit(residual, ("a", "b"), {"a": 1.0, "b": 1.0}, "test")
    assert not fit.estimates["a"].determined and not fit.estimates["b"].determined
    assert "trades off" in fit.estimates["a"].note


def test_cli_writes_a_loadable_axis_file_and_json(parts: dict, tmp_path: Path, capsys) -> None:
    bags = [str(friction_offline.write_bag(s, tmp_path / name)) for name, s in parts.items()]
    out = tmp_path / "identified.yaml"
    assert cli.main([*bags, "-o", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert set(info["estimates"]) == set(TOLERANCE)
    assert info["estimates"]["Fc"]["true"] == pytest.approx(4.0)
    axis = load_axis(out)
    assert axis.mechanics.m == 40.0 and axis.mechanics.l_p == L_P
    assert axis.mechanics.J == pytest.approx(AXIS_A.mechanics.J, rel=0.05)
    assert axis.friction.Fc == pytest.approx(4.0, rel=0.02)
    assert axis.encoder == AXIS_A.encoder
    assert cli.main(bags) == 0
    text = capsys.readouterr().out
    assert "95 % interval" in text and "sigma1" in text


def test_cli_refuses_a_bag_without_a_part_in_one_line(parts: dict, tmp_path: Path, capsys) -> None:
    import dataclasses

    bare = dataclasses.replace(parts["plateaus"], description={})
    bag = str(friction_offline.write_bag(bare, tmp_path / "bare"))
    assert cli.main([bag]) == 2
    err = capsys.readouterr().err.strip()
    assert "--part NAME=BAG" in err and len(err.splitlines()) == 1


def test_the_ros_experiment_of_axis_a_identifies_it_within_the_targets(tmp_path: Path, capsys) -> None:
    """The issue's own path: `experiment friction --mode lockstep --axis A.yaml` records the three parts through
    the ROS graph, `identify -o` on those bags: every estimate determined and within its target, and at least 6 of
    the 7 95 % intervals holding the true value (σ₁'s misses the small bias of presliding read through a 1 nm
    encoder). Then a held-out run
    on A, a sine not used for identification (sampling-aware FSMC, 1 mm at 1 Hz), replayed in closed loop on
    the identified axis: the simulated tracking error within 10 % (RMS) of the recorded one. (With the §6
    gains the 1 kHz laws switch like relays and the error decorrelates from any model not bit-exact: 68 % for
    FSMC, 95 % for SMC on this axis, 0.2 % sampling-aware.)"""
    import subprocess
    import sys

    from ballscrew_ros.physics.axis_file import dump_axis

    dump_axis(AXIS_A, tmp_path / "a.yaml")
    out = tmp_path / "experiment"
    argv = [sys.executable, "-m", "ballscrew_ros", "experiment", "friction", "--out", str(out), "--mode",
            "lockstep", "--axis", str(tmp_path / "a.yaml")]  # fmt: skip
    run = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    identified = tmp_path / "identified.yaml"
    bags = [str(out / part) for part in ("plateaus", "breakaway", "presliding")]
    assert cli.main([*bags, "-o", str(identified), "--json"]) == 0
    est = json.loads(capsys.readouterr().out)["estimates"]
    errors = {name: abs(est[name]["value"] / est[name]["true"] - 1.0) for name in TOLERANCE}
    assert all(errors[name] <= tol and est[name]["determined"] for name, tol in TOLERANCE.items()), errors
    assert sum(bool(e["covers_true"]) for e in est.values()) >= 6, est

    from ballscrew_ros.cli import replay

    held_out = tmp_path / "held_out"
    argv = [sys.executable, "-m", "ballscrew_ros", "bringup", "--mode", "lockstep", "--axis",
            str(tmp_path / "a.yaml"), "--controller", "fsmc", "--reference", "sine", "--amplitude-mm", "1",
            "--frequency-hz", "1", "--duration", "2", "--record", str(held_out), "--quiet",
            "-p", "controller:sampling_aware=true"]  # fmt: skip
    run = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert replay.main([str(held_out), "--axis", str(identified), "--closed-loop", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["residual_ratio"] <= 0.10, figures


def test_the_ros_experiment_under_a_torque_disturbance_is_within_twice_the_targets(tmp_path: Path, capsys) -> None:
    """`experiment friction --mode lockstep --torque-noise 0.04` (1 % of F_C, in the plant node) and `identify`
    on its bags: every estimate determined and within twice its target, at least 6 of 7 intervals holding the
    truth, and the disturbance's RMS read back."""
    import subprocess
    import sys

    from ballscrew_ros.physics.axis_file import dump_axis

    rms = 0.01 * AXIS_A.friction.Fc
    dump_axis(AXIS_A, tmp_path / "a.yaml")
    out = tmp_path / "experiment"
    argv = [sys.executable, "-m", "ballscrew_ros", "experiment", "friction", "--out", str(out), "--mode",
            "lockstep", "--axis", str(tmp_path / "a.yaml"), "--torque-noise", repr(rms)]  # fmt: skip
    run = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    assert cli.main([*(str(out / p) for p in ("plateaus", "breakaway", "presliding")), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    est = info["estimates"]
    for name, tol in TOLERANCE.items():
        assert est[name]["determined"] and abs(est[name]["value"] / est[name]["true"] - 1.0) <= 2 * tol, est[name]
    assert sum(bool(e["covers_true"]) for e in est.values()) >= 6, est
    assert info["residuals"]["sliding samples"]["unexplained_torque_rms_N_m"] == pytest.approx(rms, rel=0.05)

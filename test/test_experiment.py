"""``experiment friction`` (cli/experiment.py, studies/friction_experiment.py) and the torque source
(loop/torque_profile.py, nodes/torque_source.py): the sequence sized from the axis, and one lockstep run on a
small made-up axis with a 1 nm encoder — each part's bag loads, names its part, the plateaus reach their speeds,
the reference and the open-loop torques are the profiles' bit for bit."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.bag.load import load
from ballscrew_ros.loop.torque_profile import Presliding, Ramp, TorqueSource, make_profile
from ballscrew_ros.loop.trajectory import make_reference
from ballscrew_ros.physics.axis_file import axis_from_dict, dump_axis
from ballscrew_ros.physics.params import MECHANICS
from ballscrew_ros.studies.friction_experiment import PARTS, friction_parts

ENCODER_1NM = 2.0 * math.pi * MECHANICS.l_p / 1e-9
"""Counts per revolution of a 1 nm-of-travel encoder on Table 1's screw."""

pytestmark = pytest.mark.slow  # the long runs: ./scripts/test -m slow

MADE_UP = {
    "mechanics": {"J_rot": MECHANICS.J_rot, "m": MECHANICS.m, "l_p": MECHANICS.l_p, "torque_limit": None},
    "friction": {"sigma0": 2e4, "sigma1": 30.0, "sigma2": 0.1, "Fc": 2.0, "Fs": 3.0, "vs": 0.02},
    "backlash": None,
    "encoder": {"counts_per_rev": ENCODER_1NM},
}


def test_default_sequence_spans_the_stribeck_speed_both_ways_and_fits_the_budget():
    parts = friction_parts()
    assert [p.name for p in parts] == list(PARTS)
    plateaus = parts[0].experiment
    static = [p["speed"] for p in plateaus["plateaus"] if p["kind"] == "static"]
    vs = 0.001
    assert min(abs(v) for v in static) == pytest.approx(0.1 * vs) and max(static) == pytest.approx(3000 * vs)
    assert sorted(v for v in static if v < 0) == sorted(-v for v in static if v > 0)  # both directions
    assert [p["kind"] for p in plateaus["plateaus"]].count("inertia") == 2
    assert all(p["experiment"]["kind"] == "friction" for p in map(vars, parts))
    assert sum(p.duration for p in parts) < 35.0  # ≈ 20 s wall in lockstep
    assert parts[1].params["profile"] == "ramp" and parts[1].params["rate"] == 9.36
    assert parts[2].params["amplitude"] == pytest.approx(0.5 * 6.24)


def test_sequence_follows_a_made_up_axis():
    axis = axis_from_dict(MADE_UP)
    plateaus, breakaway, presliding = friction_parts(axis)
    static = [p["speed"] for p in plateaus.experiment["plateaus"] if p["kind"] == "static"]
    assert min(abs(v) for v in static) == pytest.approx(0.1 * 0.02)
    assert breakaway.params["rate"] == 3.0 and breakaway.params["release"] == pytest.approx(5 * 3.0 / 2e4)
    assert presliding.params["amplitude"] == 1.0
    assert max(presliding.params["frequencies_hz"]) == 125.0  # the corner σ₀/(2πσ₁) ≈ 106 Hz, at most rate/8


def test_torque_profiles():
    ramp = Ramp(rate=10.0, cap=2.0, rest=0.1, ramps=2)
    assert [ramp.torque(t) for t in (0.0, 0.1, 0.25, 0.35)] == pytest.approx([0.0, 1.0, 0.0, -0.5])
    source = TorqueSource(Ramp(rate=10.0, cap=12.0, release=1e-4, rest=0.1, ramps=2))
    u = [source.answer(k * 1e-3, 0.0 if k < 300 else 1.0) for k in range(600)]
    assert u[299] == 10.0 * 0.299 and u[300] == 0.0 and u[450] < 0.0  # released at the move, then the other way
    assert source.releases == [(0, 0.3)]
    sine = Presliding(amplitude=1.0, frequencies=(1.0, 10.0), cycles=2)
    assert (
        sine.duration == pytest.approx(2.2) and sine.torque(0.25) == pytest.approx(1.0) and sine.torque(3.0) == 0
    )
    with pytest.raises(ValueError, match="unknown torque profile"):
        make_profile("square")
    with pytest.raises(ValueError, match="frequencies must be one or more values > 0"):
        Presliding(frequencies=(0.0,))


def test_cli_refuses_bad_arguments_in_one_line(tmp_path: Path):
    run = [sys.executable, "-m", "ballscrew_ros", "experiment", "friction", "--out", str(tmp_path)]
    done = subprocess.run([*run, "--parts", "plateaus,spin"], capture_output=True, text=True, timeout=60)
    last = done.stderr.strip().splitlines()[-1]
    assert done.returncode == 2 and last.startswith("ballscrew_ros experiment friction: error: --parts")
    (tmp_path / "breakaway").mkdir()
    done = subprocess.run([*run, "--parts", "breakaway"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "never overwritten" in done.stderr


@pytest.fixture(scope="module")
def experiment(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    tmp = tmp_path_factory.mktemp("experiment")
    axis_file = tmp / "made_up.yaml"
    dump_axis(axis_from_dict(MADE_UP), axis_file, "a made-up axis for test_experiment.py")
    out = tmp / "bags"
    argv = [sys.executable, "-m", "ballscrew_ros", "experiment", "friction", "--out", str(out), "--axis",
            str(axis_file), "--mode", "lockstep", "--per-decade", "1", "--json"]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-3000:]
    return out, json.loads(done.stdout)


def test_experiment_records_one_bag_per_part_naming_it(experiment):
    _, summary = experiment
    assert [r["part"] for r in summary["parts"]] == list(PARTS) and summary["mode"] == "lockstep"
    for row in summary["parts"]:
        run = load(row["bag"])
        exp = run.description["experiment"]
        assert (exp["kind"], exp["part"], exp["sequence"]) == ("friction", row["part"], list(PARTS))
        driver = "reference" if row["part"] == "plateaus" else "torque_source"
        assert run.description["nodes"][driver]["experiment"] == exp
        assert run.t.size == round(row["simulated_s"] * 1000) + 1 and run.t[0] == 0.0  # every sample from k = 0
        assert not np.isnan(run.u).any()


def test_plateaus_reach_their_speeds_on_the_trapezoid(experiment):
    out, _ = experiment
    run = load(out / "plateaus")
    d = dict(run.description["reference"])
    d.pop("type"), d.pop("duration")
    ref = make_reference("trapezoid", **d)
    k = np.arange(run.t.size)
    assert np.array_equal(ref.samples(k * 1e-3)[0], run.theta_r)  # the reference node's stream, bit for bit
    steady = [p for p in run.description["experiment"]["plateaus"] if p["steady"]]
    assert len(steady) >= 4 and {math.copysign(1, p["speed"]) for p in steady} == {1.0, -1.0}
    for p in steady:
        window = (run.t >= p["settled"]) & (run.t < p["end"])
        speed = np.polyfit(run.t[window], run.theta[window], 1)[0]  # the 1 nm encoder's angle
        assert speed == pytest.approx(p["speed"], rel=1e-4)
        assert np.ptp(run.u[window]) < 0.01 * abs(np.mean(run.u[window]))  # a steady torque: the static map


def test_torque_source_answers_with_the_profile_bit_for_bit(experiment):
    out, _ = experiment
    for part in ("breakaway", "presliding"):
        run = load(out / part)
        d = dict(run.description["torque_source"])
        kind, _ = d.pop("type"), d.pop("duration")
        source = TorqueSource(make_profile(kind, **d))
        replay = np.array([source.answer(k * 1e-3, theta) for k, theta in enumerate(run.theta.tolist())])
        assert np.array_equal(replay, run.u)
        assert np.array_equal(run.effort[1:], run.u[:-1])  # applied over the next period, unsaturated
        if part == "breakaway":
            assert [i for i, _ in source.releases] == [0, 1]  # broke away both ways
            assert run.u.max() < 3.0 and run.u.min() > -3.0  # before F_S (LuGre creeps, eq 1)
        else:
            profile = make_profile(kind, **d)
            assert np.array_equal(run.u, [profile.torque(k * 1e-3) for k in range(run.t.size)])
            assert np.abs(run.theta).max() < 3.0 / 2e4  # presliding: within the bristle deflection at F_S

"""``replay BAG --axis FILE`` (analysis/replay.py, cli/replay.py) against a real graph's bag: a made-up axis (no
preset; an encoder of 1 nm of travel), recorded by ``bringup --mode lockstep --axis FILE --record`` on a 2 s sine.

Open loop, the bag's applied torques on the same axis give the bag's positions within 1 nm (the alignment: the
effort stamped t_k is the torque over [t_{k−1}, t_k); read the other way, the 1 nm target fails), on another
axis a residual far above it. Closed loop, the recorded law and reference on the same axis give the recorded
tracking error (a lockstep run is the offline loop bit for bit). A copy of the bag written by rosbags' Writer
(MCAP and sqlite3) under ``/arm/joint_states``, joint ``slide``, in m and N replays to the same numbers with
``--lead``."""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import PYTHON, NodeProcess, domain_environment
from test_foreign_bag import write_joint_bag

from ballscrew_ros.analysis import replay
from ballscrew_ros.bag.foreign import JointSeries, read_joint_states
from ballscrew_ros.cli import replay as cli
from ballscrew_ros.physics.axis_file import AxisDescription, Encoder, load_axis
from ballscrew_ros.physics.params import FrictionParams, MechanicalParams

pytestmark = pytest.mark.slow  # records a ROS bag: the long runs, ./scripts/test -m slow

L_P = 8.0e-4  # m/rad
NM = 1e-9
AXIS_A = AxisDescription(
    mechanics=MechanicalParams(J_rot=3.0e-4, m=40.0, l_p=L_P),
    friction=FrictionParams(sigma0=1.5e5, sigma1=300.0, sigma2=0.6, Fc=4.0, Fs=5.5, vs=0.002),
    encoder=Encoder(2.0 * math.pi * L_P / NM),  # q = 2π/counts rad = 1 nm of travel
    torque_limit=20.0,
)
"""The axis the bag is recorded on: none of the presets' mechanics or friction."""
AXIS_B = replace(AXIS_A, friction=replace(AXIS_A.friction, Fc=3.6, Fs=5.0))
"""Another axis: 10 % less Coulomb and break-away torque."""
DURATION = 2.0


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """(bag, axis file A, axis file B): a lockstep smc run on a 1 mm 1 Hz sine on axis A, recorded."""
    folder = tmp_path_factory.mktemp("replay")
    a, b = folder / "a.yaml", folder / "b.yaml"
    for axis, path in ((AXIS_A, a), (AXIS_B, b)):  # not dump_axis: it runs a long value into its comment
        path.write_text(yaml.safe_dump(axis.as_dict()), encoding="utf-8")
    bag = folder / "run"
    with domain_environment():
        command = ["bringup", "--mode", "lockstep", "--axis", str(a), "--record", str(bag), "--reference", "sine",
                   "--frequency-hz", "1", "--duration", str(DURATION), "--quiet"]  # fmt: skip
        proc = NodeProcess([PYTHON, "-m", "ballscrew_ros", *command], folder / "bringup.log", env=dict(os.environ))
        try:
            assert proc.wait(120) == 0, proc.log()
        finally:
            proc.stop()
    assert load_axis(a) == AXIS_A
    return bag, a, b


def _foreign(series: JointSeries, path: Path, storage: str) -> Path:
    """``series`` as a foreign bag: ``/arm/joint_states``, joints ``slide`` and ``gripper``, m, m/s, N; the
    sqlite3 one without header stamps (its receive times are the stamps)."""
    return write_joint_bag(path, storage, "/arm/joint_states", ["slide", "gripper"], series.stamps_ns,
                           L_P * series.position, L_P * series.velocity, series.effort / L_P,
                           stamped=storage == "mcap")  # fmt: skip


@pytest.mark.ros
def test_open_loop_on_the_same_axis_gives_the_bags_positions_within_1_nm(recorded) -> None:
    bag, _, _ = recorded
    series = read_joint_states(bag)
    assert (series.topic, series.joint, series.t[-1]) == ("/joint_states", "screw", DURATION)
    result = replay.open_loop(series, AXIS_A)
    figures = result.figures()
    assert result.initial == "run description" and result.gaps == 0
    assert figures["travel_max_m"] <= 1 * NM, figures
    assert np.max(np.abs(L_P * (result.theta_true - series.position))) <= 0.5 * NM  # the encoder's rounding
    assert figures["speed_max_rad_s"] <= 1e-9, figures
    assert np.ptp(L_P * series.position) > 0.9e-3  # it moved: θ_r of ±1 mm at the chapter's l_p, ±0.5 mm here
    wrong = replay.open_loop(series, AXIS_A, effort_held="following")  # each torque one period early
    assert wrong.figures()["travel_max_m"] > 1000 * NM, wrong.figures()


@pytest.mark.ros
def test_open_loop_on_another_axis_misses_by_far_more(recorded) -> None:
    bag, _, _ = recorded
    figures = replay.open_loop(read_joint_states(bag), AXIS_B).figures()
    assert figures["travel_max_m"] > 1000 * NM and figures["speed_rms_rad_s"] > 1e-3, figures


@pytest.mark.ros
def test_closed_loop_on_the_same_axis_gives_the_recorded_tracking_error(recorded, tmp_path: Path, capsys) -> None:
    """The recorded law (smc, its config and ẑ₀), reference and initial state through ``sim.simulate`` on the
    axis: the recorded error bit for bit; on axis B the same law tracks differently."""
    bag, a, b = recorded
    result = replay.closed_loop(read_joint_states(bag), AXIS_A)
    figures = result.figures()
    assert result.setup.controller == "smc" and result.setup.reference.describe()["frequency_hz"] == 1.0
    assert figures["residual_ratio"] <= 0.10, figures
    assert figures["residual_max_m"] == 0.0, figures  # lockstep = the offline loop, bit for bit
    assert figures["error_rms_m"] > 100 * NM, figures
    assert np.isfinite(result.error).all() and result.error.size == round(DURATION * 1000) + 1
    other = replay.closed_loop(read_joint_states(bag), AXIS_B).figures()
    assert other["residual_rms_m"] > 100 * NM, other
    png = tmp_path / "closed.png"
    assert cli.main([str(bag), "--axis", str(a), "--closed-loop", "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["residual_rms_m"] == 0.0 and out["controller"] == "smc" and out["plot"] == str(png)
    assert png.stat().st_size > 10_000
    assert cli.main([str(bag), "--axis", str(b)]) == 0
    text = capsys.readouterr().out
    assert "open loop: joint 'screw' of /joint_states, 2001 samples over 2 s" in text
    assert "position (travel)" in text and " µm" in text, text


@pytest.mark.ros
@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_foreign_copy_in_linear_units_replays_to_the_same_numbers(recorded, tmp_path: Path, storage: str,
                                                                     capsys) -> None:  # fmt: skip
    bag, a, _ = recorded
    original = read_joint_states(bag)
    foreign = _foreign(original, tmp_path / "arm", storage)
    series = read_joint_states(foreign, joint="slide", lead=L_P)
    assert series.description == {} and series.stamped == (storage == "mcap")
    np.testing.assert_allclose(series.position, original.position, rtol=1e-15, atol=0)
    mine, theirs = replay.open_loop(original, AXIS_A), replay.open_loop(series, AXIS_A)
    assert theirs.initial == "first sample, steady z" and theirs.state0 == mine.state0 == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(L_P * theirs.theta_true, L_P * mine.theta_true, rtol=0, atol=1e-3 * NM)
    assert theirs.figures()["travel_max_m"] <= 1 * NM, theirs.figures()
    argv = [str(foreign), "--axis", str(a), "--topic", "/arm/joint_states", "--joint", "slide", "--lead", str(L_P)]
    assert cli.main([*argv, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["travel_max_m"] <= 1 * NM, out
    assert (out["topic"], out["joint"], out["lead"]) == ("/arm/joint_states", "slide", L_P)
    law = ["--closed-loop", "--controller", "smc", "--reference", "sine", "--amplitude-mm", "1",
           "--frequency-hz", "1"]  # fmt: skip
    assert cli.main([*argv, *law, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["residual_ratio"] <= 0.10 and out["residual_max_m"] <= 1e-3 * NM, out

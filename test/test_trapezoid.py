"""The trapezoid reference (loop/trajectory.py): exact derivatives, plateaus held, S-curve continuity, and the
reference node's parameters for it (nodes/reference.py), accepted and refused in one line."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from ballscrew_ros.graph.axes import PER_RUN
from ballscrew_ros.loop.trajectory import (
    REFERENCES,
    SHAPE_PARAMS,
    Sine,
    Step,
    Trapezoid,
    make_reference,
    ramp_duration,
    reference_params,
)
from ballscrew_ros.nodes.reference import PARAMS, build_reference, experiment_of

REF = Trapezoid(speeds=(2e-3, 5e-4, 0.0, -1e-3), durations=(0.3, 0.2, 0.1, 0.25), ramp_time=0.02,
                max_acceleration=0.05, start_time=0.1)  # fmt: skip


def joints(ref: Trapezoid) -> list[float]:
    return sorted({t for p in ref.plateaus() for t in (p["start"] - p["ramp"], p["start"], p["end"])})


def test_registered_and_described_as_plain_json():
    assert REFERENCES["trapezoid"] is Trapezoid
    d = REF.describe()
    assert (
        d["type"] == "trapezoid"
        and d["speeds"] == [2e-3, 5e-4, 0.0, -1e-3]
        and d["durations"] == [0.3, 0.2, 0.1, 0.25]
    )
    assert make_reference("trapezoid", **{k: v for k, v in d.items() if k not in ("type", "duration")}) == REF
    assert Trapezoid(speeds=(1e-3, 2e-3), durations=(0.5,)).durations == (0.5, 0.5)


def test_derivatives_match_finite_differences():
    h = 1e-6
    for t in np.linspace(0.0, REF.duration + 0.1, 2001):
        _, v, a = REF.travel(t)
        xp, vp, _ = REF.travel(t + h)
        xm, vm, _ = REF.travel(t - h)
        assert (xp - xm) / (2 * h) == pytest.approx(v, abs=1e-9)
        assert (vp - vm) / (2 * h) == pytest.approx(a, abs=1e-4)
    s = REF.sample(0.4)
    assert s.theta == pytest.approx(REF.travel(0.4)[0] / REF.l_p)


def test_plateaus_reached_and_held():
    before = (0.0, *REF.speeds[:-1])
    for p, speed, previous in zip(REF.plateaus(), REF.speeds, before, strict=True):
        assert p["ramp"] == ramp_duration(speed - previous, 0.02, 0.05)
        x0 = REF.travel(p["start"])[0]
        for t in np.linspace(p["start"], p["end"], 50, endpoint=False):
            x, v, a = REF.travel(t)
            assert v == speed and a == 0.0
            assert x == pytest.approx(x0 + speed * (t - p["start"]), abs=1e-15)
    assert REF.travel(REF.duration + 5.0) == (REF.end_travel, 0.0, 0.0)
    assert REF.travel(0.05) == (0.0, 0.0, 0.0)  # at rest before start_time


def test_s_curve_velocity_and_acceleration_are_continuous_and_limited():
    eps = 1e-9
    for t in joints(REF):
        before, after = REF.travel(t - eps), REF.travel(t + eps)
        assert after[0] == pytest.approx(before[0], abs=1e-11)  # v·2ε
        assert after[1] == pytest.approx(before[1], abs=1e-9)
        assert after[2] == pytest.approx(before[2], abs=1e-5)
    t = np.linspace(0.0, REF.duration, 20001)
    acc = np.array([REF.travel(ti)[2] for ti in t])
    assert np.abs(acc).max() <= 0.05 + 1e-12  # the limit holds where it made a ramp longer than ramp_time
    # the largest change (2 mm/s → 0.5 mm/s … → −1 mm/s) is the one the limit stretched: π·|Δv|/(2·a_max)
    assert REF.plateaus()[0]["ramp"] == pytest.approx(math.pi * 2e-3 / (2 * 0.05))


def test_samples_equal_sample_and_reach_covers_a_reversal():
    t = np.arange(0, 2000) * 1e-3
    assert np.array_equal(REF.samples(t), np.array([tuple(REF.sample(ti)) for ti in t]).T)
    one = Trapezoid(speeds=(1e-3, -1e-3), durations=(0.0,), ramp_time=0.1)  # reverses inside the middle ramp
    xs = [one.travel(ti)[0] for ti in np.linspace(0.0, one.duration, 100001)]
    assert one.reach == pytest.approx(max(abs(x) for x in xs), rel=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speeds": ()}, "at least one"),
        ({"speeds": (1e-3, 2e-3), "durations": (1.0, 2.0, 3.0)}, "one value or one per plateau"),
        ({"durations": (-1.0,)}, "durations must be >= 0"),
        ({"speeds": (math.nan,)}, "speeds must be finite"),
        ({"speeds": "fast"}, "must be a list of numbers"),
        ({"ramp_time": 0.0}, "ramp_time or max_acceleration must be > 0"),
        ({"max_acceleration": -1.0}, "max_acceleration must be >= 0"),
    ],
)
def test_bad_trapezoids_are_refused_in_one_line(kwargs, message):
    with pytest.raises(ValueError, match=message) as info:
        Trapezoid(**kwargs)
    assert "\n" not in str(info.value)


def node_values(**changes):
    return {**{p.name: p.default for p in PARAMS}, **changes}


def test_reference_node_builds_it_from_params_in_mm():
    ref = build_reference(node_values(type="trapezoid", plateau_speeds_mm_s=[2.0, -1], plateau_durations=[0.5],
                                      ramp_time=0.05, max_acceleration=0.1, start_time=0.2))  # fmt: skip
    assert isinstance(ref, Trapezoid)
    assert ref.speeds == (2e-3, -1e-3) and ref.durations == (0.5, 0.5)
    assert (ref.ramp_time, ref.max_acceleration, ref.start_time) == (0.05, 0.1, 0.2)
    assert experiment_of(node_values(experiment='{"kind": "friction"}')) == {"kind": "friction"}
    assert experiment_of(node_values()) is None


@pytest.mark.parametrize(
    "ref", [REF, Step(amplitude_mm=-2.5, start_time=0.1), Sine(amplitude_mm=5.0, frequency_hz=1.0, phase=0.3)]
)
def test_reference_params_are_what_the_node_builds_the_reference_back_from(ref):
    """``reference_params`` (what graphs, sessions and ``experiment`` give the node) and the node's
    ``build_reference`` are inverses, and a session sets every shape parameter anew for each run."""
    params = reference_params(ref)
    assert set(params) <= set(SHAPE_PARAMS) <= {p.name for p in PARAMS}
    back = build_reference(node_values(**params))
    if isinstance(ref, Trapezoid):  # m/s → mm/s → m/s: within a rounding
        np.testing.assert_allclose(back.speeds, ref.speeds, rtol=1e-15)
        back = dataclasses.replace(back, speeds=ref.speeds)
    assert back == ref
    assert PER_RUN["reference"] == SHAPE_PARAMS


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"plateau_speeds_mm_s": [1.0, 2.0], "plateau_durations": [1.0, 1.0, 1.0]},
            "one value or one per plateau",
        ),
        ({"plateau_speeds_mm_s": [50.0], "plateau_durations": [10.0]}, "beyond the axis' ±100 mm"),
        ({"ramp_time": 0.0}, "ramp_time or max_acceleration"),
    ],
)
def test_reference_node_refuses_bad_trapezoids_in_one_line(changes, message):
    with pytest.raises(ValueError, match=message) as info:
        build_reference(node_values(type="trapezoid", **changes))
    assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="experiment must be a JSON object"):
        experiment_of(node_values(experiment="[1, 2]"))


def test_reference_process_refuses_bad_trapezoid_with_one_line_and_exit_2():
    argv = [sys.executable, "-m", "ballscrew_ros", "reference", "--ros-args", "-p", "type:=trapezoid",
            "-p", "plateau_durations:=[1.0, 2.0, 3.0]"]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert lines == ["error: durations must hold one value or one per plateau (2), got 3"]
    from ballscrew_ros.nodes.list_params import FloatList

    spec = next(p for p in PARAMS if p.name == "plateau_speeds_mm_s")
    assert isinstance(spec, FloatList)
    assert spec.check([1, 2.5]) is None and "list of numbers" in spec.check("1,2")
    assert "must be finite and in" in spec.check([1e9])

"""The controller node's loop without ROS: the law's answers as the offline law's, a bumpless switch at the next
sample computed, rejected reconfigurations, non-finite inputs and the diagnostics figures."""

from __future__ import annotations

import math

import pytest

from ballscrew_ros.control import make_controller, switch_controller
from ballscrew_ros.loop.control_loop import COUNTS, ControlLoop, config_from_params, jsonable
from ballscrew_ros.loop.pairing import Pair
from ballscrew_ros.loop.trajectory import ReferenceSample

pytestmark = pytest.mark.numeric

VALUES = {"controller": "smc", "rate_hz": 1000.0, "z_hat0": 0.0, "max_gap": 0.1}
REF = ReferenceSample(1e-3, 0.0, 0.0)


def _loop(**values: object) -> tuple[ControlLoop, list[str], list[int]]:
    errors: list[str] = []
    switches: list[int] = []
    loop = ControlLoop({**VALUES, **values}, 1000, lambda _m: None, errors.append, switches.append)
    return loop, errors, switches


def test_answers_are_the_offline_laws_and_a_switch_is_bumpless_at_the_next_sample() -> None:
    loop, _, switches = _loop()
    offline = make_controller("smc", config_from_params(VALUES))
    offline.reset(0.0)
    for k in range(3):
        torque, values = loop.answer(Pair(k, 1e-4 * k, 0.0, REF, 1))
        out = offline.compute(k * 1e-3, 1e-4 * k, 0.0, REF, 1)
        assert torque == out.torque and values == [out.s, out.s_c, out.u_eq, out.u_switch, out.torque]
    loop.reconfigure({**VALUES, "controller": "fsmc"})
    assert loop.law.name == "smc" and switches == []  # applied at the next sample computed, not now
    offline = switch_controller(offline, "fsmc", config_from_params({**VALUES, "controller": "fsmc"}))
    torque, _ = loop.answer(Pair(3, 3e-4, 0.0, REF, 1))
    assert torque == offline.compute(3e-3, 3e-4, 0.0, REF, 1).torque
    assert switches == [3] and loop.switch_sample == 3 and loop.counts["switches"] == 1
    assert loop.describe({})["controller"] == "fsmc" and loop.describe({})["switch_sample"] == 3


def test_invalid_changes_are_rejected_and_max_gap_follows() -> None:
    loop, _, _ = _loop()
    with pytest.raises(ValueError, match="lam"):
        loop.reconfigure({**VALUES, "lam": -1.0})
    assert loop.pending_law is None
    loop.reconfigure({**VALUES, "max_gap": 0.5})
    assert loop.pairing.max_gap == 500 and loop.pending_law is None  # the same law: nothing to switch


def test_non_finite_input_gives_no_torque_and_is_counted() -> None:
    loop, errors, _ = _loop()
    torque, values = loop.answer(Pair(0, math.nan, 0.0, REF, 1))
    assert math.isnan(torque) and all(math.isnan(v) for v in values) and loop.counts["nonfinite"] == 1
    assert errors and errors[0].startswith("sample 0:")
    assert loop.pairing.last_k == 0 and loop.counts["samples"] == 1  # answered all the same (resent as is)
    status = loop.status({"gc_collections": 0})
    tracked = ["tracked", "tracked_first", "tracked_last", "error_final_um", "error_max_um"]
    assert list(status) == [*COUNTS, "last_sample", "switch_sample", *tracked, "gc_collections"]
    assert status["tracked"] == 0  # a non-finite input has no tracking error
    assert loop.summary("GC") == "controller: done, 1 samples, 0 resets, 0 switches; GC"


def test_jsonable_names_non_finite_floats() -> None:
    assert jsonable({"a": [math.inf, 1.0], "b": (math.nan,)}) == {"a": ["inf", 1.0], "b": ["nan"]}


def test_the_tracking_error_is_kept_over_the_answered_samples_and_read_back_by_the_summary() -> None:
    """bringup's tracking line from the controller's status: final e and max |e| (µm of travel) of the samples
    answered, those between its first and last it did not answer "not seen"; a restart begins a new run."""
    from ballscrew_ros.graph.monitor import tracking_line
    from ballscrew_ros.physics.params import MECHANICS
    from ballscrew_ros.wire.tracking import TrackingError

    tracking = TrackingError()
    assert tracking_line({k: str(v) for k, v in tracking.values(MECHANICS.l_p).items()}).endswith(
        "n/a (no matched samples seen)")  # fmt: skip
    for k, e in ((0, -2e-3), (1, 1e-3), (3, float("nan")), (4, 5e-4)):  # k = 2 never answered, k = 3 non-finite
        tracking.add(k, e)
    values = tracking.values(MECHANICS.l_p)
    assert values["tracked"] == 3 and (values["tracked_first"], values["tracked_last"]) == (0, 4)
    assert values["error_final_um"] == 5e-4 * MECHANICS.l_p * 1e6
    assert values["error_max_um"] == 2e-3 * MECHANICS.l_p * 1e6
    line = tracking_line({k: str(v) for k, v in values.items()})
    final, worst = 5e-4 * MECHANICS.l_p * 1e6, 2e-3 * MECHANICS.l_p * 1e6
    assert line == f"  tracking error   final {final:+.3f} µm   max |e| {worst:.3f} µm   (3 samples, 2 not seen)"
    assert tracking_line({}) == "  tracking error   n/a (no controller status)"


def test_the_bringup_summary_names_a_trapezoid_by_its_plateau_speeds() -> None:
    import argparse

    from ballscrew_ros.graph.monitor import header

    common = {"controller": "smc", "mode": "lockstep", "duration": 1.0, "qos": "reliable", "amplitude_mm": 1.0}
    trapezoid = argparse.Namespace(reference="trapezoid", plateaus_mm_s=(2.0, 0.0, -1.0), **common)
    assert header(trapezoid, 2.4).startswith("ballscrew_ros bringup: smc on trapezoid 2,0,-1 mm/s, lockstep, 1 s")
    sine = argparse.Namespace(reference="sine", plateaus_mm_s=(1.0, -1.0), **common)
    assert header(sine, 2.4).startswith("ballscrew_ros bringup: smc on sine 1 mm, lockstep")

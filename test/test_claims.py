"""The §6 claims that hold for the default reading, on short runs (full table: doc/control_design.md)."""

import pytest

from ballscrew_ros.analysis.claims import evaluate
from ballscrew_ros.studies.scenarios import run_scenarios

pytestmark = pytest.mark.numeric


@pytest.fixture(scope="module")
def table_1khz():
    return run_scenarios(rate_hz=1000.0, time_scale=0.5)


def test_verdicts_come_from_the_figures(table_1khz):
    verdicts = {v.key: v for v in evaluate(table_1khz)}
    assert set(verdicts) >= {"step_steady_state", "tracking_ranking", "fsmc_smoothest", "fsmc_reversal_decay"}
    assert all(v.verdict in ("confirmed", "partly", "refuted") for v in verdicts.values())


def test_fsmc_input_is_smoothest_at_1khz(table_1khz):
    """Held at 1 kHz and near-continuous: FSMC's total variation of u is far below SMC's and CSMC's."""
    for s in ("sine_0.01mm", "sine_5mm", "sine_1mm_1hz"):
        tv = {c: table_1khz[c][s]["chatter"] for c in ("smc", "csmc", "fsmc")}
        assert tv["fsmc"] < 0.2 * min(tv["smc"], tv["csmc"]), (s, tv)


def test_high_frequency_sine_is_hardest_at_1khz(table_1khz):
    """sin 2πt has the largest RMS error of the sines for every law (with S = 4, O = 20 also FSMC's; with the old
    S = 2, O = 10 FSMC's 0.01 sin t crawl was worse). The amplitude half of the claim is the verdict's."""
    for c in ("smc", "csmc", "fsmc"):
        hf = table_1khz[c]["sine_1mm_1hz"]["rms_error_um"]
        assert hf > max(table_1khz[c][s]["rms_error_um"] for s in ("sine_0.01mm", "sine_5mm")), c


def test_fsmc_tracks_the_fast_sines_best_at_1khz(table_1khz):
    """Refutes the ranking SMC > CSMC > FSMC only in part at 1 kHz: FSMC has the smallest RMS error on 5 sin t and
    sin 2πt (robust over the perturbed runs of benchmarks/spread.py), SMC (f̂ = none) the smallest on 0.01 sin t."""
    for s in ("sine_5mm", "sine_1mm_1hz"):
        rms = {c: table_1khz[c][s]["rms_error_um"] for c in ("smc", "csmc", "fsmc")}
        assert rms["fsmc"] < 0.8 * min(rms["smc"], rms["csmc"]), (s, rms)
    slow = {c: table_1khz[c]["sine_0.01mm"]["rms_error_um"] for c in ("smc", "csmc", "fsmc")}
    assert slow["smc"] < min(slow["csmc"], slow["fsmc"]), slow


def test_near_continuous_smc_has_no_steady_state_error_and_keeps_torque_at_rest():
    """Refutes 'SMC has a steady-state error': the integral in s removes it (ξ); its input stays non-zero."""
    table = run_scenarios(
        controllers=("smc",), rate_hz=100_000.0, durations={"step_1mm": 0.3}, scenarios=("step_1mm",)
    )["smc"]
    step = table["step_1mm"]
    assert step["steady_state_abs_error_um"] < 0.1
    assert abs(step["rest_torque_mean"]) > 0.0624

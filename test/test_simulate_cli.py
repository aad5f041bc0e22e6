"""``simulate`` runs the scenario's own length by default (said in ``--help``) and prints the duration used.

Every run goes through ``python -m ballscrew_ros``'s own ``main(argv)`` in this process (cwd the repository, as
the command would be run), its output captured: the same command-line path without a fresh interpreter's imports.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import strict_json

from ballscrew_ros.loop.sim import SCENARIO_DURATIONS

pytestmark = pytest.mark.numeric

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def _simulate(run_cli: Callable[..., Any]) -> Callable[..., str]:
    """``_simulate(*args)``: the stdout of ``simulate *args`` (:func:`conftest.run_cli`)."""
    return lambda *args: run_cli("simulate", *args).out


def test_a_sine_runs_its_scenario_and_sees_its_reversals(_simulate: Callable[..., str]) -> None:
    """5 sin t (period 2π s): the scenario's 6.5 s, so both reversals are in the run (1 s saw none)."""
    doc = strict_json(_simulate("--controller", "fsmc", "--reference", "sine", "--amplitude-mm", "5", "--json"))
    assert doc["duration_s"] == SCENARIO_DURATIONS["sine_5mm"] and doc["duration_source"] == "scenario sine_5mm"
    assert doc["figures"]["reversals"] >= 2 and doc["figures"]["reversal_peak_um"] is not None


def test_text_says_the_duration_and_the_option_overrides_it(_simulate: Callable[..., str]) -> None:
    out = _simulate("--controller", "smc", "--reference", "sine", "--amplitude-mm", "1", "--frequency-hz", "1")
    assert f"duration_s                   {SCENARIO_DURATIONS['sine_1mm_1hz']:.4g} (scenario sine_1mm_1hz)" in out
    doc = strict_json(_simulate("--duration", "0.2", "--json"))
    assert (doc["duration_s"], doc["duration_source"]) == (0.2, "--duration")
    step = strict_json(_simulate("--json"))
    assert step["duration_s"] == SCENARIO_DURATIONS["step_1mm"] and step["reference"]["type"] == "step"


def test_a_sine_off_the_scenarios_runs_as_many_periods_as_the_nearest(_simulate: Callable[..., str]) -> None:
    doc = strict_json(_simulate("--reference", "sine", "--frequency-hz", "2", "--amplitude-mm", "0.5", "--json"))
    periods = SCENARIO_DURATIONS["sine_1mm_1hz"] * 1.0  # sin 2πt: 1 Hz
    assert doc["duration_s"] == pytest.approx(periods / 2.0) and "sine_1mm_1hz" in doc["duration_source"]


def test_help_says_the_default_duration(_simulate: Callable[..., str]) -> None:
    text = " ".join(_simulate("--help").split())
    assert "--duration DURATION simulated seconds (default: the chapter scenario's own length" in text, text
    for name, d in SCENARIO_DURATIONS.items():
        assert f"{name} {d:g} s" in text

"""``simulate`` runs the scenario's own length by default (said in ``--help``) and prints the duration used.

Every run goes through ``python -m ballscrew_ros``'s own ``main(argv)`` in this process (cwd the repository, as
the command would be run), its output captured: the same command-line path without a fresh interpreter's imports.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from ballscrew_ros.__main__ import main
from ballscrew_ros.loop.sim import SCENARIO_DURATIONS

pytestmark = pytest.mark.numeric

ROOT = Path(__file__).resolve().parents[1]


def _strict(text: str) -> Any:
    def refuse(constant: str) -> None:
        raise AssertionError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture
def _simulate(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> Callable[..., str]:
    """``_simulate(*args)``: the stdout of ``python -m ballscrew_ros simulate *args``, which must exit 0."""
    monkeypatch.chdir(ROOT)

    def run(*args: str) -> str:
        monkeypatch.setattr(sys, "argv", list(sys.argv))  # main() names the command in sys.argv
        capsys.readouterr()
        try:
            code = main(["simulate", *args])
        except SystemExit as exc:  # argparse's --help and refusals
            code = exc.code
        out = capsys.readouterr()
        assert code in (0, None), out.err
        return out.out

    return run


def test_a_sine_runs_its_scenario_and_sees_its_reversals(_simulate: Callable[..., str]) -> None:
    """5 sin t (period 2π s): the scenario's 6.5 s, so both reversals are in the run (1 s saw none)."""
    doc = _strict(_simulate("--controller", "fsmc", "--reference", "sine", "--amplitude-mm", "5", "--json"))
    assert doc["duration_s"] == SCENARIO_DURATIONS["sine_5mm"] and doc["duration_source"] == "scenario sine_5mm"
    assert doc["figures"]["reversals"] >= 2 and doc["figures"]["reversal_peak_um"] is not None


def test_text_says_the_duration_and_the_option_overrides_it(_simulate: Callable[..., str]) -> None:
    out = _simulate("--controller", "smc", "--reference", "sine", "--amplitude-mm", "1", "--frequency-hz", "1")
    assert f"duration_s                   {SCENARIO_DURATIONS['sine_1mm_1hz']:.4g} (scenario sine_1mm_1hz)" in out
    doc = _strict(_simulate("--duration", "0.2", "--json"))
    assert (doc["duration_s"], doc["duration_source"]) == (0.2, "--duration")
    step = _strict(_simulate("--json"))
    assert step["duration_s"] == SCENARIO_DURATIONS["step_1mm"] and step["reference"]["type"] == "step"


def test_a_sine_off_the_scenarios_runs_as_many_periods_as_the_nearest(_simulate: Callable[..., str]) -> None:
    doc = _strict(_simulate("--reference", "sine", "--frequency-hz", "2", "--amplitude-mm", "0.5", "--json"))
    periods = SCENARIO_DURATIONS["sine_1mm_1hz"] * 1.0  # sin 2πt: 1 Hz
    assert doc["duration_s"] == pytest.approx(periods / 2.0) and "sine_1mm_1hz" in doc["duration_source"]


def test_help_says_the_default_duration(_simulate: Callable[..., str]) -> None:
    text = " ".join(_simulate("--help").split())
    assert "--duration DURATION simulated seconds (default: the chapter scenario's own length" in text, text
    for name, d in SCENARIO_DURATIONS.items():
        assert f"{name} {d:g} s" in text

"""Shared helpers of the closed-loop sweeps in ``benchmarks/``: one run → a small dict of figures (or why not).

Runs use :func:`ballscrew_ros.loop.sim.run` with the scenario lengths of ``sim.SCENARIO_DURATIONS`` (×
``time_scale``); sines start on the reference, the step from rest. A diverging run is reported, not raised.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a plain checkout without installing the package

from ballscrew_ros.analysis.metrics import scenario_figures  # noqa: E402
from ballscrew_ros.control import ControllerConfig  # noqa: E402
from ballscrew_ros.loop.sim import (  # noqa: E402
    SCENARIO_DURATIONS,
    SimulationDiverged,
    run,
    starts_on_reference,
)
from ballscrew_ros.loop.trajectory import SCENARIOS  # noqa: E402

SCENARIO_NAMES: tuple[str, ...] = tuple(SCENARIOS)
SHORT = {"step_1mm": "step", "sine_0.01mm": "0.01sin", "sine_5mm": "5sin", "sine_1mm_1hz": "sin2pi"}


def case(
    name: str,
    scenario: str,
    rate_hz: float,
    config: ControllerConfig,
    time_scale: float = 1.0,
    initial_offset: float = 0.0,
) -> dict[str, Any]:
    """Figures of one run: ``stable``, max/RMS |e| (µm; the step's max after 0.2 s), chatter TV(u)/s, steady-state
    |e| (µm), rest torque (N·m), FSMC-style reversal decay (s); or ``stable=False`` and the divergence message."""
    ref = SCENARIOS[scenario]
    try:
        res = run(
            name,
            ref,
            SCENARIO_DURATIONS[scenario] * time_scale,
            rate_hz,
            config,
            start_on_reference=starts_on_reference(ref),
            initial_offset=initial_offset,
        )
    except SimulationDiverged as exc:
        msg = str(exc)
        t = float(msg.split("at t=")[1].split(" ")[0]) if "at t=" in msg else math.nan
        return {"stable": False, "diverged_at_s": t, "message": msg}
    f = scenario_figures(res)
    return {
        "stable": True,
        "max_um": f["settled_max_error_um"] if scenario == "step_1mm" else f["max_error_um"],
        "rms_um": f["rms_error_um"],
        "chatter": f["chatter"],
        "ss_um": f["steady_state_abs_error_um"],
        "rest_torque": f["rest_torque_mean"],
        "decay_s": f.get("reversal_decay_s", math.nan),
    }


def cell(fig: dict[str, Any]) -> str:
    """Compact text: ``RMS/max µm TV`` or ``div@t``."""
    if not fig["stable"]:
        return f"div@{fig['diverged_at_s']:.3g}s"
    return f"{fig['rms_um']:.3g}/{fig['max_um']:.3g} {fig['chatter']:.2g}"


def save_json(path: str | None, data: dict[str, Any]) -> None:
    """Write a benchmark's figures to ``path`` as JSON (nothing when no path was asked for)."""
    if path:
        with open(path, "w") as fh:
            json.dump(data, fh, indent=1, default=str)

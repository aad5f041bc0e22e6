"""Backlash and lost motion (§2.1): each law on the chapter's four scenarios, rigid and with a deadband, fed back
from the screw (semi-closed loop) or the table (full-closed), and the §7 circle with backlash on one axis.

The runs are the offline 1 kHz loop (``sim.run(..., coupling=..., feedback=...)``), which the ROS graph reproduces
bit for bit in lockstep (``test/test_backlash_ros.py``); their figures are those of the table's travel, what the
work sees: :func:`ballscrew_ros.analysis.metrics.summarize` of x_t − x_r. The circle runs SMC at
:data:`CIRCLE_RATE_HZ` (at 1 kHz the laws' chatter is several µm, doc/backlash.md) and is analysed by
:func:`ballscrew_ros.analysis.dbb.backlash.bidirectional_lost_motion` (through ``studies.circle.bidirectional``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ballscrew_ros.analysis.metrics import summarize
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.physics.params import BacklashParams

BACKLASH = 5e-6
"""The injected deadband (m of travel): a worn or unpreloaded nut's few µm."""
COUPLING = BacklashParams(backlash=BACKLASH)
"""The two-mass axis of the scenario runs: the defaults of :class:`BacklashParams` with :data:`BACKLASH`."""
CASES: dict[str, tuple[BacklashParams | None, str]] = {
    "rigid": (None, "motor"),
    "semi-closed": (COUPLING, "motor"),
    "full-closed": (COUPLING, "table"),
}
"""Each case's coupling and feedback (on the rigid axis the table is the screw: one case)."""
RATE_HZ = 1000.0
CIRCLE_LAW = "smc"
CIRCLE_RATE_HZ = 10_000.0
CIRCLE_RADIUS_MM, CIRCLE_HZ, CIRCLE_SETTLE_S = 5.0, 0.5, 1.0
GUIDES = 5000.0
"""c_t (N·s/m) of the circle's tables, so a contact flips within a few degrees of its velocity reversal
(test/test_dbb_backlash.py; without guide friction a free table crosses the gap when its acceleration reverses)."""
FIGURES = ("rms_error_um", "settled_max_error_um", "steady_state_abs_error_um", "chatter")


@dataclass(frozen=True)
class CaseRun:
    """One law on one scenario in one case: figures of the table error (µm) and the screw's RMS error (µm)."""

    controller: str
    scenario: str
    case: str
    figures: dict[str, float]
    screw_rms_um: float


def law_runs(controller: str, rate_hz: float = RATE_HZ, duration_scale: float = 1.0) -> list[CaseRun]:
    """``controller`` on every scenario in every case of :data:`CASES`."""
    out = []
    for scenario, ref in SCENARIOS.items():
        duration = sim.SCENARIO_DURATIONS[scenario] * duration_scale
        for case, (coupling, feedback) in CASES.items():
            r = sim.run(controller, ref, duration, rate_hz, start_on_reference=sim.starts_on_reference(ref),
                        coupling=coupling, feedback=feedback)  # fmt: skip
            figs = summarize(r.t, r.table_error, r.torque, r.reference_omega)
            screw = summarize(r.t, r.error_travel, r.torque)["rms_error_um"]
            out.append(CaseRun(controller, scenario, case, {k: float(figs[k]) for k in FIGURES}, float(screw)))
    return out


def circle_couplings() -> dict[str, Any]:
    """The circle's axes: x with :data:`BACKLASH`, y rigid; both tables on guides of :data:`GUIDES`."""
    return {"coupling": BacklashParams(backlash=BACKLASH, table_viscous=GUIDES),
            "y_coupling": BacklashParams(stiffness=math.inf, table_viscous=GUIDES)}  # fmt: skip


def circle_lost_motion(feedback: str) -> dict[str, float]:
    """The §7 circle (CW + CCW, backlash on x only) fed back from ``feedback``: per axis backlash and lateral play
    (µm) from the ball bar's ΔR, and the bidirectional circular deviation G(b) (µm)."""
    from ballscrew_ros.studies.circle import bidirectional, simulate_circle

    paths = [simulate_circle(CIRCLE_LAW, CIRCLE_RADIUS_MM, CIRCLE_HZ, d, rate_hz=CIRCLE_RATE_HZ,
                             settle=CIRCLE_SETTLE_S, feedback=feedback, **circle_couplings())
             for d in ("cw", "ccw")]  # fmt: skip
    test = bidirectional(*paths)
    out = {"G(b)": test.bidirectional_deviation * 1e6}
    for p in test.lost_motion:
        out[f"{p.axis} backlash"] = p.backlash * 1e6
        out[f"{p.axis} lateral play"] = p.lateral_play * 1e6
    return out


def circle_runs() -> dict[str, dict[str, float]]:
    """:func:`circle_lost_motion` semi- and full-closed."""
    return {"semi-closed": circle_lost_motion("motor"), "full-closed": circle_lost_motion("table")}

"""The report's "backlash and lost motion" section (:func:`backlash_block`): the laws on the four scenarios, rigid,
semi- and full-closed with a deadband (:mod:`ballscrew_ros.studies.backlash`), the §7 circle's backlash and lateral
play per axis, and what the laws can and cannot compensate, every figure taken from the runs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.reporting.document import Paragraph, Section, Table
from ballscrew_ros.studies import backlash as bl

HEADER = ("controller", "scenario", "case", "RMS table e (µm)", "max table e after settle (µm)",
          "tail mean |table e| (µm)", "RMS screw e (µm)", "TV(u) (N·m/s)")  # fmt: skip
SMALL_SINE = "sine_0.01mm"
"""The scenario whose travel (±10 µm) is of the order of the gap: lost motion shows there most plainly."""


@dataclass(frozen=True)
class BacklashSection:
    """The runs of the section (every law × scenario × case) and the circle's lost motion per case."""

    runs: Sequence[bl.CaseRun]
    circle: Mapping[str, Mapping[str, float]] = field(default_factory=dict)


def _figure(runs: Sequence[bl.CaseRun], law: str, scenario: str, case: str, key: str) -> float:
    return next(r.figures[key] for r in runs if (r.controller, r.scenario, r.case) == (law, scenario, case))


def findings(sec: BacklashSection) -> list[str]:
    """What the laws can and cannot compensate, in sentences built from the figures (means over the sines: the
    step's error is its initial jump)."""
    runs, b_um = sec.runs, bl.BACKLASH * 1e6
    laws = list(dict.fromkeys(r.controller for r in runs))
    sines = [s for s, ref in SCENARIOS.items() if ref.kind == "sine"]

    def mean(law: str | None, case: str, key: str = "rms_error_um") -> float:
        got = [r for r in runs if r.case == case and r.scenario in sines and law in (None, r.controller)]
        return float(np.mean([r.screw_rms_um if key == "screw" else r.figures[key] for r in got]))

    tail = {c: {law: _figure(runs, law, SMALL_SINE, c, "steady_state_abs_error_um") for law in laws}
            for c in bl.CASES}  # fmt: skip
    semi = ", ".join(f"{law.upper()} {tail['rigid'][law]:.2f} → {tail['semi-closed'][law]:.2f}" for law in laws)
    out = [
        f"Semi-closed (encoder on the screw) no law sees the {b_um:g} µm gap: the screw tracks as on the rigid "
        f"axis (mean RMS screw error on the sines {mean(None, 'rigid', 'screw'):.2f} µm rigid, "
        f"{mean(None, 'semi-closed', 'screw'):.2f} µm with backlash) while the table carries the lost motion; on "
        f"the {SMALL_SINE} sine its tail mean |e| goes {semi} µm, against b/2 = {b_um / 2:g} µm: what the law "
        "cannot measure it cannot compensate."
    ]
    ratio = {law: mean(law, "full-closed") / mean(law, "rigid") for law in laws}
    worse = [law.upper() for law in laws if ratio[law] > 1.0]
    best = min(laws, key=lambda law: mean(law, "full-closed"))
    verdict = ("the gap inside the loop costs every law accuracy" if len(worse) == len(laws) else
               f"worse than rigid for {', '.join(worse) or 'none'}")  # fmt: skip
    out.append(
        f"Full-closed (a scale on the table) the loop sees the gap, and at {bl.RATE_HZ / 1e3:g} kHz the mean RMS "
        "table error on the sines is " + ", ".join(f"{law.upper()} {ratio[law]:.2f}×" for law in laws) + " the "
        f"rigid axis' ({verdict}; best full-closed {best.upper()}, {mean(best, 'full-closed'):.2f} µm)."
    )
    if sec.circle:
        semi_c, full_c = sec.circle["semi-closed"], sec.circle["full-closed"]
        out.append(
            f"On the circle the ball bar reads x backlash {semi_c['x backlash']:.2f} µm semi-closed (injected "
            f"{b_um:g} µm, y rigid: {semi_c['y backlash']:.2f} µm) and {full_c['x backlash']:.2f} µm full-closed: "
            f"the scale removes the step; G(b) goes {semi_c['G(b)']:.1f} → {full_c['G(b)']:.1f} µm."
        )
    return out


def backlash_block(sec: BacklashSection) -> Section:
    """The section: how it was run, the table of runs, the circle's lost motion, the findings."""
    out = Section("Backlash and lost motion (§2.1, §7)", "backlash")
    c = bl.COUPLING
    out.add(Paragraph(
        f"The two-mass axis of doc/backlash.md: a deadband of {c.backlash * 1e6:g} µm between nut and table, "
        f"axial stiffness {c.stiffness:.3g} N/m, contact damping {c.damping:.3g} N·s/m; each law on the "
        f"chapter's four scenarios at {bl.RATE_HZ / 1e3:g} kHz offline (ballscrew_ros.loop.sim, which the ROS "
        "graph reproduces bit for bit with the plant's backlash and the controller's feedback parameters), "
        "rigid, semi-closed (fed back from the screw's encoder) and full-closed (from a scale on the table). "
        "Errors are the table's, x_t − x_r, what the work sees."
    ))  # fmt: skip
    body = [[r.controller, r.scenario, r.case, *(r.figures[k] for k in bl.FIGURES[:3]), r.screw_rms_um,
             r.figures["chatter"]] for r in sec.runs]  # fmt: skip
    out.add(Table(HEADER, body, "metrics"))
    if sec.circle:
        out.add(Paragraph(
            f"The §7 circle, R = {bl.CIRCLE_RADIUS_MM:g} mm at {bl.CIRCLE_HZ:g} Hz, CW and CCW, "
            f"{bl.CIRCLE_LAW.upper()} at {bl.CIRCLE_RATE_HZ / 1e3:g} kHz, backlash on x only, table guides "
            f"c_t = {bl.GUIDES:g} N·s/m; backlash and lateral play per axis by "
            "ballscrew_ros.analysis.dbb.backlash."
        ))  # fmt: skip
        keys = list(next(iter(sec.circle.values())))
        rows = [[case, *(v[k] for k in keys)] for case, v in sec.circle.items()]
        out.add(Table(["case", *(f"{k} (µm)" for k in keys)], rows, "metrics"))
    return out.add(*(Paragraph(p) for p in findings(sec)))

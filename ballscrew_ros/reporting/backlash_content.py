"""The report's "backlash and lost motion" section (:func:`backlash_block`): the laws on the four scenarios, rigid,
semi- and full-closed with a deadband (:mod:`ballscrew_ros.studies.backlash`), the §7 circle's backlash and lateral
play per axis, and what the laws can and cannot compensate, every figure taken from the runs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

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
    """What the laws can and cannot compensate, in sentences built from the figures."""
    runs, b_um = sec.runs, bl.BACKLASH * 1e6
    laws = list(dict.fromkeys(r.controller for r in runs))
    tail = {c: {law: _figure(runs, law, SMALL_SINE, c, "steady_state_abs_error_um") for law in laws}
            for c in bl.CASES}  # fmt: skip
    screw = {c: np.mean([r.screw_rms_um for r in runs if r.case == c]) for c in ("rigid", "semi-closed")}
    semi = ", ".join(f"{law.upper()} {tail['rigid'][law]:.2f} → {tail['semi-closed'][law]:.2f}" for law in laws)
    out = [
        f"Semi-closed (encoder on the screw) no law sees the {b_um:g} µm gap: the screw tracks as on the rigid "
        f"axis (mean RMS screw error {screw['rigid']:.2f} µm rigid, {screw['semi-closed']:.2f} µm with backlash) "
        f"while the table carries the lost motion; on the {SMALL_SINE} sine its tail mean |e| goes {semi} µm, "
        f"against b/2 = {b_um / 2:g} µm: what the law cannot measure it cannot compensate."
    ]
    rms = {c: {law: np.mean([r.figures["rms_error_um"] for r in runs if (r.controller, r.case) == (law, c)])
               for law in laws} for c in bl.CASES}  # fmt: skip
    ratio = {law: rms["full-closed"][law] / rms["rigid"][law] for law in laws}
    best = min(laws, key=lambda law: rms["full-closed"][law])
    out.append(
        "Full-closed (a scale on the table) puts the gap inside the loop: the mean RMS table error over the four "
        "scenarios is " + ", ".join(f"{law.upper()} {ratio[law]:.2g}×" for law in laws) + " the rigid axis', "
        f"the best full-closed being {best.upper()} ({rms['full-closed'][best]:.2f} µm): at "
        f"{bl.RATE_HZ / 1e3:g} kHz the laws' switching hunts across the deadband instead of closing it."
    )
    if sec.circle:
        semi_c, full_c = sec.circle["semi-closed"], sec.circle["full-closed"]
        out.append(
            f"On the circle the ball bar reads x backlash {semi_c['x backlash']:.2f} µm semi-closed (injected "
            f"{b_um:g} µm, y rigid: {semi_c['y backlash']:.2f} µm) and {full_c['x backlash']:.2f} µm full-closed: "
            f"the scale removes the step, at the price of G(b) {semi_c['G(b)']:.1f} → {full_c['G(b)']:.1f} µm."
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
            "ballscrew_ros.analysis.dbb_backlash."
        ))  # fmt: skip
        keys = list(next(iter(sec.circle.values())))
        rows = [[case, *(v[k] for k in keys)] for case, v in sec.circle.items()]
        out.add(Table(["case", *(f"{k} (µm)" for k in keys)], rows, "metrics"))
    return out.add(*(Paragraph(p) for p in findings(sec)))

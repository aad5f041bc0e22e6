"""The report's content: a :class:`~ballscrew_ros.reporting.assembly.Report` turned into the sections of a
:class:`~ballscrew_ros.reporting.document.Document` (:func:`build_document`). Every figure in a sentence comes
from the runs or from the constants of the code (thresholds, parameters, metric windows), never typed in."""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence

from ballscrew_ros.analysis import claims, metrics
from ballscrew_ros.control.registry import CONTROLLERS
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.reporting.assembly import Report
from ballscrew_ros.reporting.backlash_content import backlash_block
from ballscrew_ros.reporting.cells import fmt, format_figures
from ballscrew_ros.reporting.circle_content import circle_block
from ballscrew_ros.reporting.document import Document, Heading, Image, Note, Paragraph, Section, Table
from ballscrew_ros.reporting.drawing import contrast_png, figure_tasks, scenario_png
from ballscrew_ros.reporting.provenance import code_revision, parameters_section, revision_text
from ballscrew_ros.reporting.records import UM, RunRecord, paired_figures, run_order

TITLE = "ballscrew_ros — reproduction report"
NETWORKED_RATE_HZ = 1000.0
"""The control rate of the networked column (the ROS graph's loop)."""
NETWORKED = f"{NETWORKED_RATE_HZ / 1e3:g} kHz"
SETTLE_S = inspect.signature(metrics.summarize).parameters["settle"].default
TAIL_FRACTION = inspect.signature(metrics.summarize).parameters["tail_fraction"].default
METRIC_COLUMNS: tuple[tuple[str, str], ...] = (
    ("rms_error_um", "RMS e (µm)"),
    ("settled_max_error_um", f"max e after {SETTLE_S:g} s (µm)"),
    ("steady_state_abs_error_um", "tail mean |e| (µm)"),
    ("max_torque", "max |u| (N·m)"),
    ("rest_torque_mean", "tail mean u (N·m)"),
    ("chatter", "TV(u) (N·m/s)"),
    ("reversal_peak_um", "reversal peak (µm)"),
    ("reversal_decay_s", "reversal decay (s)"),
    ("amplitude_ratio", "amplitude ratio"),
)
KICK_N_M = 1e-9
"""A first-sample |Δu| (N·m) above this means the run started differently from the offline one."""
SHORT_RATIO = 0.99
"""A run shorter than this fraction of its scenario's full length makes the report a shortened one."""


def verdict_columns(report: Report) -> list[str]:
    """The labels of the claims table's verdict columns: near-continuous, networked and, when the networked runs
    were checked against it, the offline 1 kHz loop."""
    cols = [report.near_label, report.networked_label]
    return [*cols, f"offline {NETWORKED}"] if report.offline_table is not None else cols


def _listing(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def claims_section(report: Report) -> Section:
    """§6: the verdicts of every column (near-continuous, networked and the offline 1 kHz loop, when checked), how
    many of each, notes, what changes between the columns."""
    from ballscrew_ros.physics.params import TRUE

    near_lbl, net_lbl = report.near_label, report.networked_label
    rows = report.claim_rows()
    offline = all(r.offline is not None for r in rows)
    columns = verdict_columns(report)
    sec = Section("§6 claims: verdicts computed from the runs", "claims")
    sec.add(Paragraph(
        f"Each claim of §6 is judged by ballscrew_ros.analysis.claims.evaluate on the figures of the runs, in "
        f"{len(columns)} columns: {_listing(columns)}. Thresholds: 'zero' error < {claims.ZERO_ERROR_UM} µm "
        f"(the DBB resolution), 'zero' torque < {claims.ZERO_TORQUE} N·m "
        f"({claims.ZERO_TORQUE / TRUE.Fc * 100:g} % of F_C), decay < {claims.DECAY_S} s. A claim whose figures "
        f"are missing from the runs is '{claims.NOT_EVALUATED}', with the reason, never confirmed or refuted."
    ))  # fmt: skip
    header = ["claim", *(f"verdict: {c}" for c in columns[:2]), *(f"figures: {c}" for c in columns[:2])]
    body = [[r.claim, r.near.shown, r.networked.shown, format_figures(r.near.figures),
             format_figures(r.networked.figures)] for r in rows]  # fmt: skip
    if offline:
        header.insert(3, f"verdict: {columns[2]}")
        for r, line in zip(rows, body, strict=True):
            line.insert(3, r.offline.shown)  # type: ignore[union-attr]
    sec.add(Table(header, body, "claims"))
    per_column = [[r.near for r in rows], [r.networked for r in rows]]
    if offline:
        per_column.append([r.offline for r in rows])  # type: ignore[misc]
    counts = "; ".join(f"{label}: {claims.count([v.verdict for v in vs])}"
                       for label, vs in zip(columns, per_column, strict=True))  # fmt: skip
    sec.add(Paragraph(f"Verdicts of the {len(rows)} claims — {counts}."))
    if offline:
        sec.add(Paragraph(
            f"'offline {NETWORKED}' is ballscrew_ros.loop.sim at {NETWORKED} with the near-continuous runs' start "
            f"(sines on the reference, friction estimate included): where it agrees with {net_lbl}, the graph "
            "changed nothing; where it differs, the graph's run started or ran differently (see the check table "
            "below)."
        ))  # fmt: skip
    sec.add(*(Note(n) for n in report.notes))
    changed = [f"'{r.claim}'" for r in rows if r.near.verdict != r.networked.verdict]
    return sec.add(Paragraph(
        f"Verdicts that change between {near_lbl} and {net_lbl}: {'; '.join(changed) or 'none'}."
    ))  # fmt: skip


def shortened(records: Sequence[RunRecord]) -> str:
    """The banner of a shortened report: '' unless a run of ``records`` (the near-continuous ones: offline, no
    sample lost) spans less than its scenario's full length (``sim.SCENARIO_DURATIONS``), else how much shorter
    and what it leaves out."""
    from ballscrew_ros.loop.sim import SCENARIO_DURATIONS

    ratios = [(float(r.t[-1] - r.t[0]) + 1.0 / r.rate_hz) / SCENARIO_DURATIONS[r.scenario] for r in records
              if r.scenario in SCENARIO_DURATIONS and r.rate_hz > 0 and len(r.t)]  # fmt: skip
    if not ratios or min(ratios) >= SHORT_RATIO:
        return ""
    lo, hi = min(ratios), max(ratios)
    scale = f"×{lo:.3g}" if hi - lo <= 0.01 * hi else f"×{lo:.3g}–{hi:.3g}"
    full = ", ".join(f"{s} {d:g} s" for s, d in SCENARIO_DURATIONS.items())
    return (
        f"Shortened runs ({scale} the full length: {full}) — a test of the pipeline, not the chapter's "
        "reproduction. Figures that need the full run (the error after the settle window, the reversals) are "
        f"missing, and the claims that read them are '{claims.NOT_EVALUATED}'."
    )


def sampling_limits() -> str:
    """Why the networked rate cannot hold sub-µm control: the boundary layer, the inertia loop and break-away,
    computed from the SMC gains, Table 1 and the true Table 2 friction."""
    from ballscrew_ros.control.config import ControllerConfig
    from ballscrew_ros.control.friction import bound_torque
    from ballscrew_ros.physics.params import MECHANICS, TRUE

    T = 1.0 / NETWORKED_RATE_HZ
    cfg = ControllerConfig.for_controller("smc")
    K = bound_torque(0.0, cfg.bound_params) + cfg.eta_torque  # the gain at rest (N·m)
    t_relay = 2.0 * cfg.phi * cfg.law_inertia / K  # T·K/(J·φ) < 2
    slip = MECHANICS.l_p * (TRUE.Fs - TRUE.Fc) / MECHANICS.J * T**2 / 2.0  # free travel in one sample (m)
    return (
        f"At {NETWORKED} a boundary layer is a relay unless T·K/φ < 2 (needs T < {t_relay * 1e6:.0f} µs for "
        f"φ = {cfg.phi:g}), a sampled inertia loop tolerates at most 2J/T = {2 * MECHANICS.J / T:.2f} N·m·s/rad "
        f"of velocity gain, and after break-away the table moves ≈ {slip * UM:.1f} µm within one {T * 1e3:g} ms "
        "sample, so sub-µm stick–slip control is out of reach (doc/control_design.md)."
    )


def _ratio(a: float, b: float) -> float:
    return b / a if a else math.nan


def contrast_section(report: Report) -> Section:
    """Near-continuous against networked: RMS error and TV(u) per run, the bar chart, the ROS-vs-offline checks."""
    near_lbl, net_lbl = report.near_label, report.networked_label
    sec = Section(f"Near-continuous vs {NETWORKED} networked", "contrast")
    sec.add(Paragraph(
        "Same plant, same laws and gains; only the control sample period differs. " + sampling_limits()
    ))  # fmt: skip
    header = ["controller", "scenario", f"RMS e µm ({near_lbl})", f"RMS e µm ({net_lbl})", "ratio",
              f"TV(u) ({near_lbl})", f"TV(u) ({net_lbl})", "ratio"]  # fmt: skip
    body = [
        [c, s, *(v for k in ("rms_error_um", "chatter") for v in (a[k], b[k], _ratio(a[k], b[k])))]
        for c, s, a, b in paired_figures(*report.figure_tables())
    ]
    sec.add(Table(header, body))
    sec.add(Image("contrast.png", contrast_png(report), f"RMS error and TV(u), near-continuous vs {NETWORKED}"))
    checked = [r for r in sorted(report.networked, key=run_order) if r.checks]
    if checked:
        sec.add(Paragraph(
            f"The {net_lbl} runs against the offline {NETWORKED} loop of the same law and scenario "
            "(ballscrew_ros.loop.sim, the same Controller.compute and plant.step calls): in lockstep the graph "
            "must reproduce it exactly; a difference is transport (realtime) or a different start (first-sample "
            "torque)."
        ))  # fmt: skip
        header = ["controller", "scenario", "samples", "of", "max |Δx| µm", "max |Δu| N·m", "|Δu| at t = 0 N·m"]
        keys = ("samples", "expected", "max_dx_um", "max_du", "first_du")
        sec.add(Table(header, [[r.controller, r.scenario, *(r.checks.get(k) for k in keys)] for r in checked]))
        sec.add(Paragraph(check_summary(checked)))
    return sec


def check_summary(checked: Sequence[RunRecord]) -> str:
    """One sentence on the ROS-vs-offline checks: exact runs, runs that differ from t = 0, lost samples."""
    exact = [r for r in checked if r.checks.get("max_dx_um") == 0.0 and r.checks.get("max_du") == 0.0]
    kicked = [r for r in checked if r.checks.get("first_du", 0.0) > KICK_N_M]
    lost = sum(max(int(r.checks.get("expected", 0)) - int(r.checks.get("samples", 0)), 0) for r in checked)
    text = f"{len(exact)} of {len(checked)} runs reproduce the offline {NETWORKED} loop exactly"
    if kicked:
        worst = max(r.checks["first_du"] for r in kicked)
        kinds = sorted({r.scenario for r in kicked})
        text += (
            f"; {len(kicked)} ({', '.join(kinds)}) differ already in the first command (up to {fmt(worst)} N·m): "
            "their start differs from the offline run's (the offline sines start the friction estimate ẑ on the "
            "reference's steady state, sim.simulate(start_on_reference=True))"
        )
    return text + f"; {lost} samples missing from the bags (not recorded)."


def figures_section(report: Report) -> Section:
    """Figs 11–14 of both columns (rendered here unless ``report.png_cache`` has them)."""
    sec = Section("Figures 11–14: error (µm) and control input (N·m) per controller", "figures")
    for name, rs, title in figure_tasks(report):
        png = report.png_cache.get(name) or scenario_png(rs, title)
        sec.add(Image(name, png, title.replace(" — ", ", ")))
    return sec


def metrics_section(report: Report) -> Section:
    """Every run's figures of merit, one table per column."""
    sec = Section("Metrics", "metrics")
    sec.add(Paragraph(
        f"ballscrew_ros.analysis.metrics.summarize on every run. 'max e after {SETTLE_S:g} s' leaves out the raw "
        f"step's initial jump; 'tail' is the last {TAIL_FRACTION * 100:g} % of the run; TV(u) is the total "
        "variation of the input per second (chatter); reversal figures need a reversal with a full window after "
        "it."
    ))  # fmt: skip
    header = ["controller", "scenario", *(h for _, h in METRIC_COLUMNS)]
    for label, recs in ((report.near_label, report.near), (report.networked_label, report.networked)):
        body = [[r.controller, r.scenario, *(r.figures.get(k, math.nan) for k, _ in METRIC_COLUMNS)]
                for r in sorted(recs, key=run_order)]  # fmt: skip
        sec.add(Heading(label), Table(header, body, "metrics"))
    return sec


def subtitle(report: Report) -> str:
    """The page's subtitle: what was run and the verdict columns."""
    columns = " | ".join(verdict_columns(report))
    return f"{len(CONTROLLERS)} controllers × {len(SCENARIOS)} scenarios of the chapter; columns: {columns}"


def build_document(report: Report) -> Document:
    """The report's sections: §6 claims, the contrast, Figs 11–14, metrics, the §7 circle and backlash (if run),
    parameters; the shortened-run banner (:func:`shortened`) and the code's git commit
    (``report.revision``, else :func:`~ballscrew_ros.reporting.provenance.code_revision`)."""
    sections = [claims_section(report), contrast_section(report), figures_section(report), metrics_section(report)]
    if report.circle is not None:
        sections.append(circle_block(report.circle))
    if report.backlash is not None:
        sections.append(backlash_block(report.backlash))
    revision = report.revision if report.revision is not None else code_revision()
    sections.append(parameters_section(report.settings, report.timings, report.processes, revision))
    banner = shortened(report.near or report.networked)
    return Document(TITLE, subtitle(report), sections, banner, f"Code: ballscrew_ros {revision_text(revision)}")

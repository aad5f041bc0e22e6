"""The reproduction report (issue 6): gathered runs → tables → a self-contained HTML page and a Markdown file.

Pure Python + numpy + matplotlib (Agg); no ROS. The runs come from the offline simulator
(:func:`record_from_sim`) or from recorded bags (:func:`record_from_bag`); either way every figure of merit is
:func:`ballscrew_ros.analysis.metrics.summarize` and every §6 verdict is
:func:`ballscrew_ros.analysis.claims.evaluate`, never typed in. Two columns are compared throughout:
*near-continuous* (the offline loop at ≥ 100 kHz control rate, standing in for the chapter's Simulink runs) and
*networked* (the 1 kHz loop, normally the recorded ROS graph). The §7 two-axis circular test is summarised from
:mod:`ballscrew_ros.analysis.iso230_4` results (:func:`circle_section`). Errors in µm of table travel, torques in
N·m.
"""

from __future__ import annotations

import base64
import html
import io
import math
import platform
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from string import Template
from typing import Any

import numpy as np

from ballscrew_ros.analysis import claims
from ballscrew_ros.analysis.iso230_4 import BidirectionalTest, RadiusShrink, radius_shrink
from ballscrew_ros.loop.trajectory import SCENARIOS

UM = 1e6
CONTROLLERS = ("smc", "csmc", "fsmc")
SCENARIO_TITLES = {
    "step_1mm": "Fig 11 — step 1 mm",
    "sine_0.01mm": "Fig 12 — 0.01 sin t mm",
    "sine_5mm": "Fig 13 — 5 sin t mm",
    "sine_1mm_1hz": "Fig 14 — sin 2πt mm",
}
METRIC_COLUMNS: tuple[tuple[str, str], ...] = (
    ("rms_error_um", "RMS e (µm)"),
    ("settled_max_error_um", "max e after 0.2 s (µm)"),
    ("steady_state_abs_error_um", "tail mean |e| (µm)"),
    ("max_torque", "max |u| (N·m)"),
    ("rest_torque_mean", "tail mean u (N·m)"),
    ("chatter", "TV(u) (N·m/s)"),
    ("reversal_peak_um", "reversal peak (µm)"),
    ("reversal_decay_s", "reversal decay (s)"),
    ("amplitude_ratio", "amplitude ratio"),
)
PACKAGES = (
    "numpy",
    "scipy",
    "numba",
    "matplotlib",
    "scikit-fuzzy",
    "rosbags",
    "mcap",
    "mcap-ros2-support",
    "rclpy",
)
TEMPLATES = Path(__file__).with_name("templates")


# ----------------------------------------------------------------------------------------------- the runs
@dataclass(frozen=True, eq=False)
class RunRecord:
    """One closed-loop run, whatever produced it: samples ``t`` (s), tracking error ``error_m`` = x − x_r (m),
    control input ``torque`` (N·m), travel ``x`` and ``x_r`` (m), reference speed ``omega_r`` (rad/s), and its
    figures of merit (:func:`ballscrew_ros.analysis.metrics.summarize`). Duck-types the
    :class:`ballscrew_ros.bag.Run` attributes that :func:`ballscrew_ros.analysis.plots.plot_runs` reads."""

    controller: str
    scenario: str
    source: str
    rate_hz: float
    t: np.ndarray
    error_m: np.ndarray
    torque: np.ndarray
    x: np.ndarray
    x_r: np.ndarray
    omega_r: np.ndarray
    figures: dict[str, Any]
    reference: dict[str, Any] = field(default_factory=dict)
    path: str | None = None
    checks: dict[str, Any] = field(default_factory=dict)


def record_from_sim(result: Any, scenario: str, source: str = "offline") -> RunRecord:
    """A :class:`RunRecord` of a :class:`ballscrew_ros.loop.sim.SimResult` (figures by
    ``sim.scenario_figures``)."""
    from ballscrew_ros.loop.sim import scenario_figures

    return RunRecord(
        controller=result.controller,
        scenario=scenario,
        source=source,
        rate_hz=float(result.rate_hz),
        t=result.t,
        error_m=result.error_travel,
        torque=result.torque,
        x=result.x,
        x_r=result.x_reference,
        omega_r=result.reference_omega,
        figures=scenario_figures(result),
        reference=dict(result.reference_description),
    )


def record_from_bag(
    run: Any, source: str = "ROS graph", scenario: str | None = None, until: float | None = None
) -> RunRecord:
    """A :class:`RunRecord` of a :class:`ballscrew_ros.bag.Run`: :func:`ballscrew_ros.analysis.metrics.summarize`
    (plus the amplitude ratio of a sine), as ``bag.figures.run_figures`` computes them, on the rows with error and
    torque.

    ``until`` (s) keeps only samples t < until: the n = duration/T samples an offline run of that duration has
    (a lockstep graph also answers the final state t = n·T). ``scenario`` names the run and supplies the
    reference when the bag lost its run description.
    """
    from ballscrew_ros.analysis import metrics
    from ballscrew_ros.bag import BagError
    from ballscrew_ros.bag.figures import reference_description, scenario_name

    e, u, v = run.error_m, run.torque, run.omega_r
    ok = np.isfinite(e) & np.isfinite(u) & np.isfinite(v)
    if until is not None:
        ok &= run.t < until
    if ok.sum() < 2:
        raise BagError(f"{run.path}: fewer than 2 samples with error and torque")
    t = run.t[ok]
    figures: dict[str, Any] = metrics.summarize(t, e[ok], u[ok], v[ok])
    ref = reference_description(run)
    if not ref and scenario in SCENARIOS:  # the bag lost its run description: the caller knows the reference
        ref = SCENARIOS[scenario].describe()
    if ref.get("type") == "sine" and "frequency_hz" in ref:
        figures["amplitude_ratio"] = metrics.amplitude_ratio(t, run.x[ok], run.x_r[ok], float(ref["frequency_hz"]))
    figures["samples"] = int(ok.sum())
    return RunRecord(
        controller=run.controller,
        scenario=scenario or scenario_name(run),
        source=source,
        rate_hz=1.0 / run.dt,
        t=t,
        error_m=e[ok],
        torque=u[ok],
        x=run.x[ok],
        x_r=run.x_r[ok],
        omega_r=v[ok],
        figures=figures,
        reference=ref,
        path=str(run.path),
    )


def figures_table(records: Iterable[RunRecord]) -> dict[str, dict[str, dict[str, Any]]]:
    """``table[controller][scenario]`` = figures, the input of :func:`ballscrew_ros.analysis.claims.evaluate`.

    Raises ValueError on two runs of the same controller and scenario.
    """
    table: dict[str, dict[str, dict[str, Any]]] = {}
    for r in records:
        row = table.setdefault(r.controller, {})
        if r.scenario in row:
            raise ValueError(f"two runs of {r.controller} on {r.scenario}")
        row[r.scenario] = r.figures
    return table


# ------------------------------------------------------------------------------------------ the §7 circle
@dataclass(frozen=True)
class CircleVerdict:
    """One §7 statement per controller: ``verdict`` (confirmed / partly / refuted) and the figures behind it."""

    key: str
    statement: str
    per_controller: dict[str, str]
    verdict: str
    figures: dict[str, Any]


@dataclass(frozen=True)
class CircleSection:
    """§7 two-axis circular test: ``tests[controller][feed index]`` (ascending feed), the shrink of the mean
    radius with feed per controller and direction, the verdicts and the polar plots (PNG bytes per feed)."""

    radius: float
    frequencies_hz: tuple[float, ...]
    rate_hz: float
    source: str
    tests: dict[str, list[BidirectionalTest]]
    shrink: dict[str, dict[str, RadiusShrink]]
    verdicts: list[CircleVerdict]
    polar_png: list[bytes]
    checks: list[dict[str, Any]] = field(default_factory=list)
    """Per recorded circle: the bag against the offline loop (``controller``, ``circle``, ``samples``,
    ``max_dx_um``, ``max_dy_um``, ``same_figures``)."""


def _grade(flags: Sequence[bool]) -> str:
    held = sum(bool(f) for f in flags)
    if held == 0:
        return "refuted"
    return "confirmed" if held == len(flags) else "partly"


def circle_verdicts(
    tests: Mapping[str, Sequence[BidirectionalTest]], shrink: Mapping[str, Mapping[str, RadiusShrink]]
) -> list[CircleVerdict]:
    """The chapter's §7 statements, judged on the simulated circles.

    *Reversal peaks from stick motion*: at every axis reversal (4 per turn, CW and CCW, every feed) the path shows
    a spike — outward height or inward dip — of at least the DBB resolution (0.1 µm, §7.1), and the largest |ΔR|
    of the turn lies in a reversal zone (within ±10° of 0/90/180/270°). *Radius shrinks as feed rises*: the mean
    radius deviation falls strictly with feed (Fig 21), both directions.
    """
    resolution = claims.ZERO_ERROR_UM / UM
    per: dict[str, str] = {}
    figs: dict[str, Any] = {}
    for c, ts in tests.items():
        flags = []
        fc: dict[str, Any] = {}
        for t in ts:
            for run in (t.cw, t.ccw):
                sizes = [max(sp.height, -sp.depth) for sp in run.spikes]
                k = int(np.argmax(np.abs(run.deviation)))
                ang = math.degrees(float(run.angles[k])) % 90.0
                in_zone = min(ang, 90.0 - ang) <= 10.0
                flags.append(bool(sizes) and min(sizes) >= resolution and in_zone)
                fc[f"{run.feed * 6e4:.0f} mm/min {run.direction}"] = {
                    "min_spike_um": min(sizes) * UM if sizes else math.nan,
                    "max_spike_um": max(sizes) * UM if sizes else math.nan,
                    "peak_at_reversal": in_zone,
                }
        per[c] = _grade(flags)
        figs[c] = fc
    out = [
        CircleVerdict(
            "reversal_peaks",
            "reversal peaks from stick motion at the axis reversals (0°, 90°, 180°, 270°)",
            per,
            _grade([v == "confirmed" for v in per.values()]) if "partly" not in per.values() else "partly",
            figs,
        )
    ]
    per, figs = {}, {}
    for c, by_dir in shrink.items():
        per[c] = _grade([s.shrinks for s in by_dir.values()])
        figs[c] = {
            d: {f"{f * 6e4:.0f} mm/min": dev * UM for f, dev in zip(s.feeds, s.radius_deviations, strict=True)}
            for d, s in by_dir.items()
        }
    grades = set(per.values())
    overall = grades.pop() if len(grades) == 1 else "partly"
    out.append(CircleVerdict("radius_shrink", "the circle's radius shrinks as the feed rises", per, overall, figs))
    return out


def _by_feed(tests: Mapping[str, Sequence[BidirectionalTest]]) -> dict[str, list[BidirectionalTest]]:
    """``tests[controller]`` sorted by feed; ValueError unless every controller has the same number (>= 1)."""
    if not tests:
        raise ValueError("circle_section needs at least one controller")
    counts = {len(ts) for ts in tests.values()}
    if len(counts) != 1 or counts == {0}:
        raise ValueError(f"every controller needs the same number (>= 1) of feeds, got {counts}")
    return {c: sorted(ts, key=lambda t: t.cw.feed) for c, ts in tests.items()}


def polar_tasks(
    tests: Mapping[str, Sequence[BidirectionalTest]], source: str, scale_um: float | None = None
) -> list[tuple[dict[str, BidirectionalTest], str, float | None]]:
    """(panels, title, scale) of every polar plot of :func:`circle_section`: one per feed, one panel per
    controller. Each is :func:`render_polar`; a caller may render them in parallel and pass the PNGs on."""
    ordered = _by_feed(tests)
    first = next(iter(ordered.values()))
    return [
        (
            {c.upper(): ts[i] for c, ts in ordered.items()},
            f"ΔR(φ), R = {t0.cw.nominal_radius * 1e3:g} mm, {t0.cw.feed * 6e4:.0f} mm/min, {source}",
            scale_um,
        )
        for i, t0 in enumerate(first)
    ]


def render_polar(task: tuple[dict[str, BidirectionalTest], str, float | None]) -> bytes:
    """PNG of one :func:`polar_tasks` entry (module-level, so worker processes can run it)."""
    from ballscrew_ros.analysis.dbb_plot import dbb_png

    panels, title, scale_um = task
    return dbb_png(panels, title=title, scale_um=scale_um)


def circle_section(
    tests: Mapping[str, Sequence[BidirectionalTest]],
    rate_hz: float,
    source: str,
    scale_um: float | None = None,
    checks: Sequence[dict[str, Any]] = (),
    polar_png: Sequence[bytes] | None = None,
) -> CircleSection:
    """Shrink, verdicts and polar plots (one PNG per feed, one panel per controller) of ``tests[controller]`` =
    one :class:`BidirectionalTest` per feed (the same radius and feeds for every controller). ``polar_png``:
    the plots already rendered (:func:`polar_tasks` of the same tests, source and scale, in order)."""
    ordered = _by_feed(tests)
    first = next(iter(ordered.values()))
    shrink: dict[str, dict[str, RadiusShrink]] = {}
    if len(first) >= 2:
        shrink = {
            c: {d: radius_shrink([getattr(t, d) for t in ts]) for d in ("cw", "ccw")} for c, ts in ordered.items()
        }
    if polar_png is None:
        polar_png = [render_polar(task) for task in polar_tasks(ordered, source, scale_um)]
    elif len(polar_png) != len(first):
        raise ValueError(f"{len(polar_png)} polar plots given for {len(first)} feeds")
    return CircleSection(
        radius=first[0].cw.nominal_radius,
        frequencies_hz=tuple(t.cw.angular_rate / (2 * math.pi) for t in first),
        rate_hz=float(rate_hz),
        source=source,
        tests=ordered,
        shrink=shrink,
        verdicts=circle_verdicts(ordered, shrink),
        polar_png=list(polar_png),
        checks=list(checks),
    )


# ------------------------------------------------------------------------------------------- the report
@dataclass(frozen=True)
class ClaimRow:
    """One §6 claim with its verdict and figures in both columns."""

    key: str
    claim: str
    near: claims.Verdict
    networked: claims.Verdict
    offline: claims.Verdict | None = None


@dataclass
class Report:
    """Everything the report shows. ``near`` and ``networked`` are the runs of the two columns."""

    near: list[RunRecord]
    networked: list[RunRecord]
    near_label: str
    networked_label: str
    settings: dict[str, Any] = field(default_factory=dict)
    circle: CircleSection | None = None
    timings: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    png_cache: dict[str, bytes] = field(default_factory=dict)

    @property
    def near_table(self) -> dict[str, dict[str, dict[str, Any]]]:
        return figures_table(self.near)

    @property
    def networked_table(self) -> dict[str, dict[str, dict[str, Any]]]:
        return figures_table(self.networked)

    @property
    def offline_table(self) -> dict[str, dict[str, dict[str, Any]]] | None:
        """Figures of the offline 1 kHz loop each networked run was checked against (None if not all were)."""
        if not self.networked or not all("offline_figures" in r.checks for r in self.networked):
            return None
        table: dict[str, dict[str, dict[str, Any]]] = {}
        for r in self.networked:
            table.setdefault(r.controller, {})[r.scenario] = r.checks["offline_figures"]
        return table

    def claim_rows(self) -> list[ClaimRow]:
        """The §6 verdicts of both columns, side by side (ValueError if a column lacks a run), plus those of the
        offline 1 kHz loop when the networked runs were checked against it."""
        near = claims.evaluate(self.near_table)
        net = claims.evaluate(self.networked_table)
        off_table = self.offline_table
        off = claims.evaluate(off_table) if off_table is not None else [None] * len(near)
        return [ClaimRow(a.key, a.claim, a, b, c) for a, b, c in zip(near, net, off, strict=True)]


def parameters() -> dict[str, Any]:
    """Tables 1–2, the §6 gains and the controller options (fuzzy MFs, scales, reading) the runs use."""
    from ballscrew_ros.control.config import CHAPTER_GAINS, ControllerConfig
    from ballscrew_ros.physics.params import BOUND, MECHANICS, NOMINAL, TRUE

    cfg = ControllerConfig()
    return {
        "mechanics": {"J_rot": MECHANICS.J_rot, "m": MECHANICS.m, "l_p": MECHANICS.l_p, "J": MECHANICS.J},
        "friction": {"true": TRUE.as_dict(), "nominal (hat)": NOMINAL.as_dict(), "bound (tilde)": BOUND.as_dict()},
        "gains": CHAPTER_GAINS,
        "options": {
            k: v
            for k, v in cfg.as_dict().items()
            if k not in ("lam", "eta", "phi", "dt", "fuzzy_input_mf", "fuzzy_output_mf")
        },
        "fuzzy_input_mf": dict(zip(("N", "Z", "P"), cfg.fuzzy_input_mf, strict=True)),
        "fuzzy_output_mf": dict(zip(("NB", "NS", "ZO", "PS", "PB"), cfg.fuzzy_output_mf, strict=True)),
    }


def software_versions() -> dict[str, str]:
    """Python, platform, this package and the libraries the runs used (``importlib.metadata``, no imports)."""
    from ballscrew_ros import __version__

    out = {"ballscrew_ros": __version__, "python": sys.version.split()[0], "platform": platform.platform()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


# --------------------------------------------------------------------------------------------- formatting
def fmt(value: Any) -> str:
    """A figure for a table cell: 3–4 significant digits, '–' for NaN/None."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "–"
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        if v == 0.0:
            return "0"
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.2e}"
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(fmt(v) for v in value) + ")"
    return str(value)


def format_figures(figs: Mapping[str, Any]) -> str:
    """Nested verdict figures as one line: ``key: a=1, b=2; key2: …``."""
    parts = []
    for k, v in figs.items():
        if isinstance(v, Mapping):
            inner = format_figures(v)
            parts.append(f"{k}: [{inner}]" if any(isinstance(x, Mapping) for x in v.values()) else f"{k}: {inner}")
        else:
            parts.append(f"{k}={fmt(v)}")
    return "; ".join(parts) if any(isinstance(v, Mapping) for v in figs.values()) else ", ".join(parts)


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def scenario_png(records: Sequence[RunRecord], title: str) -> bytes:
    """Figs 11–14 layout (:func:`ballscrew_ros.analysis.plots.plot_runs`) of one scenario's runs, as PNG bytes."""
    import tempfile

    from ballscrew_ros.analysis.plots import plot_runs

    ordered = sorted(records, key=lambda r: CONTROLLERS.index(r.controller) if r.controller in CONTROLLERS else 9)
    with tempfile.TemporaryDirectory() as tmp:
        path = plot_runs(ordered, Path(tmp) / "fig.png", width_px=1100, height_px=230 * len(ordered), title=title)  # type: ignore[arg-type]
        return path.read_bytes()


def figure_tasks(report: Report) -> list[tuple[str, list[RunRecord], str]]:
    """(file name, runs, title) of every Figs 11–14 plot: per scenario, networked then near-continuous.

    Each is :func:`scenario_png` of its runs; a caller may render them in parallel into ``report.png_cache``.
    """
    out = []
    for s, title in SCENARIO_TITLES.items():
        for tag, label, recs in (("net", report.networked_label, report.networked),
                                 ("near", report.near_label, report.near)):  # fmt: skip
            rs = [r for r in recs if r.scenario == s]
            if rs:
                out.append((f"{s}_{tag}.png", rs, f"{title} — {label}"))
    return out


def render_task(task: tuple[str, list[RunRecord], str]) -> tuple[str, bytes]:
    """``(name, PNG)`` of one :func:`figure_tasks` entry (module-level, so worker processes can run it)."""
    name, runs, title = task
    return name, scenario_png(runs, title)


def contrast_png(report: Report) -> bytes:
    """Bar chart (log scale): RMS error and TV(u) of every run, near-continuous beside networked."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    near, net = report.near_table, report.networked_table
    labels, rows = [], []
    for s in SCENARIOS:
        for c in CONTROLLERS:
            if s in near.get(c, {}) and s in net.get(c, {}):
                labels.append(f"{c.upper()}\n{s.replace('sine_', '').replace('_', ' ')}")
                rows.append((near[c][s], net[c][s]))
    fig = Figure(figsize=(11, 6.2), dpi=100, layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    x = np.arange(len(labels))
    for ax, key, ylabel in (
        (axes[0], "rms_error_um", "RMS error (µm)"),
        (axes[1], "chatter", "TV(u) (N·m/s)"),
    ):
        a = np.array([max(float(r[0][key]), 1e-9) for r in rows])
        b = np.array([max(float(r[1][key]), 1e-9) for r in rows])
        ax.bar(x - 0.2, a, 0.4, label=report.near_label, color="tab:green")
        ax.bar(x + 0.2, b, 0.4, label=report.networked_label, color="tab:purple")
        ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", lw=0.3, which="both")
        ax.legend(fontsize=8)
    axes[1].set_xticks(x, labels, fontsize=7)
    fig.suptitle("Near-continuous vs 1 kHz networked: the same laws, the same plant, only the sample rate differs")
    return _png(fig)


# ------------------------------------------------------------------------------------------------ writers
@dataclass
class _Section:
    title: str
    anchor: str
    md: list[str] = field(default_factory=list)
    html: list[str] = field(default_factory=list)


def _md_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return [*out, ""]


def _html_table(header: Sequence[str], rows: Iterable[Sequence[str]], cls: str = "") -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = []
    for r in rows:
        cells = []
        for c in r:
            text = str(c)
            klass = f' class="v-{text}"' if text in ("confirmed", "partly", "refuted") else ""
            cells.append(f"<td{klass}>{html.escape(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{"".join(body)}</tbody></table>'


def _img(section: _Section, images: dict[str, bytes], name: str, data: bytes, alt: str) -> None:
    images[name] = data
    section.md += [f"![{alt}](figures/{name})", ""]
    b64 = base64.b64encode(data).decode("ascii")
    section.html.append(
        f'<figure><img src="data:image/png;base64,{b64}" alt="{html.escape(alt)}" data-name="{name}">'
        f"<figcaption>{html.escape(alt)}</figcaption></figure>"
    )


def _para(section: _Section, text: str) -> None:
    section.md += [text, ""]
    section.html.append(f"<p>{html.escape(text)}</p>")


def build_sections(report: Report) -> tuple[list[_Section], dict[str, bytes]]:
    """The report's sections (Markdown and HTML bodies) and its images (file name → PNG bytes)."""
    images: dict[str, bytes] = {}
    sections: list[_Section] = []
    near_lbl, net_lbl = report.near_label, report.networked_label

    # --- summary / claims
    sec = _Section("§6 claims: verdicts computed from the runs", "claims")
    rows = report.claim_rows()
    _para(
        sec,
        f"Each claim of §6 is judged by ballscrew_ros.analysis.claims.evaluate on the figures of the runs, in two "
        f"columns: {near_lbl} and {net_lbl}. Thresholds: 'zero' error < {claims.ZERO_ERROR_UM} µm (the DBB "
        f"resolution), 'zero' torque < {claims.ZERO_TORQUE} N·m (1 % of F_C), decay < {claims.DECAY_S} s.",
    )
    header = [
        "claim",
        f"verdict: {near_lbl}",
        f"verdict: {net_lbl}",
        f"figures: {near_lbl}",
        f"figures: {net_lbl}",
    ]
    body = [
        [
            r.claim,
            r.near.verdict,
            r.networked.verdict,
            format_figures(r.near.figures),
            format_figures(r.networked.figures),
        ]
        for r in rows
    ]
    if all(r.offline is not None for r in rows):
        header.insert(3, "verdict: offline 1 kHz")
        for r, line in zip(rows, body, strict=True):
            line.insert(3, r.offline.verdict)  # type: ignore[union-attr]
    sec.md += _md_table(header, body)
    sec.html.append(_html_table(header, body, "claims"))
    if all(r.offline is not None for r in rows):
        _para(
            sec,
            f"'offline 1 kHz' is ballscrew_ros.loop.sim at 1 kHz with the near-continuous runs' start (sines on "
            f"the reference, friction estimate included): where it agrees with {net_lbl}, the graph changed "
            "nothing; where it differs, the graph's run started or ran differently (see the check table below).",
        )
    for note in report.notes:
        _para(sec, f"Note: {note}")
    changed = [r.key for r in rows if r.near.verdict != r.networked.verdict]
    _para(sec, f"Verdicts that change between the columns: {', '.join(changed) if changed else 'none'}.")
    sections.append(sec)

    # --- near-continuous vs 1 kHz
    sec = _Section("Near-continuous vs 1 kHz networked", "contrast")
    _para(
        sec,
        "Same plant, same laws and gains; only the control sample period differs. At 1 kHz a boundary "
        "layer is a relay unless T·K/φ < 2 (needs T < 8 µs for φ = 0.1), a sampled inertia loop tolerates "
        "at most 2J/T = 0.74 N·m·s/rad of velocity gain, and after break-away the table moves ≈ 6.7 µm "
        "within one 1 ms sample, so sub-µm stick–slip control is out of reach (doc: numerics.md).",
    )
    near, net = report.near_table, report.networked_table
    header = [
        "controller",
        "scenario",
        f"RMS e µm ({near_lbl})",
        f"RMS e µm ({net_lbl})",
        "ratio",
        f"TV(u) ({near_lbl})",
        f"TV(u) ({net_lbl})",
        "ratio",
    ]
    body = []
    for c in CONTROLLERS:
        for s in SCENARIOS:
            if s in near.get(c, {}) and s in net.get(c, {}):
                a, b = near[c][s], net[c][s]
                body.append(
                    [
                        c,
                        s,
                        fmt(a["rms_error_um"]),
                        fmt(b["rms_error_um"]),
                        fmt(b["rms_error_um"] / a["rms_error_um"] if a["rms_error_um"] else math.nan),
                        fmt(a["chatter"]),
                        fmt(b["chatter"]),
                        fmt(b["chatter"] / a["chatter"] if a["chatter"] else math.nan),
                    ]
                )
    sec.md += _md_table(header, body)
    sec.html.append(_html_table(header, body))
    _img(sec, images, "contrast.png", contrast_png(report), "RMS error and TV(u), near-continuous vs 1 kHz")
    checked = [r for r in sorted(report.networked, key=_order) if r.checks]
    if checked:
        _para(
            sec,
            f"The {net_lbl} runs against the offline 1 kHz loop of the same law and scenario "
            "(ballscrew_ros.loop.sim, the same Controller.compute and plant.step calls): in lockstep the graph "
            "must reproduce it exactly; a difference is transport (realtime) or a different start (first-sample "
            "torque).",
        )
        header = ["controller", "scenario", "samples", "of", "max |Δx| µm", "max |Δu| N·m", "|Δu| at t = 0 N·m"]
        body = [
            [r.controller, r.scenario, fmt(r.checks.get("samples")), fmt(r.checks.get("expected")),
             fmt(r.checks.get("max_dx_um")), fmt(r.checks.get("max_du")), fmt(r.checks.get("first_du"))]
            for r in checked
        ]  # fmt: skip
        sec.md += _md_table(header, body)
        sec.html.append(_html_table(header, body))
        _para(sec, check_summary(checked))
    sections.append(sec)

    # --- figures 11-14
    sec = _Section("Figures 11–14: error (µm) and control input (N·m) per controller", "figures")
    for name, rs, title in figure_tasks(report):
        png = report.png_cache.get(name) or scenario_png(rs, title)
        _img(sec, images, name, png, title.replace(" — ", ", "))
    sections.append(sec)

    # --- metrics
    sec = _Section("Metrics", "metrics")
    _para(
        sec,
        "ballscrew_ros.analysis.metrics.summarize on every run. 'max e after 0.2 s' leaves out the raw step's "
        "initial jump; 'tail' is the last 20 % of the run; TV(u) is the total variation of the input per second "
        "(chatter); reversal figures need a reversal with a full window after it.",
    )
    for label, recs in ((near_lbl, report.near), (net_lbl, report.networked)):
        header = ["controller", "scenario", *(h for _, h in METRIC_COLUMNS)]
        body = [
            [r.controller, r.scenario, *(fmt(r.figures.get(k, math.nan)) for k, _ in METRIC_COLUMNS)]
            for r in sorted(recs, key=_order)
        ]
        sec.md += [f"**{label}**", "", *_md_table(header, body)]
        sec.html.append(f"<h3>{html.escape(label)}</h3>" + _html_table(header, body, "metrics"))
    sections.append(sec)

    # --- circle
    if report.circle is not None:
        sections.append(_circle_section(report.circle, images))

    # --- parameters and versions
    sec = _Section("Parameters and software", "parameters")
    p = parameters()
    m = p["mechanics"]
    rows_ = [
        ["J_rot (kg·m²)", fmt(m["J_rot"])],
        ["m (kg)", fmt(m["m"])],
        ["l_p (m/rad)", fmt(m["l_p"])],
        ["J = J_rot + m·l_p² (kg·m²)", fmt(m["J"])],
    ]
    sec.md += ["**Table 1** (mechanics)", "", *_md_table(["parameter", "value"], rows_)]
    sec.html.append("<h3>Table 1 (mechanics)</h3>" + _html_table(["parameter", "value"], rows_))
    names = list(next(iter(p["friction"].values())))
    header = ["preset", *names]
    body = [[k, *(fmt(v[n]) for n in names)] for k, v in p["friction"].items()]
    sec.md += ["**Table 2** (LuGre friction, SI: N·m/rad, N·m·s/rad, N·m, rad/s)", "", *_md_table(header, body)]
    sec.html.append("<h3>Table 2 (LuGre friction, SI)</h3>" + _html_table(header, body))
    body = [[c, *(fmt(g[k]) for k in ("lam", "eta", "phi"))] for c, g in p["gains"].items()]
    sec.md += ["**§6 gains**", "", *_md_table(["controller", "λ (1/s)", "η", "φ (rad/s)"], body)]
    sec.html.append("<h3>§6 gains</h3>" + _html_table(["controller", "λ (1/s)", "η", "φ (rad/s)"], body))
    body = [[k, fmt(v)] for k, v in p["options"].items()]
    body += [[f"input MF {k}", fmt(v)] for k, v in p["fuzzy_input_mf"].items()]
    body += [[f"output MF {k}", fmt(v)] for k, v in p["fuzzy_output_mf"].items()]
    sec.md += [
        "**Controller options and fuzzy MFs** (triangles on [−1, 1])",
        "",
        *_md_table(["option", "value"], body),
    ]
    sec.html.append("<h3>Controller options and fuzzy MFs</h3>" + _html_table(["option", "value"], body))
    body = [[k, fmt(v)] for k, v in report.settings.items()]
    sec.md += ["**Run settings**", "", *_md_table(["setting", "value"], body)]
    sec.html.append("<h3>Run settings</h3>" + _html_table(["setting", "value"], body))
    body = [[k, v] for k, v in software_versions().items()]
    sec.md += ["**Software**", "", *_md_table(["software", "version"], body)]
    sec.html.append("<h3>Software</h3>" + _html_table(["software", "version"], body))
    if report.timings:
        body = [[k, f"{v:.1f}"] for k, v in report.timings.items()]
        sec.md += ["**Wall time (s)**", "", *_md_table(["part", "s"], body)]
        sec.html.append("<h3>Wall time (s)</h3>" + _html_table(["part", "s"], body))
    sections.append(sec)
    return sections, images


def check_summary(checked: Sequence[RunRecord]) -> str:
    """One sentence on the ROS-vs-offline checks: exact runs, runs that differ from t = 0, lost samples."""
    exact = [r for r in checked if r.checks.get("max_dx_um") == 0.0 and r.checks.get("max_du") == 0.0]
    kicked = [r for r in checked if r.checks.get("first_du", 0.0) > 1e-9]
    lost = sum(max(int(r.checks.get("expected", 0)) - int(r.checks.get("samples", 0)), 0) for r in checked)
    text = f"{len(exact)} of {len(checked)} runs reproduce the offline 1 kHz loop exactly"
    if kicked:
        worst = max(r.checks["first_du"] for r in kicked)
        kinds = sorted({r.scenario for r in kicked})
        text += (
            f"; {len(kicked)} ({', '.join(kinds)}) differ already in the first command (up to {fmt(worst)} N·m): "
            "their start differs from the offline run's (the offline sines start the friction estimate ẑ on the "
            "reference's steady state, sim.simulate(start_on_reference=True))"
        )
    return text + f"; {lost} samples missing from the bags (not recorded)."


def _order(r: RunRecord) -> tuple[int, int]:
    c = CONTROLLERS.index(r.controller) if r.controller in CONTROLLERS else 9
    s = list(SCENARIOS).index(r.scenario) if r.scenario in SCENARIOS else 9
    return c, s


def _circle_section(circle: CircleSection, images: dict[str, bytes]) -> _Section:
    sec = _Section("§7 two-axis circular test (ISO 230-4, double ball bar)", "circle")
    feeds = ", ".join(f"{f * 2 * math.pi * circle.radius * 6e4:.0f}" for f in circle.frequencies_hz)
    _para(
        sec,
        f"Two independent axes (x, y: own plant and own controller each) track x = R cos ωt, y = ±R sin ωt, "
        f"R = {circle.radius * 1e3:g} mm, CW and CCW, feeds {feeds} mm/min, {circle.source}; after the run-in, "
        f"one analysed turn resampled at 0.2° (1800 points, §7.1).",
    )
    header = ["statement", *(c.upper() for c in circle.tests), "verdict", "figures"]
    body = [
        [v.statement, *(v.per_controller.get(c, "–") for c in circle.tests), v.verdict, format_figures(v.figures)]
        for v in circle.verdicts
    ]
    sec.md += _md_table(header, body)
    sec.html.append(_html_table(header, body, "claims"))
    header = [
        "controller",
        "feed mm/min",
        "G CW µm",
        "G CCW µm",
        "G(b) µm",
        "H µm",
        "mean ΔR CW µm",
        "mean ΔR CCW µm",
        "max spike µm",
        "lag y–x ms",
    ]
    body = []
    for c, ts in circle.tests.items():
        for t in ts:
            spikes = [max(sp.height, -sp.depth) for r in (t.cw, t.ccw) for sp in r.spikes]
            body.append(
                [
                    c,
                    f"{t.cw.feed * 6e4:.0f}",
                    fmt(t.cw.circular_deviation * UM),
                    fmt(t.ccw.circular_deviation * UM),
                    fmt(t.bidirectional_deviation * UM),
                    fmt(t.hysteresis * UM),
                    fmt(t.cw.mean_radius_deviation * UM),
                    fmt(t.ccw.mean_radius_deviation * UM),
                    fmt(max(spikes) * UM if spikes else math.nan),
                    fmt(t.lag * 1e3),
                ]
            )
    sec.md += _md_table(header, body)
    sec.html.append(_html_table(header, body, "metrics"))
    if circle.checks:
        _para(
            sec,
            "Each recorded circle (one bag per direction and feed, both axes) against the same circle run offline "
            "(ballscrew_ros.studies.circle.simulate_circle: two independent 1 kHz loops): in lockstep the graph "
            "must reproduce the path exactly, and with it every ISO 230-4 figure.",
        )
        header = ["controller", "circle", "samples", "max |Δx| µm", "max |Δy| µm", "same ISO 230-4 figures"]
        body = [
            [k["controller"], k["circle"], fmt(k["samples"]), fmt(k["max_dx_um"]), fmt(k["max_dy_um"]),
             "yes" if k["same_figures"] else "no"]
            for k in circle.checks
        ]  # fmt: skip
        sec.md += _md_table(header, body)
        sec.html.append(_html_table(header, body))
        exact = sum(1 for k in circle.checks if k["max_dx_um"] == 0.0 and k["max_dy_um"] == 0.0)
        _para(sec, f"{exact} of {len(circle.checks)} recorded circles equal the offline loop exactly.")
    for i, png in enumerate(circle.polar_png):
        f = circle.frequencies_hz[i] * 2 * math.pi * circle.radius * 6e4
        _img(sec, images, f"dbb_{i}.png", png, f"DBB polar plot, {f:.0f} mm/min, CW (blue) and CCW (red)")
    return sec


def write_report(report: Report, out_dir: str | Path) -> dict[str, Path]:
    """Write ``report.html`` (self-contained: PNGs embedded as base64), ``report.md`` and ``figures/*.png``."""
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    sections, images = build_sections(report)
    for name, data in images.items():
        (out / "figures" / name).write_bytes(data)
    title = "ballscrew_ros — reproduction report"
    md = [f"# {title}", "", "Contents: " + ", ".join(f"[{s.title}](#{s.anchor})" for s in sections), ""]
    for s in sections:
        md += [f'<a id="{s.anchor}"></a>', "", f"## {s.title}", "", *s.md]
    (out / "report.md").write_text("\n".join(md), encoding="utf8")
    toc = "".join(f'<li><a href="#{s.anchor}">{html.escape(s.title)}</a></li>' for s in sections)
    body = "".join(
        f'<section id="{s.anchor}"><h2>{html.escape(s.title)}</h2>{"".join(s.html)}</section>' for s in sections
    )
    page = Template((TEMPLATES / "report.html").read_text("utf8")).substitute(
        title=html.escape(title), toc=toc, body=body, subtitle=html.escape(_subtitle(report))
    )
    (out / "report.html").write_text(page, encoding="utf8")
    return {"html": out / "report.html", "markdown": out / "report.md", "figures": out / "figures"}


def _subtitle(report: Report) -> str:
    return (
        f"3 controllers × {len(SCENARIOS)} scenarios of the chapter; columns: {report.near_label} | "
        f"{report.networked_label}"
    )

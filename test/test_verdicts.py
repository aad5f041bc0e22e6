"""A claim without the data to judge it is 'not evaluated', with the reason, never confirmed or refuted: in the
claims module, in ``compare`` (stdout and --json), in the report (Markdown, HTML, metadata, stdout), with the
shortened-run banner and the code's git commit; and the Figs 11–14 helpers (envelope, settled inset)."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import subprocess
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from ballscrew_ros import reporting as rp
from ballscrew_ros.analysis import claims, plots
from ballscrew_ros.cli import compare
from ballscrew_ros.cli import report as report_cli
from ballscrew_ros.cli.output import to_json
from ballscrew_ros.control import CONTROLLERS
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.reporting import content
from ballscrew_ros.reporting.document import Document
from ballscrew_ros.reporting.provenance import revision_text
from ballscrew_ros.reporting.renderers import to_html, to_markdown
from ballscrew_ros.studies.scenarios import run_scenarios

pytestmark = pytest.mark.numeric

SCALE = 0.05
NEED_FULL_RUNS = ("step_ranking", "csmc_reversal_peaks", "fsmc_reversal_decay")
"""The claims that read a figure a ×0.05 run has not (settled error, reversal figures)."""
FIGURES = ("settled_max_error_um", "steady_state_abs_error_um", "rest_torque_mean", "rest_torque_std",
           "rms_error_um", "chatter", "reversal_peak_um", "reversal_decay_s", "amplitude_ratio")  # fmt: skip


def _values(figs: Any) -> list[Any]:
    if isinstance(figs, dict):
        return [x for v in figs.values() for x in _values(v)]
    return [figs]


def _synthetic() -> dict[str, dict[str, dict[str, Any]]]:
    """A complete table of finite figures (every claim can be judged)."""
    return {c: {s: dict.fromkeys(FIGURES, 1.0) for s in SCENARIOS} for c in CONTROLLERS}


@pytest.fixture(scope="module")
def short_table() -> dict[str, Any]:
    return run_scenarios(rate_hz=1000.0, time_scale=SCALE)


def test_shortened_runs_leave_claims_not_evaluated_with_the_reason(short_table: dict[str, Any]) -> None:
    verdicts = {v.key: v for v in claims.evaluate(short_table)}
    for key in NEED_FULL_RUNS:
        v = verdicts[key]
        assert v.verdict == claims.NOT_EVALUATED and not v.evaluated, (key, v.verdict)
        assert v.reason and v.shown == f"not evaluated ({v.reason})"
    assert verdicts["step_ranking"].reason == (
        "no settled_max_error_um for SMC, CSMC, FSMC on step_1mm: the run is not longer than the 0.2 s settle "
        "window"
    )
    peaks = verdicts["csmc_reversal_peaks"].reason
    assert "no reversal_peak_um for CSMC on sine_0.01mm, sine_5mm, sine_1mm_1hz" in peaks
    # exactly the claims that show a missing figure are not evaluated; the others are judged, without a reason
    for v in verdicts.values():
        missing = any(isinstance(x, float) and math.isnan(x) for x in _values(v.figures))
        assert (v.verdict == claims.NOT_EVALUATED) == missing, v.key
        assert bool(v.reason) == missing and v.verdict in claims.VERDICTS


def test_one_missing_figure_turns_only_its_claim_to_not_evaluated() -> None:
    table = _synthetic()
    judged = {v.key: v.verdict for v in claims.evaluate(table)}
    assert claims.NOT_EVALUATED not in judged.values()
    for value in (math.nan, math.inf, None, "text"):
        broken = _synthetic()
        broken["csmc"]["sine_5mm"]["reversal_peak_um"] = value
        got = {v.key: v for v in claims.evaluate(broken)}
        assert got["csmc_reversal_peaks"].verdict == claims.NOT_EVALUATED, value
        assert "reversal_peak_um for CSMC on sine_5mm" in got["csmc_reversal_peaks"].reason
        assert {k: v.verdict for k, v in got.items() if k != "csmc_reversal_peaks"} == {
            k: v for k, v in judged.items() if k != "csmc_reversal_peaks"
        }
    absent = _synthetic()
    del absent["fsmc"]["sine_1mm_1hz"]["amplitude_ratio"]
    got = {v.key: v for v in claims.evaluate(absent)}["high_frequency_hardest"]
    assert got.verdict == claims.NOT_EVALUATED and "not a sine run" in got.reason
    as_numpy = {c: {s: {k: np.float32(v) for k, v in f.items()} for s, f in r.items()} for c, r in table.items()}
    assert {v.key: v.verdict for v in claims.evaluate(as_numpy)} == judged  # numpy scalars are figures
    shown_only = _synthetic()
    shown_only["fsmc"]["step_1mm"]["rest_torque_std"] = math.nan  # shown beside the claim, not judged
    assert {v.key: v.verdict for v in claims.evaluate(shown_only)} == judged
    del table["smc"]["step_1mm"]
    with pytest.raises(ValueError, match="lacks runs"):
        claims.evaluate(table)


def test_grade_and_count() -> None:
    assert [claims.grade(h, n) for h, n in ((2, 2), (1, 2), (0, 2), (0, 0))] == [
        "confirmed", "partly", "refuted", "not evaluated"]  # fmt: skip
    assert claims.count(["refuted", "not evaluated", "confirmed", "not evaluated"]) == (
        "1 confirmed, 1 refuted, 2 not evaluated"
    )
    assert claims.count([]) == "none"


def test_compare_shortened_json_and_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    assert compare.main(["--time-scale", str(SCALE), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["time_scale"] == SCALE and re.fullmatch(r"[0-9a-f]{40}|unknown", doc["code"]["commit"])
    by_key = {v["key"]: v for v in doc["verdicts"]}
    for key in NEED_FULL_RUNS:
        assert by_key[key]["verdict"] == "not evaluated" and by_key[key]["reason"], key
    for v in doc["verdicts"]:  # a claim with a null figure is never judged
        if None in _values(v["figures"]):
            assert v["verdict"] == "not evaluated", v["key"]
    assert "3 not evaluated" in doc["counts"]
    assert compare.main(["--time-scale", str(SCALE)]) == 0
    out = capsys.readouterr().out
    assert "NOTE: shortened runs (×0.05" in out
    lines = out.splitlines()
    head = lines.index("verdict at 1000 Hz | claim")
    assert lines[head + 1].startswith("-------------------+-")
    assert "not evaluated      | step: SMC has the largest positioning error, FSMC the smallest" in out
    assert "    not evaluated: no settled_max_error_um for SMC, CSMC, FSMC on step_1mm" in out
    assert not any(key in out for key in by_key)  # titles, not ids
    assert "8 claims: " in out and "3 not evaluated" in out


def test_full_length_runs_judge_every_claim(capsys: pytest.CaptureFixture[str]) -> None:
    """The rule does not fire without cause: at full length every figure is there and every claim is judged."""
    assert compare.main(["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [v["verdict"] for v in doc["verdicts"] if v["verdict"] == "not evaluated"] == []
    assert all(v["reason"] == "" for v in doc["verdicts"])


@pytest.fixture(scope="module")
def short_report() -> rp.Report:
    """×0.05 runs at 1 kHz in both columns, the networked ones checked against an offline loop (3 columns)."""
    near = [rp.record_from_sim(sim.run(c, SCENARIOS[s], sim.SCENARIO_DURATIONS[s] * SCALE), s)
            for c in CONTROLLERS for s in SCENARIOS]  # fmt: skip
    net = [dataclasses.replace(r, checks={"offline_figures": r.figures}) for r in near]
    return rp.Report(near=near, networked=net, near_label="A", networked_label="B",
                     revision={"commit": "0" * 40, "dirty": True})  # fmt: skip


def _claims_document(report: rp.Report) -> rp.document.Document:
    """The report's document as :func:`content.build_document` assembles it, with the claims section alone (the
    figures are what costs: test_report renders the whole report once)."""
    revision = f"Code: ballscrew_ros {revision_text(report.revision)}"
    return Document(content.TITLE, content.subtitle(report), [content.claims_section(report)],
                    content.shortened(report.near), revision)  # fmt: skip


def test_report_shows_not_evaluated_the_banner_and_the_commit(short_report: rp.Report) -> None:
    doc = _claims_document(short_report)
    md, page = to_markdown(doc), to_html(doc)
    assert doc.banner.startswith("Shortened runs (×0.05 the full length: step_1mm 1 s, sine_0.01mm 6.5 s")
    assert md.startswith(f"# {content.TITLE}\n\n> **Shortened runs (×0.05")
    assert page.index('<p class="banner"') < page.index('<p class="subtitle">') < page.index("<nav>")
    assert doc.provenance == f"Code: ballscrew_ros git {'0' * 40} + uncommitted changes"
    assert doc.provenance in md and f'<p class="provenance">{doc.provenance}</p>' in page
    claims_sec = doc.sections[0]
    texts = [b.text for b in claims_sec.blocks if isinstance(b, rp.document.Paragraph)]
    assert "in 3 columns: A, B and offline 1 kHz." in texts[0] and "two columns" not in md
    table = claims_sec.blocks[1]
    assert table.header[1:4] == ("verdict: A", "verdict: B", "verdict: offline 1 kHz")
    step = next(r for r in table.rows if r[0].startswith("step: SMC has the largest"))
    assert all(c.startswith("not evaluated (no settled_max_error_um for SMC, CSMC, FSMC") for c in step[1:4])
    assert "refuted" not in step[1:4]
    assert page.count('<td class="v-not-evaluated">') == 3 * len(NEED_FULL_RUNS)
    counted = next(t for t in texts if t.startswith("Verdicts of the 8 claims"))
    assert "A: " in counted and "3 not evaluated" in counted and "offline 1 kHz: " in counted
    changed = next(t for t in texts if t.startswith("Verdicts that change"))
    assert changed == "Verdicts that change between A and B: none."
    assert content.subtitle(short_report).endswith("columns: A | B | offline 1 kHz")
    # the machine-readable summary: JSON, with the reasons and the commit
    meta = json.loads(to_json(rp.metadata(short_report)))
    assert meta["code"] == {"commit": "0" * 40, "dirty": True} and meta["shortened"] == doc.banner
    first = meta["claims"][0]
    assert first["key"] == "step_ranking" and set(first["verdicts"]) == {"A", "B", "offline 1 kHz"}
    assert first["verdicts"]["B"]["verdict"] == "not evaluated" and first["verdicts"]["B"]["reason"]


def test_a_changed_verdict_is_named_by_its_title(short_report: rp.Report) -> None:
    flipped = [dataclasses.replace(r, figures={**r.figures, "chatter": 1e9 if r.controller == "fsmc" else 1.0})
               for r in short_report.networked]  # fmt: skip
    other = dataclasses.replace(short_report, networked=flipped)
    texts = [getattr(b, "text", "") for b in content.claims_section(other).blocks]
    changed = next(t for t in texts if t.startswith("Verdicts that change"))
    assert "'sines: FSMC's input is the smoothest (least total variation)'" in changed
    assert "fsmc_smoothest" not in changed


def test_full_length_report_has_no_banner(short_report: rp.Report) -> None:
    full = [dataclasses.replace(r, t=np.arange(round(sim.SCENARIO_DURATIONS[r.scenario] * r.rate_hz)) / r.rate_hz)
            for r in short_report.near]  # fmt: skip
    assert content.shortened(full) == ""
    assert content.shortened(short_report.near).startswith("Shortened runs (×0.05 the")
    gaps = [dataclasses.replace(r, t=r.t[::2]) for r in full]  # samples lost inside a run do not shorten it
    assert content.shortened(gaps) == ""


def test_report_stdout_has_a_header_and_the_reasons(
    short_report: rp.Report, capsys: pytest.CaptureFixture[str]
) -> None:
    report_cli.print_verdicts(short_report)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("NOTE: Shortened runs")
    assert out[1].split(" | ") == ["A            ", "B            ", "offline 1 kHz", "§6 claim"]
    assert out[2].startswith("--------------+-")
    title = "step: SMC has the largest positioning error, FSMC the smallest"
    step = out.index(f"not evaluated | not evaluated | not evaluated | {title}")
    assert out[step + 1].startswith("    not evaluated (A, B, offline 1 kHz): no settled_max_error_um")


def test_report_flag_is_time_scale() -> None:
    assert report_cli.parse_args(["--time-scale", "0.5"]).duration_scale == 0.5
    with pytest.raises(SystemExit):
        report_cli.parse_args(["--duration-scale", "0.5"])


def _git(repo: Path, *args: str) -> None:
    subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t", *args], check=True,
                   capture_output=True)  # fmt: skip


def test_code_revision(tmp_path: Path) -> None:
    here = rp.code_revision()
    assert re.fullmatch(r"[0-9a-f]{40}", here["commit"]) and isinstance(here["dirty"], bool)  # this checkout
    assert rp.code_revision(tmp_path) == {"commit": "unknown", "dirty": None}  # no git checkout
    assert rp.revision_text(rp.code_revision(tmp_path)) == "unknown (not run from a git checkout)"
    pkg = tmp_path / "repo" / "pkg"
    pkg.mkdir(parents=True)
    _git(pkg.parent, "init", "-q")
    (pkg / "__init__.py").write_text("")
    assert rp.code_revision(pkg)["commit"] == "unknown"  # in a checkout, but not tracked by it
    _git(pkg.parent, "add", ".")
    _git(pkg.parent, "commit", "-q", "-m", "x")
    clean = rp.code_revision(pkg)
    assert re.fullmatch(r"[0-9a-f]{40}", clean["commit"]) and clean["dirty"] is False
    (pkg / "__init__.py").write_text("x = 1\n")
    assert rp.code_revision(pkg) == {"commit": clean["commit"], "dirty": True}
    assert rp.revision_text(rp.code_revision(pkg)) == f"git {clean['commit']} + uncommitted changes"


def test_envelope_is_min_max_and_mean_per_bin() -> None:
    t = np.arange(1000) / 1000.0
    y = np.where(np.arange(1000) % 2 == 0, 5.0, -5.0) + t  # chatter ±5 on a ramp
    y[3] = np.nan
    tc, lo, hi, mean = plots.envelope(t, y, 10)
    assert len(tc) == len(lo) == 10
    for i in range(10):
        sel = (np.arange(1000) >= 100 * i) & (np.arange(1000) < 100 * i + 100) & np.isfinite(y)
        if i == 9:
            sel[-1] = True
        assert (lo[i], hi[i]) == (y[sel].min(), y[sel].max())
        assert mean[i] == pytest.approx(y[sel].mean()) and tc[i] == pytest.approx(t[sel].mean())
    assert [len(a) for a in plots.envelope(t, np.full(1000, np.nan), 10)] == [0, 0, 0, 0]


def test_step_error_gets_a_settled_inset_and_long_traces_an_envelope(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    t = np.arange(100_000) / 1e5
    step = -1e-3 * np.exp(-t / 0.02) + 2e-7 * np.sin(20 * t)  # a 1,000 µm jump, then 0.2 µm
    ax = Figure().subplots()
    assert plots._trace(ax, t, step * 1e6, "b", 400)  # 100,000 samples on 400 bins: an envelope
    inset = plots._settled_inset(ax, t, step * 1e6, "b", 200)
    assert inset is not None
    low, high = inset.get_ylim()
    assert high - low < 1.0 and high > 0.15 and low < -0.15  # the settled ±0.2 µm at its own scale
    ax = Figure().subplots()
    plots._trace(ax, t, np.sin(t) * 10.0, "b", 400)
    assert plots._settled_inset(ax, t, np.sin(t) * 10.0, "b", 200) is None  # nothing dwarfs the rest
    assert not plots._trace(Figure().subplots(), t[:500], t[:500], "b", 400)  # few samples: drawn as they are
    run = SimpleNamespace(
        controller="smc", scenario="step_1mm", t=t, error_m=step, torque=np.sign(np.sin(1e4 * t))
    )
    out = plots.plot_runs([run], tmp_path / "f.png", width_px=800, height_px=300)  # type: ignore[list-item]
    assert out.read_bytes()[16:24] == (800).to_bytes(4, "big") + (300).to_bytes(4, "big")

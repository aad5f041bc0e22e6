"""The report's backlash section on short offline runs: its table holds every law × scenario × case, and its
findings are the runs' figures (changing a figure changes the sentence), not typed in."""

from __future__ import annotations

import dataclasses

import pytest

from ballscrew_ros import reporting as rp
from ballscrew_ros.control import CONTROLLERS
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.reporting import backlash_content as bc
from ballscrew_ros.reporting import content
from ballscrew_ros.reporting.document import Paragraph, Table
from ballscrew_ros.studies import backlash as bl

pytestmark = pytest.mark.numeric

CIRCLE = {"semi-closed": {"G(b)": 13.4, "x backlash": 4.84, "x lateral play": 0.26, "y backlash": 0.24,
                          "y lateral play": -0.08},
          "full-closed": {"G(b)": 42.3, "x backlash": -0.27, "x lateral play": 0.35, "y backlash": 0.1,
                          "y lateral play": -0.66}}  # fmt: skip


@pytest.fixture(scope="module")
def section() -> bc.BacklashSection:
    runs = [r for law in CONTROLLERS for r in bl.law_runs(law, duration_scale=0.1)]
    return bc.BacklashSection(runs, CIRCLE)


def test_the_section_tables_every_case_and_the_circle(section: bc.BacklashSection) -> None:
    sec = bc.backlash_block(section)
    tables = [b for b in sec.blocks if isinstance(b, Table)]
    assert len(tables[0].rows) == 3 * 4 * 3
    assert {r[2] for r in tables[0].rows} == set(bl.CASES)
    assert tables[1].header[0] == "case" and "x backlash (µm)" in tables[1].header
    assert [r[0] for r in tables[1].rows] == ["semi-closed", "full-closed"]
    text = " ".join(b.text for b in sec.blocks if isinstance(b, Paragraph))
    assert "5 µm" in text and "x backlash 4.84 µm semi-closed" in text and "G(b) goes 13.4 → 42.3 µm" in text


def test_findings_follow_the_figures(section: bc.BacklashSection) -> None:
    def run(case: str) -> bl.CaseRun:
        return next(r for r in section.runs if (r.controller, r.scenario, r.case) == ("smc", bc.SMALL_SINE, case))

    key = "steady_state_abs_error_um"
    before = bc.findings(section)
    assert f"SMC {run('rigid').figures[key]:.2f} → {run('semi-closed').figures[key]:.2f}" in before[0]
    r0 = run("semi-closed")
    changed = dataclasses.replace(r0, figures={**r0.figures, key: 123.0})
    after = bc.findings(bc.BacklashSection([changed if r is r0 else r for r in section.runs], CIRCLE))
    assert "→ 123.00" in after[0] and after[0] != before[0]


@pytest.mark.slow  # the report build behind the section: the long end-to-end tier
def test_the_report_builds_the_section_after_the_metrics(section: bc.BacklashSection) -> None:
    runs = [rp.record_from_sim(sim.run(c, SCENARIOS[s], 0.01), s) for c in CONTROLLERS for s in SCENARIOS]
    report = rp.Report(near=runs, networked=runs, near_label="A", networked_label="B", backlash=section)
    anchors = [s.anchor for s in content.build_document(report).sections]
    assert anchors == ["claims", "contrast", "figures", "metrics", "backlash", "parameters"]

"""The report's content on short offline runs: every section in order, the figures of its prose computed from
the code's constants, and ``write_report`` writing the rendered document."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from ballscrew_ros import reporting as rp
from ballscrew_ros.control import CONTROLLERS
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.reporting import content
from ballscrew_ros.reporting.document import Heading, Image, Table
from ballscrew_ros.reporting.renderers import to_markdown

pytestmark = pytest.mark.numeric


@pytest.fixture(scope="module")
def report() -> rp.Report:
    runs = [rp.record_from_sim(sim.run(c, SCENARIOS[s], 0.01), s) for c in CONTROLLERS for s in SCENARIOS]
    net = [dataclasses.replace(r, checks={"samples": 9, "expected": 10, "max_dx_um": 0.0, "max_du": 0.0,
                                          "first_du": 0.0}) for r in runs]  # fmt: skip
    return rp.Report(near=runs, networked=net, near_label="A", networked_label="B", settings={"scale": 0.01},
                     notes=["a note"], timings={"runs": 1.25})  # fmt: skip


def test_sampling_limits_from_the_parameters() -> None:
    text = content.sampling_limits()
    for figure in ("At 1 kHz", "T < 8 µs for φ = 0.1", "2J/T = 0.74 N·m·s/rad", "≈ 6.7 µm within one 1 ms"):
        assert figure in text
    assert "numerics.md" not in text


@pytest.mark.slow  # builds the whole document: the long end-to-end tier
def test_document_sections_and_written_files(report: rp.Report, tmp_path: Path) -> None:
    doc = content.build_document(report)
    assert [s.anchor for s in doc.sections] == ["claims", "contrast", "figures", "metrics", "parameters"]
    claims_table = doc.sections[0].blocks[1]
    assert isinstance(claims_table, Table) and len(claims_table.rows) == 8
    checks = doc.sections[1].blocks[4]
    assert isinstance(checks, Table) and checks.rows[0][2:] == ("9", "10", "0", "0", "0")
    assert "12 of 12 runs reproduce the offline 1 kHz loop exactly" in doc.sections[1].blocks[5].text
    assert "12 samples missing" in doc.sections[1].blocks[5].text
    names = [b.name for b in doc.sections[2].blocks if isinstance(b, Image)]
    assert names == [name for name, _, _ in rp.figure_tasks(report)] and len(names) == 2 * len(SCENARIOS)
    assert content.METRIC_COLUMNS[1][1] == "max e after 0.2 s (µm)"
    headings = [b.name for b in doc.sections[-1].blocks if isinstance(b, Heading)]
    assert headings == ["Table 1", "Table 2", "§6 gains", "Controller options and fuzzy MFs", "Run settings",
                        "Software", "Wall time (s)"]  # fmt: skip
    paths = rp.write_report(report, tmp_path)
    assert paths["markdown"].read_text("utf8") == to_markdown(doc)
    assert "Note: a note" in paths["markdown"].read_text("utf8")
    assert sorted(p.name for p in paths["figures"].iterdir()) == sorted([*names, "contrast.png"])
    assert '<section id="parameters">' in paths["html"].read_text("utf8")

"""The reproduction report: gathered runs → a document model → a self-contained HTML page and a
Markdown file. Pure Python + numpy + matplotlib (Agg); no ROS.

The runs come from the offline simulator (:func:`record_from_sim`) or from recorded bags
(:func:`record_from_bag`); either way every figure of merit is :func:`ballscrew_ros.analysis.metrics.summarize`
and every verdict is :func:`ballscrew_ros.analysis.claims.evaluate` (§6) or
:func:`ballscrew_ros.analysis.circle_claims.circle_verdicts` (§7), never typed in. Errors in µm of table travel,
torques in N·m.

Modules: :mod:`.records` (the runs), :mod:`.assembly` (:class:`Report`), :mod:`.circle_summary` (the §7 results),
:mod:`.document` and :mod:`.renderers` (the document model, to Markdown and to HTML), :mod:`.cells` (cell text),
:mod:`.content`, :mod:`.circle_content` and :mod:`.provenance` (the sections), :mod:`.drawing` (matplotlib),
:mod:`.publish` (:func:`write_report`, :func:`metadata`).
"""

from ballscrew_ros.reporting.assembly import ClaimRow, Report
from ballscrew_ros.reporting.backlash_content import BacklashSection, backlash_block
from ballscrew_ros.reporting.cells import fmt, format_figures, verdict_lines
from ballscrew_ros.reporting.circle_summary import CircleSection, circle_section
from ballscrew_ros.reporting.content import METRIC_COLUMNS, build_document, check_summary, verdict_columns
from ballscrew_ros.reporting.drawing import (
    SCENARIO_TITLES,
    contrast_png,
    figure_tasks,
    polar_tasks,
    render_polar,
    render_task,
    scenario_png,
)
from ballscrew_ros.reporting.provenance import code_revision, parameters, revision_text, software_versions
from ballscrew_ros.reporting.publish import metadata, write_report
from ballscrew_ros.reporting.records import (
    UM,
    RunRecord,
    figures_table,
    record_from_bag,
    record_from_sim,
)

__all__ = [
    "METRIC_COLUMNS",
    "SCENARIO_TITLES",
    "UM",
    "BacklashSection",
    "CircleSection",
    "ClaimRow",
    "Report",
    "RunRecord",
    "backlash_block",
    "build_document",
    "check_summary",
    "circle_section",
    "code_revision",
    "contrast_png",
    "figure_tasks",
    "figures_table",
    "fmt",
    "format_figures",
    "metadata",
    "parameters",
    "polar_tasks",
    "record_from_bag",
    "record_from_sim",
    "render_polar",
    "render_task",
    "revision_text",
    "scenario_png",
    "software_versions",
    "verdict_columns",
    "verdict_lines",
    "write_report",
]

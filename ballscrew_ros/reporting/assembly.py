"""Everything the report shows (:class:`Report`): the runs of its two columns — *near-continuous* (the offline
loop at ≥ 100 kHz, standing in for the chapter's Simulink runs) and *networked* (the 1 kHz loop, normally the
recorded ROS graph) — the §7 circle, run settings, notes and timings, and the §6 verdicts side by side."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ballscrew_ros.analysis import claims
from ballscrew_ros.reporting.backlash_content import BacklashSection
from ballscrew_ros.reporting.circle_summary import CircleSection
from ballscrew_ros.reporting.records import FiguresTable, RunRecord, figures_table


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
    backlash: BacklashSection | None = None
    timings: dict[str, float] = field(default_factory=dict)
    processes: int = 0
    """Node processes the report's ROS graphs started (one log each under ``bags/logs``)."""
    notes: list[str] = field(default_factory=list)
    png_cache: dict[str, bytes] = field(default_factory=dict)
    revision: dict[str, Any] | None = None
    """The git commit of the code that made it (:func:`~ballscrew_ros.reporting.provenance.code_revision`; None:
    read when the document is built)."""

    def figure_tables(self) -> tuple[FiguresTable, FiguresTable]:
        """The figures of the near-continuous and of the networked runs, ``table[controller][scenario]``."""
        return figures_table(self.near), figures_table(self.networked)

    @property
    def offline_table(self) -> FiguresTable | None:
        """Figures of the offline 1 kHz loop each networked run was checked against (None if not all were)."""
        if not self.networked or not all("offline_figures" in r.checks for r in self.networked):
            return None
        table: FiguresTable = {}
        for r in self.networked:
            table.setdefault(r.controller, {})[r.scenario] = r.checks["offline_figures"]
        return table

    def claim_rows(self) -> list[ClaimRow]:
        """The §6 verdicts of both columns, side by side (ValueError if a column lacks a run), plus those of the
        offline 1 kHz loop when the networked runs were checked against it."""
        near, net = (claims.evaluate(table) for table in self.figure_tables())
        off_table = self.offline_table
        off = claims.evaluate(off_table) if off_table is not None else [None] * len(near)
        return [ClaimRow(a.key, a.claim, a, b, c) for a, b, c in zip(near, net, off, strict=True)]

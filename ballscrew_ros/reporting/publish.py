"""Writing the report: :func:`write_report` renders the document of a
:class:`~ballscrew_ros.reporting.assembly.Report` to Markdown and HTML and writes its figures; :func:`metadata` is
its machine-readable summary (verdicts, settings, the code's commit)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ballscrew_ros.reporting.assembly import Report
from ballscrew_ros.reporting.content import build_document
from ballscrew_ros.reporting.renderers import to_html, to_markdown


def write_report(report: Report, out_dir: str | Path) -> dict[str, Path]:
    """Write ``report.html`` (self-contained: PNGs embedded as base64), ``report.md`` and ``figures/*.png``."""
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    doc = build_document(report)
    for name, data in doc.images().items():
        (out / "figures" / name).write_bytes(data)
    (out / "report.md").write_text(to_markdown(doc), encoding="utf8")
    (out / "report.html").write_text(to_html(doc), encoding="utf8")
    return {"html": out / "report.html", "markdown": out / "report.md", "figures": out / "figures"}


def metadata(report: Report) -> dict[str, Any]:
    """The report's machine-readable summary: the code's git commit, the run settings, the shortened-run banner
    (None for full runs), and every §6 and §7 verdict with its reason and figures (``metadata.json``)."""
    from ballscrew_ros.reporting.content import shortened, verdict_columns
    from ballscrew_ros.reporting.provenance import code_revision

    columns = verdict_columns(report)
    claims = []
    for row in report.claim_rows():
        verdicts = dict(zip(columns, [row.near, row.networked, row.offline][: len(columns)], strict=True))
        claims.append({
            "key": row.key,
            "claim": row.claim,
            "verdicts": {c: {"verdict": v.verdict, "reason": v.reason} for c, v in verdicts.items() if v},
            "figures": {c: v.figures for c, v in verdicts.items() if v},
        })  # fmt: skip
    circle = [
        {"key": v.key, "statement": v.statement, "verdict": v.verdict, "reason": v.reason,
         "per_controller": v.per_controller, "figures": v.figures}
        for v in (report.circle.verdicts if report.circle else [])
    ]  # fmt: skip
    return {
        "code": report.revision if report.revision is not None else code_revision(),
        "settings": report.settings,
        "shortened": shortened(report.near or report.networked) or None,
        "columns": columns,
        "claims": claims,
        "circle": circle,
        "timings": report.timings,
    }

"""Writing the report: :func:`write_report` renders the document of a
:class:`~ballscrew_ros.reporting.assembly.Report` to Markdown and HTML and writes its figures."""

from __future__ import annotations

from pathlib import Path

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

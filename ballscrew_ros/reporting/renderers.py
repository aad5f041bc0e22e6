"""The two renderers of a :class:`~ballscrew_ros.reporting.document.Document`: Markdown (:func:`to_markdown`,
images as links to ``figures/<name>``) and a self-contained HTML page (:func:`to_html`, images embedded as
base64, styled by ``templates/report.html``)."""

from __future__ import annotations

import base64
import html
from pathlib import Path
from string import Template

from ballscrew_ros.analysis.claims import VERDICTS
from ballscrew_ros.reporting.document import Block, Document, Heading, Image, Note, Paragraph, Section, Table

TEMPLATE = Path(__file__).with_name("templates") / "report.html"


def verdict_class(text: str) -> str | None:
    """The CSS class of a verdict cell (a cell whose text is a verdict, or ``<verdict> (<reason>)``):
    ``v-<verdict>`` with spaces as dashes (``v-not-evaluated``); None for any other cell."""
    for v in VERDICTS:
        if text == v or text.startswith(f"{v} ("):
            return "v-" + v.replace(" ", "-")
    return None


# ----------------------------------------------------------------------------------------------- Markdown
def markdown_table(table: Table) -> list[str]:
    """The lines of a pipe table (``|`` in header and cells escaped), then a blank line."""

    def row(cells: list[str] | tuple[str, ...]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"  # a | in a cell is text

    out = [row(table.header), "|" + "---|" * len(table.header)]
    out += [row(r) for r in table.rows]
    return [*out, ""]


def markdown_block(block: Block) -> list[str]:
    """The Markdown lines of one block, ending in a blank line."""
    if isinstance(block, Table):
        return markdown_table(block)
    if isinstance(block, Image):
        return [f"![{block.alt}](figures/{block.name})", ""]
    if isinstance(block, Heading):
        return [f"**{block.name}** ({block.detail})" if block.detail else f"**{block.name}**", ""]
    if isinstance(block, Note):
        return [f"Note: {block.text}", ""]
    if isinstance(block, Paragraph):
        return [block.text, ""]
    raise TypeError(f"not a block: {block!r}")


def to_markdown(doc: Document) -> str:
    """The document as Markdown: title, the banner (a quote, if any), subtitle, provenance, a contents line, then
    each section under an anchor."""
    md = [f"# {doc.title}", ""]
    if doc.banner:
        md += [f"> **{doc.banner}**", ""]
    md += [line for text in (doc.subtitle, doc.provenance) if text for line in (text, "")]
    md += ["Contents: " + ", ".join(f"[{s.title}](#{s.anchor})" for s in doc.sections), ""]
    for s in doc.sections:
        md += [f'<a id="{s.anchor}"></a>', "", f"## {s.title}", ""]
        for block in s.blocks:
            md += markdown_block(block)
    return "\n".join(md)


# --------------------------------------------------------------------------------------------------- HTML
def html_table(table: Table) -> str:
    """A ``<table>`` of class ``table.style``; verdict cells get the class of :func:`verdict_class`."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in table.header)
    body = []
    for r in table.rows:
        cells = []
        for text in r:
            name = verdict_class(text)
            klass = f' class="{name}"' if name else ""
            cells.append(f"<td{klass}>{html.escape(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f'<table class="{table.style}"><thead><tr>{head}</tr></thead><tbody>{"".join(body)}</tbody></table>'


def html_block(block: Block) -> str:
    """The HTML of one block."""
    if isinstance(block, Table):
        return html_table(block)
    if isinstance(block, Image):
        b64 = base64.b64encode(block.data).decode("ascii")
        alt = html.escape(block.alt)
        return (
            f'<figure><img src="data:image/png;base64,{b64}" alt="{alt}" data-name="{block.name}">'
            f"<figcaption>{alt}</figcaption></figure>"
        )
    if isinstance(block, Heading):
        text = f"{block.name} ({block.detail})" if block.detail else block.name
        return f"<h3>{html.escape(text)}</h3>"
    if isinstance(block, Note):
        return f"<p>{html.escape(f'Note: {block.text}')}</p>"
    if isinstance(block, Paragraph):
        return f"<p>{html.escape(block.text)}</p>"
    raise TypeError(f"not a block: {block!r}")


def html_section(section: Section) -> str:
    """A ``<section>`` with its ``<h2>`` title and blocks."""
    inner = "".join(html_block(b) for b in section.blocks)
    return f'<section id="{section.anchor}"><h2>{html.escape(section.title)}</h2>{inner}</section>'


def to_html(doc: Document) -> str:
    """The document as one self-contained HTML page (the template's title, banner, subtitle, provenance, contents
    and body)."""
    toc = "".join(f'<li><a href="#{s.anchor}">{html.escape(s.title)}</a></li>' for s in doc.sections)
    banner = f'<p class="banner" role="note">{html.escape(doc.banner)}</p>' if doc.banner else ""
    provenance = f'<p class="provenance">{html.escape(doc.provenance)}</p>' if doc.provenance else ""
    return Template(TEMPLATE.read_text("utf8")).substitute(
        title=html.escape(doc.title),
        banner=banner,
        toc=toc,
        body="".join(html_section(s) for s in doc.sections),
        subtitle=html.escape(doc.subtitle),
        provenance=provenance,
    )

"""The document model and its two renderers: one table model, the same cells in Markdown and in HTML."""

from __future__ import annotations

import math
import re
from html.parser import HTMLParser

from ballscrew_ros.reporting.document import Document, Heading, Image, Note, Paragraph, Section, Table
from ballscrew_ros.reporting.renderers import html_table, markdown_table, to_html, to_markdown

TABLE = Table(
    ["claim", "verdict", "x, y", "mean | e | (µm)"],
    [
        ["a < b & c", "confirmed", 1.23456, {"k": 1}],
        ["pipe | cell", "refuted", math.nan, None],
        ["e", "partly", 0, 2e5],
        ["f", "not evaluated (no settled error)", "not evaluated", "refuted (x)"],
    ],
    "claims",
)


class _Cells(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.rows: list[list[str]] = []
        self.classes: list[str | None] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = []
            self.classes.append(dict(attrs).get("class"))

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append("".join(self._cell))
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


def _markdown_cells(lines: list[str]) -> list[list[str]]:
    rows = [ln for ln in lines if ln.startswith("| ")]
    return [[c.replace("\\|", "|") for c in re.split(r" (?<!\\)\| ", ln[2:-2])] for ln in rows]


def test_markdown_and_html_render_the_same_cells() -> None:
    parser = _Cells()
    parser.feed(html_table(TABLE))
    md = _markdown_cells(markdown_table(TABLE))
    assert md == parser.rows == [list(TABLE.header), *map(list, TABLE.rows)]
    assert TABLE.rows[1] == ("pipe | cell", "refuted", "–", "–")  # cells formatted once, in the model
    assert TABLE.rows[2][2:] == ("0", "2.00e+05")
    assert parser.classes[len(TABLE.header) :: len(TABLE.header)] == [None] * 4
    assert [c for c in parser.classes if c] == ["v-confirmed", "v-refuted", "v-partly", "v-not-evaluated",
                                                "v-not-evaluated", "v-refuted"]  # fmt: skip


def test_every_block_in_both_renderers() -> None:
    sec = Section("A <title>", "a").add(
        Paragraph("x < 1"), Note("n"), Heading("Table 1", "detail"), TABLE, Image("p.png", b"\x89PNG", "alt")
    )
    doc = Document("T", "sub", [sec, Section("B", "b")], banner="Short <runs>", provenance="Code: git abc")
    md = to_markdown(doc)
    assert md.startswith(
        "# T\n\n> **Short <runs>**\n\nsub\n\nCode: git abc\n\nContents: [A <title>](#a), [B](#b)\n\n"
    )
    assert to_markdown(Document("T", "", [sec])).startswith("# T\n\nContents: [A <title>](#a)\n\n")
    assert '<a id="a"></a>\n\n## A <title>\n\nx < 1\n\nNote: n\n\n**Table 1** (detail)\n\n| claim |' in md
    assert "![alt](figures/p.png)\n" in md and md.endswith("## B\n")
    page = to_html(doc)
    assert '<section id="a"><h2>A &lt;title&gt;</h2><p>x &lt; 1</p><p>Note: n</p><h3>Table 1 (detail)</h3>' in page
    assert 'data:image/png;base64,iVBORw==" alt="alt" data-name="p.png">' in page
    assert '<p class="subtitle">sub</p>' in page and '<li><a href="#b">B</a></li>' in page
    top = page.index("<h1>T</h1>")
    assert page.index('<p class="banner" role="note">Short &lt;runs&gt;</p>') == top + len("<h1>T</h1>\n")
    assert '<p class="provenance">Code: git abc</p>' in page
    assert 'class="banner"' not in to_html(Document("T", "sub", [sec]))
    assert doc.images() == {"p.png": b"\x89PNG"} and doc.tables() == [TABLE]

"""The report as a document model, independent of its output format: a :class:`Document` of :class:`Section` s,
each a sequence of blocks (:class:`Paragraph`, :class:`Note`, :class:`Heading`, :class:`Table`, :class:`Image`).
Table cells are text, formatted once here (:func:`ballscrew_ros.reporting.cells.fmt`), so every renderer shows the
same cells."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ballscrew_ros.reporting.cells import fmt


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of plain text."""

    text: str


@dataclass(frozen=True)
class Note:
    """A remark on the runs (shown as ``Note: …``)."""

    text: str


@dataclass(frozen=True)
class Heading:
    """A sub-heading: ``name``, with an optional parenthesised ``detail``."""

    name: str
    detail: str = ""


@dataclass(frozen=True, init=False)
class Table:
    """A table: ``header`` and ``rows`` of cell text (values given are formatted by ``fmt``); ``style`` is a
    class for the renderers (``claims``, ``metrics`` or '')."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    style: str

    def __init__(self, header: Sequence[str], rows: Iterable[Sequence[Any]], style: str = "") -> None:
        object.__setattr__(self, "header", tuple(header))
        object.__setattr__(self, "rows", tuple(tuple(fmt(c) for c in r) for r in rows))
        object.__setattr__(self, "style", style)


@dataclass(frozen=True)
class Image:
    """A PNG figure, written as ``figures/<name>``, with its caption ``alt``."""

    name: str
    data: bytes
    alt: str


Block = Paragraph | Note | Heading | Table | Image


@dataclass
class Section:
    """A titled section (``anchor`` links to it) and its blocks, in order."""

    title: str
    anchor: str
    blocks: list[Block] = field(default_factory=list)

    def add(self, *blocks: Block) -> Section:
        """Append ``blocks``; returns the section."""
        self.blocks.extend(blocks)
        return self


@dataclass(frozen=True)
class Document:
    """The whole page: ``title``, ``subtitle``, the sections, a ``banner`` shown at the top when the runs are not
    the chapter's (a shortened report; '' for none) and the ``provenance`` line (the code that made it)."""

    title: str
    subtitle: str
    sections: Sequence[Section]
    banner: str = ""
    provenance: str = ""

    def images(self) -> dict[str, bytes]:
        """Every image of the document: file name → PNG bytes."""
        return {b.name: b.data for s in self.sections for b in s.blocks if isinstance(b, Image)}

    def tables(self) -> list[Table]:
        """Every table of the document, in order."""
        return [b for s in self.sections for b in s.blocks if isinstance(b, Table)]

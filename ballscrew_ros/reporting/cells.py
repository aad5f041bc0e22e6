"""Table cells as text: a figure to 3–4 significant digits (:func:`fmt`), nested verdict figures on one line
(:func:`format_figures`), and verdicts as a plain-text table for a terminal (:func:`verdict_lines`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ballscrew_ros.analysis.claims import VERDICTS


def fmt(value: Any) -> str:
    """A figure for a table cell: 3–4 significant digits, '–' for NaN/None."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "–"
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        if v == 0.0:
            return "0"
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.2e}"
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(fmt(v) for v in value) + ")"
    return str(value)


def format_figures(figs: Mapping[str, Any]) -> str:
    """Nested verdict figures as one line: ``key: a=1, b=2; key2: …``."""
    parts = []
    for k, v in figs.items():
        if isinstance(v, Mapping):
            inner = format_figures(v)
            parts.append(f"{k}: [{inner}]" if any(isinstance(x, Mapping) for x in v.values()) else f"{k}: {inner}")
        else:
            parts.append(f"{k}={fmt(v)}")
    return "; ".join(parts) if any(isinstance(v, Mapping) for v in figs.values()) else ", ".join(parts)


def verdict_lines(
    columns: Sequence[str], rows: Sequence[tuple[str, Sequence[Any]]], title: str = "claim"
) -> list[str]:
    """A plain-text verdict table: a header (one column per label of ``columns``, then ``title``) and a rule, one
    line per ``(name, verdicts)`` row (each verdict has ``.verdict`` and ``.reason``), and under it each reason it
    is not evaluated (with the columns it applies to, if more than one)."""
    widths = [max(len(c), *(len(v) for v in VERDICTS)) for c in columns]

    def line(cells: Sequence[str], name: str) -> str:
        return " | ".join(f"{c:{w}s}" for c, w in zip(cells, widths, strict=True)) + " | " + name

    out = [line(columns, title), "-+-".join("-" * w for w in widths) + "-+-" + "-" * len(title)]
    for name, verdicts in rows:
        out.append(line([v.verdict for v in verdicts], name))
        reasons: dict[str, list[str]] = {}
        for c, v in zip(columns, verdicts, strict=True):
            if v.reason:
                reasons.setdefault(v.reason, []).append(c)
        for why, cs in reasons.items():
            where = f" ({', '.join(cs)})" if len(columns) > 1 else ""
            out.append(f"    not evaluated{where}: {why}")
    return out

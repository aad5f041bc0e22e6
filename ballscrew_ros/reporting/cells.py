"""Table cells as text: a figure to 3–4 significant digits (:func:`fmt`), nested verdict figures on one line
(:func:`format_figures`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np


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

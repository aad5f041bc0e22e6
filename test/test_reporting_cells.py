"""Cell text: figures to 3–4 significant digits, nested verdict figures on one line."""

from __future__ import annotations

import math

import numpy as np

from ballscrew_ros.reporting.cells import fmt, format_figures


def test_fmt() -> None:
    cases = [(None, "–"), (True, "yes"), (False, "no"), (np.int64(3), "3"), (math.nan, "–"), (math.inf, "∞"),
             (-math.inf, "−∞"), (0.0, "0"), (1.23456, "1.23"), (12345.6, "1.23e+04"), ((1, 0.5), "(1, 0.5)"),
             ("smc", "smc")]  # fmt: skip
    assert [fmt(v) for v, _ in cases] == [want for _, want in cases]


def test_format_figures() -> None:
    assert format_figures({"a": 1, "b": 0.5}) == "a=1, b=0.5"
    assert format_figures({"x": {"a": 1}, "z": 2.0}) == "x: a=1; z=2"
    assert format_figures({"x": {"y": {"a": 1}, "b": 3}}) == "x: [y: a=1; b=3]"

"""One rule for a number given from outside — a parameter, an option, a field: a real number, finite, within
its bounds — and one way of saying what is wrong: ``NAME must be finite and > 0, got -1.0``.

The nodes' :class:`~ballscrew_ros.nodes.parameters.Param`, the command lines' ``type=`` functions
(:mod:`ballscrew_ros.cli.checks`), :class:`~ballscrew_ros.control.ControllerConfig` (from its fields' metadata)
and the constructors of the pure core all check through :func:`violation`. No import beyond the standard library:
every layer may use it.
"""

from __future__ import annotations

import math
from typing import Any


def rule(lo: float | None = None, hi: float | None = None, lo_open: bool = False, hi_open: bool = False) -> str:
    """The bounds in words: ``> 0``, ``>= 0``, ``<= 1``, ``in (0, 1e+06]``; '' if unbounded."""
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return ""


def violation(
    name: str,
    value: Any,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    note: str = "",
) -> str | None:
    """Why ``value`` is not a finite real number within the bounds (``note``, e.g. `` (0 = ideal)``, follows the
    rule), or None. A bool is no number here."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"{name + ' ' if name else ''}must be a number, got {value!r}"
    x = float(value)
    below = lo is not None and (x <= lo if lo_open else x < lo)
    above = hi is not None and (x >= hi if hi_open else x > hi)
    if math.isfinite(x) and not below and not above:
        return None  # the common case, on the hot path of a plant's step: no text made
    bounds = rule(lo, hi, lo_open, hi_open)
    return f"{name + ' ' if name else ''}must be finite{' and ' + bounds if bounds else ''}{note}, got {value!r}"


def check(
    name: str,
    value: Any,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    note: str = "",
) -> float:
    """``value`` as a float if :func:`violation` finds nothing wrong, else ValueError saying what."""
    why = violation(name, value, lo, hi, lo_open, hi_open, note)
    if why:
        raise ValueError(why)
    return float(value)


def finite(name: str, value: Any) -> float:
    """A finite number (ValueError otherwise)."""
    return check(name, value)


def positive(name: str, value: Any, note: str = "") -> float:
    """A finite number > 0: a rate, a duration, a tolerance, a stiffness (ValueError otherwise)."""
    return check(name, value, lo=0.0, lo_open=True, note=note)


def non_negative(name: str, value: Any, note: str = "") -> float:
    """A finite number >= 0: a delay, a damping, a margin (ValueError otherwise)."""
    return check(name, value, lo=0.0, note=note)

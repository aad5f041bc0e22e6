"""The health of a loop node, as its 1 Hz ``/diagnostics`` reports it: the levels, the verdict over its counters
(:func:`verdict`: which rose since the last report) and warnings throttled per kind (:func:`throttled`). Shared by
the plant, controller and relay loops, each of which names its own warning and error counters."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

OK, WARN, ERROR = 0, 1, 2
"""Diagnostic levels (the values of ``diagnostic_msgs/DiagnosticStatus``)."""

Warn = Callable[[str, str], None]
"""A ``warn(kind, message)`` callback."""


def verdict(
    counts: dict[str, int], before: dict[str, int], warn: Sequence[str], error: Sequence[str], stalled: str = ""
) -> tuple[int, str]:
    """(level, message) of a report: ERROR if ``stalled`` (why) or a count of ``error`` rose since ``before``,
    WARN if one of ``warn`` rose, else OK; the message names what rose and by how much. ``before`` is updated."""

    def rose(keys: Sequence[str]) -> list[str]:
        return [f"{k} +{counts[k] - before.get(k, 0)}" for k in keys if counts[k] > before.get(k, 0)]

    errors, warnings = rose(error), rose(warn)
    before.update({k: counts[k] for k in (*warn, *error)})
    if stalled or errors:
        return ERROR, ", ".join([stalled, *errors] if stalled else errors)
    return (WARN, ", ".join(warnings)) if warnings else (OK, "")


def throttled(log: Callable[[str], None], period: float = 1.0, periods: dict[str, float] | None = None) -> Warn:
    """A ``warn(kind, message)`` that passes at most one message per ``period`` (s; ``periods[kind]`` if given)
    of each kind to ``log``."""
    warned: dict[str, float] = {}  # kind -> last warning (monotonic s)
    periods = periods or {}

    def warn(kind: str, message: str) -> None:
        now = time.monotonic()
        if now - warned.get(kind, float("-inf")) >= periods.get(kind, period):
            warned[kind] = now
            log(message)

    return warn

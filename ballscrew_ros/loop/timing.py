"""A loop's timing figures (jitter, latency, lateness) at a constant cost per sample and per read."""

from __future__ import annotations

import math

import numpy as np


class Durations:
    """Loop timings (jitter, latency, lateness; ns in) kept as a histogram of 1 µs bins up to ``span_us`` and the
    longer ones exactly: :meth:`add` is one increment and :meth:`percentiles_us` costs the same after a minute as
    after a second. A once-a-second diagnostics that sorted the growing list instead held the GIL for
    milliseconds and stalled the 1 kHz loop thread beside it. Percentiles are exact to the µs (the midpoint of
    the bin the rank falls in); the maximum is exact. One thread adds, any other may read."""

    def __init__(self, span_us: int = 20_000) -> None:
        self.bins = np.zeros(span_us, dtype=np.int64)
        self.long_ns: list[int] = []
        self.n = 0
        self.max_ns = 0

    def add(self, ns: int) -> None:
        ns = max(int(ns), 0)
        self.n += 1
        if ns > self.max_ns:
            self.max_ns = ns
        us = ns // 1000
        if us < len(self.bins):
            self.bins[us] += 1
        else:
            self.long_ns.append(ns)

    def __len__(self) -> int:
        return self.n

    def percentile_us(self, q: float) -> float:
        """The value (µs) at rank ``q``/100·(n-1) of the sorted durations; NaN when empty."""
        return self._values_us(q)[0]

    def _values_us(self, *qs: float) -> list[float]:
        """:meth:`percentile_us` of each of ``qs`` from one snapshot of the bins."""
        cumulative = np.cumsum(self.bins)  # snapshots: another thread may add meanwhile
        short = int(cumulative[-1])
        long_ns = sorted(self.long_ns)
        n = short + len(long_ns)
        out = []
        for q in qs:
            rank = round(q / 100.0 * (n - 1))
            if n == 0:
                out.append(math.nan)
            elif rank < short:
                out.append(float(np.searchsorted(cumulative, rank + 1)) + 0.5)
            else:
                out.append(long_ns[rank - short] / 1e3)
        return out

    def percentiles_us(self) -> dict[str, float]:
        """p50 / p99 / max in µs (NaN when empty)."""
        if self.n == 0:
            return {"p50": math.nan, "p99": math.nan, "max": math.nan}
        p50, p99 = self._values_us(50, 99)
        return {"p50": p50, "p99": p99, "max": self.max_ns / 1e3}

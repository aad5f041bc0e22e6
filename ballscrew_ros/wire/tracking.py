"""State θ and setpoint θ_r of the same sample k, paired whichever arrives first: the tracking error
e = θ − θ_r of an observer (a tracking monitor, the live view); and the figures kept of it (by the controller, of
the samples it answers)."""

from __future__ import annotations

import math
from typing import Any

PENDING_LIMIT = 20_000
"""Halves (states or setpoints) kept waiting for their partner, at most: 20 s at 1 kHz of a stream whose partner
stream stopped."""


class TrackingPairs:
    """Halves of samples waiting for their partner, by sample k.

    Each stream arrives in order of k (one reliable writer), so a half whose partner's stream has already gone
    past k lost its partner and is dropped. However far one stream lags the other (a starved reader takes one
    backlog before the other), no pair is lost, and what waits is the lag alone (at most ``limit``)."""

    def __init__(self, limit: int = PENDING_LIMIT) -> None:
        if limit < 1:
            raise ValueError(f"limit must be >= 1, got {limit}")
        self.limit = limit
        self.states: dict[int, float] = {}  # k → θ whose θ_r has not come yet
        self.refs: dict[int, float] = {}  # k → θ_r whose θ has not come yet

    def state(self, k: int, theta: float) -> tuple[float, float] | None:
        """(θ, θ_r) of sample k if its setpoint came first, else None (the state waits)."""
        theta_r = self._take(self.refs, self.states, k, theta)
        return None if theta_r is None else (theta, theta_r)

    def reference(self, k: int, theta_r: float) -> tuple[float, float] | None:
        """(θ, θ_r) of sample k if its state came first, else None (the setpoint waits)."""
        theta = self._take(self.states, self.refs, k, theta_r)
        return None if theta is None else (theta, theta_r)

    def _take(self, other: dict[int, float], mine: dict[int, float], k: int, value: float) -> float | None:
        partner = other.pop(k, None)
        if partner is None:
            mine[k] = value
        while other and (next(iter(other)) < k or len(other) > self.limit):
            del other[next(iter(other))]  # inserted in order of k, the oldest first: its partner was lost
        while len(mine) > self.limit:
            del mine[next(iter(mine))]
        return partner


class TrackingError:
    """e = θ − θ_r (rad) of the samples the law answered, from what it was given (the fed-back member): the
    figures of bringup's summary, kept where the data already is (no 1 kHz observer needed). Samples may come in
    any order (an observer's pairs): ``final`` is the error of the newest k."""

    def __init__(self) -> None:
        self.first, self.last, self.count = -1, -1, 0
        self.final, self.worst = math.nan, 0.0

    def add(self, k: int, e: float) -> None:
        if not math.isfinite(e):
            return
        if self.count == 0 or k < self.first:
            self.first = k
        if self.count == 0 or k >= self.last:
            self.last, self.final = k, e
        self.count += 1
        self.worst = max(self.worst, abs(e))

    def values(self, l_p: float) -> dict[str, Any]:
        """The diagnostics values: samples tracked, first and last k, final e and max |e| (µm of travel)."""
        um = l_p * 1e6 if self.count else math.nan
        return {"tracked": self.count, "tracked_first": self.first, "tracked_last": self.last,
                "error_final_um": self.final * um, "error_max_um": self.worst * um}  # fmt: skip

"""The controller's sample pairing, pure Python: state k is answered with the reference setpoint for t_k.

States and setpoints arrive on two streams in any interleaving; :class:`SamplePairing` returns the pairs ready to
compute, oldest first, as each arrives. A state whose setpoint is still on its way waits (at most ``backlog``
states: then the oldest is given up); a state whose setpoint will never come (a later one is there already: it
was sent before the controller listened) is dropped, counted ``unanswered``. A repeated state (a lockstep resend)
is a resend, answered again from the last answer and never computed twice; states skipped between two received
(overwritten in a short queue) are counted ``skipped``, and the next pair spans the gap (``steps`` > 1). A stamp
going backwards (the plant restarted) or jumping forward by more than ``max_gap`` samples is a reset: counted
``resets``, everything pending dropped, the setpoints of the new timeline kept. An owner that resynchronises
after a stall skips the states of its backlog (:meth:`skip`) and starts afresh at the first live one
(:meth:`resync`).
"""

from __future__ import annotations

from collections.abc import Callable, MutableMapping
from dataclasses import dataclass, field
from typing import Any

from ballscrew_ros.loop.trajectory import ReferenceSample


@dataclass(frozen=True, slots=True)
class Pair:
    """State k (θ, ω) with its setpoint; ``steps`` sample periods since the last computed sample."""

    k: int
    theta: float
    omega: float
    ref: ReferenceSample
    steps: int


@dataclass(slots=True)
class StateOutcome:
    """What a state brings: a ``resend`` of the last answer, a ``reset`` of the law, the pairs to answer."""

    resend: Any = None
    reset: bool = False
    pairs: list[Pair] = field(default_factory=list)


class SamplePairing:
    """Pairs states with setpoints by sample index; ``counts`` (shared with the owner) gets ``resends``,
    ``resets``, ``skipped`` and ``unanswered``; ``warn(message)`` is told of states given up and of resets."""

    def __init__(
        self,
        max_gap: int,
        backlog: int = 1000,
        counts: MutableMapping[str, int] | None = None,
        warn: Callable[[str], None] | None = None,
    ) -> None:
        self.max_gap, self.backlog = max_gap, backlog
        self.counts = {} if counts is None else counts
        for name in ("resends", "resets", "skipped", "unanswered"):
            self.counts.setdefault(name, 0)
        self.warn = warn or (lambda _message: None)
        self.refs: dict[int, ReferenceSample] = {}
        self.pending: dict[int, tuple[float, float]] = {}  # states waiting for their setpoint
        self.last_k = -1  # last sample answered (:meth:`answered`)
        self.last_answer: Any = None  # what the owner answered for last_k (resent on a repeated state)
        self.last_state = -1  # last state received
        self._paired = -1  # last sample paired
        self.went_back = False  # the last reset was a restart (stamps went back), not a forward jump

    def reference(self, k: int, sample: ReferenceSample) -> None:
        """The setpoint for sample k arrived (then :meth:`drain` gives the pairs it completes)."""
        if k > self.last_k or k == 0:  # else already used (a restart's setpoints start again at 0)
            self.refs[k] = sample

    def state(self, k: int, theta: float, omega: float) -> StateOutcome:
        """State k arrived; a resend, a reset and the pairs now ready."""
        if k == self.last_k and self.last_answer is not None:
            self.counts["resends"] += 1
            return StateOutcome(resend=self.last_answer)
        out = StateOutcome()
        last, self.last_state = self.last_state, k
        if last >= 0 and (k < last or k - last > self.max_gap):
            self._reset(k, last)
            out.reset = True
        elif last >= 0 and k > last + 1:  # states overwritten in the owner's short queue: never answered
            self.counts["skipped"] += k - last - 1
        if not self.pending and k in self.refs:
            out.pairs.append(self._pair(k, theta, omega))
            return out
        self.pending[k] = (theta, omega)
        if len(self.pending) > self.backlog:  # a setpoint that never came: give up on the oldest state
            oldest = min(self.pending)
            del self.pending[oldest]
            self.warn(f"controller: no reference for sample {oldest}: not answered")
        out.pairs += self.drain()
        return out

    def drain(self) -> list[Pair]:
        """The pending states whose setpoints are there, oldest first."""
        out = []
        while self.pending:
            k = min(self.pending)
            if k not in self.refs:
                if not self.refs or max(self.refs) < k:
                    break  # its setpoint is still on its way
                # setpoints arrive in stamp order: a later one is here, so this one was sent before we listened
                del self.pending[k]
                self.counts["unanswered"] += 1
                self.warn(f"controller: no setpoint for sample {k}: not answered")
                continue
            out.append(self._pair(k, *self.pending.pop(k)))
        return out

    def _pair(self, k: int, theta: float, omega: float) -> Pair:
        refs = self.refs
        ref = refs.pop(k)
        while refs:  # the setpoints before k are never used: they arrived in stamp order, so at the front
            j = next(iter(refs))
            if j >= k:
                break
            del refs[j]
        steps = k - self._paired if 0 <= self._paired < k else 1  # > 1: skipped states (ξ, ẑ span the gap)
        self._paired = k
        return Pair(k, theta, omega, ref, steps)

    def skip(self, k: int) -> None:
        """State k arrived and is left unanswered (counted ``skipped``): a stale state of a stalled owner."""
        self.counts["skipped"] += 1
        self.last_state = max(self.last_state, k)

    def resync(self) -> None:
        """The next state starts afresh after skipped ones: nothing older is pending, its pair spans one step."""
        self.pending.clear()
        self._paired = -1

    def answered(self, k: int, answer: Any) -> None:
        """The owner's answer to sample k (resent as is if state k comes again)."""
        self.last_k, self.last_answer = k, answer

    def _reset(self, k: int, last: int) -> None:
        what = "went back" if k < last else f"jumped {k - last} samples"
        self.warn(f"controller: state stamp {what} from sample {last} to {k}: law reset (ξ = 0, ẑ = z_hat0)")
        self.counts["resets"] += 1
        self.went_back = k < last
        self.last_k = self._paired = -1
        self.last_answer = None
        self.pending.clear()
        # keep setpoints of the new timeline only: after a restart (k < last) those beyond ``last`` are the old
        # run's lookahead and would make the new run's first states look already missed
        self.refs = {j: r for j, r in self.refs.items() if j >= k and (k > last or j <= last)}

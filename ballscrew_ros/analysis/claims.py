"""The chapter's §6 claims as verdicts computed from measured figures (never typed in).

Input: ``table[controller][scenario]`` = the dict of :func:`ballscrew_ros.analysis.metrics.summarize` (plus
``amplitude_ratio`` for sines), for controllers ``smc``, ``csmc``, ``fsmc`` and the scenarios of
:data:`ballscrew_ros.loop.trajectory.SCENARIOS`. Output: one :class:`Verdict` per claim. Thresholds are stated
once, here: "zero" error is below the 0.1 µm resolution of the chapter's double ball bar (§7.1); "zero" torque at
rest is below 1 % of F_C (0.0624 N·m); "damped within 0.1 s" is the chapter's own figure.

A claim is judged only on complete data: if a figure it reads is missing or not finite (a run shorter than the
settle window has no settled error, a run without a reversal followed by a full window has no reversal figures),
its verdict is :data:`NOT_EVALUATED` with the reason, never confirmed, partly or refuted.
"""

from __future__ import annotations

import inspect
import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

from ballscrew_ros.analysis import metrics
from ballscrew_ros.control.registry import CONTROLLERS

"""The chapter's three laws, in its order."""

ZERO_ERROR_UM = 0.1
ZERO_TORQUE = 0.0624
DECAY_S = 0.1
STEP = "step_1mm"
SINES = ("sine_0.01mm", "sine_5mm", "sine_1mm_1hz")
HIGH_FREQUENCY = "sine_1mm_1hz"

CONFIRMED, PARTLY, REFUTED, NOT_EVALUATED = "confirmed", "partly", "refuted", "not evaluated"
VERDICTS = (CONFIRMED, PARTLY, REFUTED, NOT_EVALUATED)
"""Every verdict, in the order a count lists them; only the first three judge a claim."""
SETTLE_S = inspect.signature(metrics.summarize).parameters["settle"].default
WHY_MISSING = {
    "settled_max_error_um": f"the run is not longer than the {SETTLE_S:g} s settle window",
    "reversal_peak_um": "no reversal with a full window (half the reversal spacing) after it in the run",
    "reversal_decay_s": "no reversal with a full window (half the reversal spacing) after it in the run",
    "amplitude_ratio": "no amplitude ratio (not a sine run)",
}
"""Why a figure of :func:`~ballscrew_ros.analysis.metrics.summarize` can be NaN, for the reason of a verdict."""

Table = Mapping[str, Mapping[str, Mapping[str, Any]]]


class Verdict(NamedTuple):
    """One claim: its ``key`` (an id), its ``claim`` (the title shown), the ``verdict`` (one of
    :data:`VERDICTS`), the ``figures`` behind it and, when :data:`NOT_EVALUATED`, the ``reason``."""

    key: str
    claim: str
    verdict: str
    figures: dict[str, Any]
    reason: str = ""

    @property
    def evaluated(self) -> bool:
        """Whether the claim was judged (the data to judge it were there)."""
        return self.verdict != NOT_EVALUATED

    @property
    def shown(self) -> str:
        """The verdict as shown: ``not evaluated (<reason>)`` or the verdict itself."""
        return f"{self.verdict} ({self.reason})" if self.reason else self.verdict


def grade(held: int, total: int) -> str:
    """'confirmed' if all ``total`` checks held, 'refuted' if none, else 'partly' (:data:`NOT_EVALUATED` if
    there was nothing to check)."""
    if total == 0:
        return NOT_EVALUATED
    if held == 0:
        return REFUTED
    return CONFIRMED if held == total else PARTLY


def count(verdicts: Sequence[str]) -> str:
    """How many of each verdict, in :data:`VERDICTS` order: ``'2 confirmed, 1 not evaluated'`` (``'none'``)."""
    n = {v: sum(1 for x in verdicts if x == v) for v in VERDICTS}
    return ", ".join(f"{k} {v}" for v, k in n.items() if k) or "none"


def missing_reason(missing: Sequence[tuple[str, str, str]]) -> str:
    """The reason of a :data:`NOT_EVALUATED` verdict from its missing ``(controller, scenario, figure)``."""
    groups: dict[tuple[str, tuple[str, ...]], list[str]] = {}
    by_figure: dict[tuple[str, str], list[str]] = {}
    for c, s, k in missing:
        by_figure.setdefault((k, s), []).append(c)
    for (k, s), cs in by_figure.items():
        groups.setdefault((k, tuple(dict.fromkeys(cs))), []).append(s)
    parts = [
        f"no {k} for {', '.join(c.upper() for c in cs)} on {', '.join(ss)}: "
        f"{WHY_MISSING.get(k, 'not a finite figure of the run')}"
        for (k, cs), ss in groups.items()
    ]
    return "; ".join(parts)


class _Figures:
    """Reads figures of a table and notes each one that is missing or not finite."""

    def __init__(self, table: Table) -> None:
        self.table = table
        self.missing: list[tuple[str, str, str]] = []

    def __call__(self, c: str, s: str, k: str) -> float:
        v = self.table[c][s].get(k)
        x = float(v) if isinstance(v, numbers.Real) and not isinstance(v, bool) else math.nan
        if not math.isfinite(x):
            self.missing.append((c, s, k))
        return x

    def verdict(self, key: str, claim: str, held: int, total: int, figures: dict[str, Any]) -> Verdict:
        """The claim's verdict, :data:`NOT_EVALUATED` (and the reason) if a figure it read was missing."""
        missing, self.missing = self.missing, []
        if missing:
            return Verdict(key, claim, NOT_EVALUATED, figures, missing_reason(missing))
        return Verdict(key, claim, grade(held, total), figures)


def evaluate(table: Table) -> list[Verdict]:
    """Verdicts on the §6 claims from the measured table (see the module docstring for the inputs and for
    :data:`NOT_EVALUATED`). Raises ValueError if the table lacks a run."""
    missing = [(c, s) for c in CONTROLLERS for s in (STEP, *SINES) if s not in table.get(c, {})]
    if missing:
        raise ValueError(f"table lacks runs {missing}")
    out: list[Verdict] = []
    fig = _Figures(table)

    # 1. Step: SMC has the maximum positioning error, FSMC the minimum.
    pe = {c: fig(c, STEP, "settled_max_error_um") for c in CONTROLLERS}
    held = int(pe["smc"] >= max(pe["csmc"], pe["fsmc"])) + int(pe["fsmc"] <= min(pe["smc"], pe["csmc"]))
    out.append(fig.verdict("step_ranking", "step: SMC has the largest positioning error, FSMC the smallest",
                           held, 2, {"settled_max_error_um": pe}))  # fmt: skip

    # 2. Step: SMC keeps a steady-state error; CSMC and FSMC remove it.
    ss = {c: fig(c, STEP, "steady_state_abs_error_um") for c in CONTROLLERS}
    held = int(ss["smc"] > ZERO_ERROR_UM) + sum(ss[c] <= ZERO_ERROR_UM for c in ("csmc", "fsmc"))
    out.append(fig.verdict("step_steady_state", "step: steady-state error with SMC, none with CSMC and FSMC",
                           held, 3, {"steady_state_abs_error_um": ss,
                                     "zero_below_um": ZERO_ERROR_UM}))  # fmt: skip

    # 3. Step: torque at rest non-zero for SMC and CSMC, about zero (with oscillation) for FSMC.
    rest = {c: fig(c, STEP, "rest_torque_mean") for c in CONTROLLERS}
    osc = table["fsmc"][STEP].get("rest_torque_std", math.nan)  # shown, not judged
    held = sum(abs(rest[c]) > ZERO_TORQUE for c in ("smc", "csmc")) + int(abs(rest["fsmc"]) <= ZERO_TORQUE)
    out.append(fig.verdict("rest_torque", "step: input stays non-zero at rest for SMC/CSMC, ≈ 0 for FSMC",
                           held, 3, {"rest_torque_mean": rest, "fsmc_rest_torque_std": osc,
                                     "zero_below": ZERO_TORQUE}))  # fmt: skip

    # 4. Tracking error ranking SMC > CSMC > FSMC on every sine.
    rms = {s: {c: fig(c, s, "rms_error_um") for c in CONTROLLERS} for s in SINES}
    held = sum(r["smc"] > r["csmc"] > r["fsmc"] for r in rms.values())
    out.append(fig.verdict("tracking_ranking", "sines: tracking error SMC > CSMC > FSMC",
                           held, len(SINES), {"rms_error_um": rms}))  # fmt: skip

    # 5. Chatter ranking: SMC and CSMC chatter, FSMC's input is the smoothest.
    tv = {s: {c: fig(c, s, "chatter") for c in CONTROLLERS} for s in SINES}
    held = sum(r["fsmc"] < min(r["smc"], r["csmc"]) for r in tv.values())
    out.append(fig.verdict("fsmc_smoothest", "sines: FSMC's input is the smoothest (least total variation)",
                           held, len(SINES), {"chatter_N_m_per_s": tv}))  # fmt: skip

    # 6. CSMC's error peaks at the reversals.
    held = 0
    figs: dict[str, Any] = {}
    for s in SINES:
        peak, worst = fig("csmc", s, "reversal_peak_um"), fig("csmc", s, "settled_max_error_um")
        figs[s] = {"reversal_peak_um": peak, "settled_max_error_um": worst}
        held += int(peak >= 0.9 * worst)
    out.append(fig.verdict("csmc_reversal_peaks", "sines: CSMC's largest errors are at the reversals",
                           held, len(SINES), figs))  # fmt: skip

    # 7. FSMC's reversal error is damped within 0.1 s.
    dec = {s: fig("fsmc", s, "reversal_decay_s") for s in SINES}
    held = sum(d < DECAY_S for d in dec.values())
    out.append(fig.verdict("fsmc_reversal_decay", "sines: FSMC's reversal error is damped in < 0.1 s",
                           held, len(SINES), {"reversal_decay_s": dec}))  # fmt: skip

    # 8. The high-frequency sine is the hardest for every controller, and its amplitude shrinks.
    figs = {}
    held = 0
    for c in CONTROLLERS:
        hf = fig(c, HIGH_FREQUENCY, "rms_error_um")
        others = max(fig(c, s, "rms_error_um") for s in SINES if s != HIGH_FREQUENCY)
        ratio = fig(c, HIGH_FREQUENCY, "amplitude_ratio")
        figs[c] = {"rms_hf_um": hf, "rms_other_max_um": others, "amplitude_ratio": ratio}
        held += int(hf > others and ratio < 1.0)
    out.append(fig.verdict("high_frequency_hardest", "sin 2πt is the hardest sine and its amplitude shrinks",
                           held, 3, figs))  # fmt: skip
    return out

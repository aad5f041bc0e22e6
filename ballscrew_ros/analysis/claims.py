"""The chapter's §6 claims as verdicts computed from measured figures (never typed in).

Input: ``table[controller][scenario]`` = the dict of :func:`ballscrew_ros.analysis.metrics.summarize` (plus
``amplitude_ratio`` for sines), for controllers ``smc``, ``csmc``, ``fsmc`` and the scenarios of
:data:`ballscrew_ros.loop.trajectory.SCENARIOS`. Output: one :class:`Verdict` per claim. Thresholds are stated
once, here: "zero" error is below the 0.1 µm resolution of the chapter's double ball bar (§7.1); "zero" torque at
rest is below 1 % of F_C (0.0624 N·m); "damped within 0.1 s" is the chapter's own figure.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

from ballscrew_ros.control.registry import CONTROLLERS

LAWS = tuple(CONTROLLERS)
"""The chapter's three laws, in its order."""

ZERO_ERROR_UM = 0.1
ZERO_TORQUE = 0.0624
DECAY_S = 0.1
STEP = "step_1mm"
SINES = ("sine_0.01mm", "sine_5mm", "sine_1mm_1hz")
HIGH_FREQUENCY = "sine_1mm_1hz"

Table = Mapping[str, Mapping[str, Mapping[str, Any]]]


class Verdict(NamedTuple):
    key: str
    claim: str
    verdict: str  # confirmed | partly | refuted
    figures: dict[str, Any]


def _grade(held: int, total: int) -> str:
    if total == 0 or held == 0:
        return "refuted"
    return "confirmed" if held == total else "partly"


def evaluate(table: Table) -> list[Verdict]:
    """Verdicts on the §6 claims from the measured table (see the module docstring for the inputs)."""
    missing = [(c, s) for c in LAWS for s in (STEP, *SINES) if s not in table.get(c, {})]
    if missing:
        raise ValueError(f"table lacks runs {missing}")
    out: list[Verdict] = []

    def fig(c: str, s: str, k: str) -> float:
        return float(table[c][s][k])

    # 1. Step: SMC has the maximum positioning error, FSMC the minimum.
    pe = {c: fig(c, STEP, "settled_max_error_um") for c in LAWS}
    held = int(pe["smc"] >= max(pe["csmc"], pe["fsmc"])) + int(pe["fsmc"] <= min(pe["smc"], pe["csmc"]))
    out.append(Verdict("step_ranking", "step: SMC has the largest positioning error, FSMC the smallest",
                       _grade(held, 2), {"settled_max_error_um": pe}))  # fmt: skip

    # 2. Step: SMC keeps a steady-state error; CSMC and FSMC remove it.
    ss = {c: fig(c, STEP, "steady_state_abs_error_um") for c in LAWS}
    held = int(ss["smc"] > ZERO_ERROR_UM) + sum(ss[c] <= ZERO_ERROR_UM for c in ("csmc", "fsmc"))
    out.append(Verdict("step_steady_state", "step: steady-state error with SMC, none with CSMC and FSMC",
                       _grade(held, 3), {"steady_state_abs_error_um": ss, "zero_below_um": ZERO_ERROR_UM}),
               )  # fmt: skip

    # 3. Step: torque at rest non-zero for SMC and CSMC, about zero (with oscillation) for FSMC.
    rest = {c: fig(c, STEP, "rest_torque_mean") for c in LAWS}
    osc = fig("fsmc", STEP, "rest_torque_std")
    held = sum(abs(rest[c]) > ZERO_TORQUE for c in ("smc", "csmc")) + int(abs(rest["fsmc"]) <= ZERO_TORQUE)
    out.append(Verdict("rest_torque", "step: input stays non-zero at rest for SMC/CSMC, ≈ 0 for FSMC",
                       _grade(held, 3), {"rest_torque_mean": rest, "fsmc_rest_torque_std": osc,
                                         "zero_below": ZERO_TORQUE}))  # fmt: skip

    # 4. Tracking error ranking SMC > CSMC > FSMC on every sine.
    rms = {s: {c: fig(c, s, "rms_error_um") for c in LAWS} for s in SINES}
    held = sum(r["smc"] > r["csmc"] > r["fsmc"] for r in rms.values())
    out.append(Verdict("tracking_ranking", "sines: tracking error SMC > CSMC > FSMC",
                       _grade(held, len(SINES)), {"rms_error_um": rms}))  # fmt: skip

    # 5. Chatter ranking: SMC and CSMC chatter, FSMC's input is the smoothest.
    tv = {s: {c: fig(c, s, "chatter") for c in LAWS} for s in SINES}
    held = sum(r["fsmc"] < min(r["smc"], r["csmc"]) for r in tv.values())
    out.append(Verdict("fsmc_smoothest", "sines: FSMC's input is the smoothest (least total variation)",
                       _grade(held, len(SINES)), {"chatter_N_m_per_s": tv}))  # fmt: skip

    # 6. CSMC's error peaks at the reversals.
    held = 0
    figs: dict[str, Any] = {}
    for s in SINES:
        peak, worst = fig("csmc", s, "reversal_peak_um"), fig("csmc", s, "settled_max_error_um")
        figs[s] = {"reversal_peak_um": peak, "settled_max_error_um": worst}
        held += int(peak >= 0.9 * worst)
    out.append(Verdict("csmc_reversal_peaks", "sines: CSMC's largest errors are at the reversals",
                       _grade(held, len(SINES)), figs))  # fmt: skip

    # 7. FSMC's reversal error is damped within 0.1 s.
    dec = {s: fig("fsmc", s, "reversal_decay_s") for s in SINES}
    held = sum(d < DECAY_S for d in dec.values())
    out.append(Verdict("fsmc_reversal_decay", "sines: FSMC's reversal error is damped in < 0.1 s",
                       _grade(held, len(SINES)), {"reversal_decay_s": dec}))  # fmt: skip

    # 8. The high-frequency sine is the hardest for every controller, and its amplitude shrinks.
    figs = {}
    held = 0
    for c in LAWS:
        hf = fig(c, HIGH_FREQUENCY, "rms_error_um")
        others = max(fig(c, s, "rms_error_um") for s in SINES if s != HIGH_FREQUENCY)
        ratio = fig(c, HIGH_FREQUENCY, "amplitude_ratio")
        figs[c] = {"rms_hf_um": hf, "rms_other_max_um": others, "amplitude_ratio": ratio}
        held += int(hf > others and ratio < 1.0)
    out.append(Verdict("high_frequency_hardest", "sin 2πt is the hardest sine and its amplitude shrinks",
                       _grade(held, 3), figs))  # fmt: skip
    return out

"""Figures of a gain-tuning study (``tune``): the optimisation history and the parameter importances.

Drawn from the study's trials with matplotlib Agg (headless, no pyplot state), as :mod:`.plots`; the importances
are optuna's (:func:`optuna.importance.get_param_importances` with PED-ANOVA, which needs no scikit-learn, as
fANOVA would) over the feasible complete trials.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

DIVERGED = 1e9
"""Objective values at or above this are diverged trials (``studies.tune.DIVERGED``): left out."""


def _figure(width: float = 7.0, height: float = 4.0) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=110, layout="constrained")


def plot_history(study: Any, out: Path, objective: str = "objective") -> Path:
    """Every complete trial's objective (feasible: filled, infeasible: hollow), the chapter's gains (trial 0) and
    the best feasible value so far, against the trial number; to PNG ``out``."""
    from optuna.trial import TrialState

    trials = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)) if t.value < DIVERGED]
    fig = _figure()
    ax = fig.add_subplot()
    ok = [t for t in trials if all(c <= 0.0 for c in t.constraints.values())]
    bad = [t for t in trials if t not in ok]
    ax.scatter([t.number for t in ok], [t.value for t in ok], s=14, color="tab:blue", label="feasible")
    ax.scatter(
        [t.number for t in bad],
        [t.value for t in bad],
        s=14,
        facecolors="none",
        edgecolors="tab:red",
        label="constraint broken",
    )
    best, xs, ys = float("inf"), [], []
    for t in sorted(ok, key=lambda t: t.number):
        best = min(best, t.value)
        xs.append(t.number)
        ys.append(best)
    if xs:
        ax.step(xs, ys, where="post", color="k", lw=1.2, label="best feasible")
    chapter = [t for t in trials if t.user_attrs.get("chapter")]
    if chapter:
        ax.axhline(chapter[0].value, color="tab:green", ls="--", lw=1, label="chapter's gains")
    ax.set_xlabel("trial")
    ax.set_ylabel(objective)
    if trials and min(t.value for t in trials) > 0:
        ax.set_yscale("log")
    ax.set_title(f"optimisation history ({len(trials)} trials)")
    ax.legend(fontsize=8)
    fig.savefig(out, format="png")
    return out


def importances(study: Any) -> dict[str, float]:
    """optuna's parameter importances (PED-ANOVA) over the feasible, not diverged complete trials; {} if < 2."""
    import optuna
    from optuna.trial import TrialState

    def usable(t: Any) -> bool:
        return t.value < DIVERGED and all(c <= 0.0 for c in t.constraints.values())

    kept = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)) if usable(t)]
    if len({tuple(sorted(t.params.items())) for t in kept}) < 2:
        return {}
    feasible = optuna.create_study(direction="minimize")
    feasible.add_trials(kept)
    with warnings.catch_warnings():  # PED-ANOVA is marked experimental
        warnings.simplefilter("ignore")
        evaluator = optuna.importance.PedAnovaImportanceEvaluator()
        return dict(optuna.importance.get_param_importances(feasible, evaluator=evaluator))


def plot_importance(values: dict[str, float], out: Path) -> Path:
    """The parameter importances as horizontal bars, to PNG ``out``."""
    fig = _figure(6.0, 0.6 + 0.5 * max(1, len(values)))
    ax = fig.add_subplot()
    names = list(values)[::-1]
    ax.barh(names, [values[n] for n in names], color="tab:blue")
    ax.set_xlabel("importance (PED-ANOVA, sums to 1)")
    ax.set_title("parameter importance")
    fig.savefig(out, format="png")
    return out

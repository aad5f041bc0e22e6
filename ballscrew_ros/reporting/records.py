"""The runs of the report: one :class:`RunRecord` per closed-loop run, from the offline simulator
(:func:`record_from_sim`) or a recorded bag (:func:`record_from_bag`), and the figures table the §6 verdicts
read (:func:`figures_table`)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ballscrew_ros.analysis.metrics import UM
from ballscrew_ros.control.registry import CONTROLLERS
from ballscrew_ros.loop.trajectory import SCENARIOS

__all__ = [
    "UM",
    "FiguresTable",
    "RunRecord",
    "figures_table",
    "paired_figures",
    "record_from_bag",
    "record_from_sim",
    "run_order",
]

FiguresTable = dict[str, dict[str, dict[str, Any]]]
"""``table[controller][scenario]`` = figures of merit."""
SIM_ARRAYS = {"t": "t", "error_m": "error_travel", "torque": "torque", "x": "x", "x_r": "x_reference",
              "omega_r": "reference_omega"}  # fmt: skip
"""The sample arrays of a record (the names a bag's ``Run`` also has) and the ``SimResult`` attribute of each."""


@dataclass(frozen=True, eq=False)
class RunRecord:
    """One closed-loop run, whatever produced it: samples ``t`` (s), tracking error ``error_m`` = x − x_r (m),
    control input ``torque`` (N·m), travel ``x`` and ``x_r`` (m), reference speed ``omega_r`` (rad/s), and its
    figures of merit (:func:`ballscrew_ros.analysis.metrics.summarize`). Duck-types the
    :class:`ballscrew_ros.bag.Run` attributes that :func:`ballscrew_ros.analysis.plots.plot_runs` reads."""

    controller: str
    scenario: str
    source: str
    rate_hz: float
    t: np.ndarray
    error_m: np.ndarray
    torque: np.ndarray
    x: np.ndarray
    x_r: np.ndarray
    omega_r: np.ndarray
    figures: dict[str, Any]
    reference: dict[str, Any] = field(default_factory=dict)
    path: str | None = None
    checks: dict[str, Any] = field(default_factory=dict)


def record_from_sim(result: Any, scenario: str, source: str = "offline") -> RunRecord:
    """A :class:`RunRecord` of a :class:`ballscrew_ros.loop.sim.SimResult` (figures by
    ``sim.scenario_figures``)."""
    from ballscrew_ros.analysis.metrics import scenario_figures

    arrays = {k: getattr(result, name) for k, name in SIM_ARRAYS.items()}
    figures, reference = scenario_figures(result), dict(result.reference_description)
    return RunRecord(result.controller, scenario, source, float(result.rate_hz), **arrays, figures=figures,
                     reference=reference)  # fmt: skip


def record_from_bag(
    run: Any, source: str = "ROS graph", scenario: str | None = None, until: float | None = None
) -> RunRecord:
    """A :class:`RunRecord` of a :class:`ballscrew_ros.bag.Run`, its figures by
    :func:`ballscrew_ros.analysis.bag_figures.run_figures` on the rows with error and torque.

    ``until`` (s) keeps only samples t < until: the n = duration/T samples an offline run of that duration has
    (a lockstep graph also answers the final state t = n·T). ``scenario`` names the run and supplies the
    reference when the bag lost its run description.
    """
    from ballscrew_ros.analysis.bag_figures import reference_description, run_figures, scenario_name, usable_rows

    ok = usable_rows(run, until)
    ref = reference_description(run)
    if not ref and scenario in SCENARIOS:  # the bag lost its run description: the caller knows the reference
        ref = SCENARIOS[scenario].describe()
    arrays = {k: getattr(run, k)[ok] for k in SIM_ARRAYS}
    return RunRecord(run.controller, scenario or scenario_name(run), source, 1.0 / run.dt, **arrays,
                     figures=run_figures(run, ok, ref), reference=ref, path=str(run.path))  # fmt: skip


def figures_table(records: Iterable[RunRecord]) -> FiguresTable:
    """``table[controller][scenario]`` = figures, the input of :func:`ballscrew_ros.analysis.claims.evaluate`.

    Raises ValueError on two runs of the same controller and scenario.
    """
    table: FiguresTable = {}
    for r in records:
        row = table.setdefault(r.controller, {})
        if r.scenario in row:
            raise ValueError(f"two runs of {r.controller} on {r.scenario}")
        row[r.scenario] = r.figures
    return table


def run_order(r: RunRecord) -> tuple[int, int]:
    """Sort key: controller (:data:`CONTROLLERS`), then scenario (``SCENARIOS``); unknown ones last."""
    c = list(CONTROLLERS).index(r.controller) if r.controller in CONTROLLERS else 9
    s = list(SCENARIOS).index(r.scenario) if r.scenario in SCENARIOS else 9
    return c, s


def paired_figures(
    near: FiguresTable, networked: FiguresTable, by_scenario: bool = False
) -> list[tuple[str, str, dict[str, Any], dict[str, Any]]]:
    """``(controller, scenario, near figures, networked figures)`` of every run in both tables, controller-major
    (scenario-major if ``by_scenario``)."""
    pairs = [(c, s) for c in CONTROLLERS for s in SCENARIOS]
    if by_scenario:
        pairs = [(c, s) for s in SCENARIOS for c in CONTROLLERS]
    return [
        (c, s, near[c][s], networked[c][s]) for c, s in pairs if s in near.get(c, {}) and s in networked.get(c, {})
    ]

"""The chapter's table: its three laws on its four scenarios offline (§6), as figures of merit."""

from __future__ import annotations

from typing import Any

from ballscrew_ros.analysis.metrics import scenario_figures
from ballscrew_ros.control import CONTROLLERS, ControllerConfig
from ballscrew_ros.loop.sim import SCENARIO_DURATIONS, axis_arguments, run, starts_on_reference
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.physics.axis_file import AxisDescription


def run_scenarios(
    controllers: tuple[str, ...] = tuple(CONTROLLERS),
    rate_hz: float = 1000.0,
    durations: dict[str, float] | None = None,
    time_scale: float = 1.0,
    scenarios: tuple[str, ...] | None = None,
    axis: AxisDescription | None = None,
    **overrides: Any,
) -> dict[str, dict[str, dict[str, Any]]]:
    """The chapter's controllers × scenarios table of figures: ``table[controller][scenario]``.

    Sines start on the reference (no start-up transient), the step from rest. ``overrides`` go to every
    controller's :meth:`ControllerConfig.for_controller`; ``time_scale`` shortens all durations (tests).
    A diverging run raises :class:`SimulationDiverged`. ``axis`` (an axis file) is the plant of every run
    (:func:`~ballscrew_ros.loop.sim.axis_arguments`; default: Table 1 with the true friction).
    """
    durations = {**SCENARIO_DURATIONS, **(durations or {})}
    table: dict[str, dict[str, dict[str, Any]]] = {}
    for name in controllers:
        base = ControllerConfig.for_controller(name, **overrides)
        table[name] = {}
        for scenario, ref in SCENARIOS.items():
            if scenarios is not None and scenario not in scenarios:
                continue
            cfg, plant = (base, {}) if axis is None else axis_arguments(axis, base)
            res = run(
                name,
                ref,
                durations[scenario] * time_scale,
                rate_hz,
                cfg,
                start_on_reference=starts_on_reference(ref),
                **plant,
            )
            table[name][scenario] = scenario_figures(res)
    return table

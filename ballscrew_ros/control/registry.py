"""Registry of the laws by name, construction, and the bumpless runtime switch."""

from __future__ import annotations

from ballscrew_ros.control.base import Controller
from ballscrew_ros.control.config import ControllerConfig
from ballscrew_ros.control.csmc import CSMC
from ballscrew_ros.control.fsmc import FSMC
from ballscrew_ros.control.kernel import LAW_CODES
from ballscrew_ros.control.samples import ReferenceSample
from ballscrew_ros.control.smc import SMC

CONTROLLERS: dict[str, type[Controller]] = {cls.name: cls for cls in (SMC, CSMC, FSMC)}
"""``smc``, ``csmc``, ``fsmc``: the one list of the laws, in the chapter's order."""
assert list(CONTROLLERS) == list(LAW_CODES), "every law needs its kernel code"


def make_controller(name: str, config: ControllerConfig | None = None) -> Controller:
    """Build law ``name``; ``config`` defaults to ``ControllerConfig.for_controller(name)`` (the §6 gains)."""
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; choose one of {sorted(CONTROLLERS)}") from None
    return cls(ControllerConfig.for_controller(name) if config is None else config)


def switch_controller(current: Controller, name: str, config: ControllerConfig | None = None) -> Controller:
    """A new law that takes over ξ, e_{k−1} and ẑ of ``current``: no torque jump beyond the new law's own.

    The new config must keep the sample period of the old one (ξ and ẑ were integrated at it).
    """
    new = make_controller(name, config)
    if abs(new.config.dt - current.config.dt) > 1e-12 * current.config.dt:
        raise ValueError(f"switch must keep dt={current.config.dt}, got {new.config.dt}")
    new.load_state(current.state)
    return new


def warm_up(dt: float) -> None:
    """Run one sample of every law on a throw-away instance, so the first real sample (or a run-time switch) does
    not pay the one-off cost of loading the compiled fuzzy inference (≈ 1 s here) while the loop waits."""
    for name in CONTROLLERS:
        law = make_controller(name, ControllerConfig.for_controller(name, dt=dt))
        law.compute(0.0, 0.0, 0.0, ReferenceSample(0.0, 0.0, 0.0))
        law.compute(dt, 1e-6, 1e-3, ReferenceSample(0.0, 0.0, 0.0))

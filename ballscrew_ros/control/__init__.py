"""Friction-compensating sliding-mode controllers of the chapter: SMC (9-11), CSMC (14-15), FSMC (17).

Pure Python/numpy (numba for the fuzzy inference); no rclpy. See ``doc/control_design.md``. The laws (and with
them numba) are imported on first use of a name of :mod:`~ballscrew_ros.control.registry`, so a node that reads
only the configuration (the manager, the reference) never loads the compiler.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ballscrew_ros.control.base import Controller, ControllerState, ControlOutput, limit_torque
from ballscrew_ros.control.config import ControllerConfig

if TYPE_CHECKING:
    from ballscrew_ros.control.registry import CONTROLLERS, make_controller, switch_controller, warm_up

_LAZY = ("CONTROLLERS", "make_controller", "switch_controller", "warm_up")

__all__ = [
    "CONTROLLERS",
    "ControlOutput",
    "Controller",
    "ControllerConfig",
    "ControllerState",
    "limit_torque",
    "make_controller",
    "switch_controller",
    "warm_up",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module("ballscrew_ros.control.registry"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

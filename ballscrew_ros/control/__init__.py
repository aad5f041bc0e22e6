"""Friction-compensating sliding-mode controllers of the chapter: SMC (9-11), CSMC (14-15), FSMC (17).

Pure Python/numpy, the laws compiled with numba (:mod:`~ballscrew_ros.control.kernel`); no rclpy. See
``doc/control_design.md``. The laws (and with them numba) are imported on first use of :class:`Controller` or a
name of :mod:`~ballscrew_ros.control.registry`, so a node that reads only the configuration (the manager, the
reference) never loads the compiler.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ballscrew_ros.control.config import ControllerConfig
from ballscrew_ros.control.samples import ControllerState, ControlOutput, limit_torque

if TYPE_CHECKING:
    from ballscrew_ros.control.base import Controller
    from ballscrew_ros.control.registry import CONTROLLERS, make_controller, switch_controller, warm_up

_LAZY = {"Controller": "base", "CONTROLLERS": "registry", "make_controller": "registry",
         "switch_controller": "registry", "warm_up": "registry"}  # fmt: skip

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
        return getattr(importlib.import_module(f"ballscrew_ros.control.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

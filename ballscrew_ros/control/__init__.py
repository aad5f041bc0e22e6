"""Friction-compensating sliding-mode controllers of the chapter: SMC (9-11), CSMC (14-15), FSMC (17).

Pure Python/numpy (numba for the fuzzy inference); no rclpy. See ``doc/control_design.md``.
"""

from ballscrew_ros.control.base import Controller, ControllerState, ControlOutput, limit_torque
from ballscrew_ros.control.config import ControllerConfig
from ballscrew_ros.control.registry import CONTROLLERS, make_controller, switch_controller, warm_up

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

"""A declared parameter holding a list of numbers (a ROS DOUBLE_ARRAY): :class:`FloatList`.

:class:`~ballscrew_ros.nodes.parameters.Param` knows integer lists only; the trapezoid reference's plateau speeds
and the torque source's frequencies are real numbers. The descriptor is dynamically typed, so ``-p
name:=[1, 2.5]`` (integers among them) is taken as well as ``[1.0, 2.5]``; the values reach the node as floats.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor

from ballscrew_ros import bounds
from ballscrew_ros.nodes.parameters import Param


@dataclass(frozen=True)
class FloatList(Param):
    """A list of finite numbers, each within ``lo``/``hi`` (inclusive) if given, at least ``min_len`` long."""

    min_len: int = 1

    @property
    def kind(self) -> type:
        return tuple

    def constraints(self) -> list[str]:
        each = bounds.rule(self.lo, self.hi)
        out = [f"list of >= {self.min_len} numbers" + (f", each {each}" if each else "")]
        return out + ["set while not active; applies at the next ~/reset"] * self.per_run

    def descriptor(self) -> ParameterDescriptor:
        d = super().descriptor()
        d.dynamic_typing = True  # DOUBLE_ARRAY or INTEGER_ARRAY (``[1, 2]``); checked below
        return d

    def check(self, value: Any) -> str | None:
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
            return f"{self.name} must be a list of numbers, got {value!r}"
        values = list(value)
        if len(values) < self.min_len:
            return f"{self.name} must hold at least {self.min_len} value(s), got {values!r}"
        for i, v in enumerate(values):
            why = bounds.violation(f"{self.name}[{i}]", v, self.lo, self.hi)
            if why:
                return why
        return None


def floats(value: Any) -> tuple[float, ...]:
    """A FloatList parameter's value (a list, tuple or array.array) as a tuple of floats."""
    return tuple(float(v) for v in value)

"""ballscrew_ros: a networked ball-screw servo axis with LuGre friction and sliding-mode controllers.

The numeric core (``physics``, ``control``, ``loop``, ``analysis``, ``wire``, ``bag``) is pure Python + numpy
and never imports rclpy; the ROS 2 executables in ``nodes`` are thin shells over it, ``graph`` starts them.

Oldest supported libraries: those of a ROS 2 Jazzy install (Ubuntu 24.04): numpy 1.26, numba 0.59 (checked
here, at import) and scipy 1.11 (checked by :func:`require` where scipy is imported: the LSODA ground truth
and the DBB analysis). The check reads installed metadata only; it imports none of them.
"""

from __future__ import annotations

import re
from importlib import metadata

__version__ = "0.1.0"

MINIMUM_VERSIONS: dict[str, tuple[int, ...]] = {"numpy": (1, 26), "numba": (0, 59), "scipy": (1, 11)}


def _release(version: str) -> tuple[int, ...]:
    """The leading numeric release of a version string: '1.26.4' → (1, 26, 4), '2.0.0rc1' → (2, 0, 0)."""
    parts = []
    for part in version.split("."):
        match = re.match(r"\d+", part)
        if match is None:
            break
        parts.append(int(match.group()))
        if match.end() != len(part):
            break
    return tuple(parts)


def require(distribution: str) -> None:
    """Raise ImportError if ``distribution`` is installed older than :data:`MINIMUM_VERSIONS` says.

    A distribution that is not installed passes: its own import then fails with its own message.
    """
    try:
        installed = metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return
    needed = MINIMUM_VERSIONS[distribution]
    if _release(installed) < needed:
        raise ImportError(
            f"ballscrew_ros needs {distribution} >= {'.'.join(map(str, needed))}, "
            f"but {distribution} {installed} is installed"
        )


require("numpy")
require("numba")

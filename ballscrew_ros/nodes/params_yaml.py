"""The shipped params files ``config/<node>.yaml``, written from the nodes' parameter tables (:class:`Param`), so
that they never drift from what a node declares: every parameter with its default, its description and its
constraints as comments (what ``<node> --help`` says); an optional parameter left unset (``lam``: the §6 value of
the active law) is a comment only.

``python -m ballscrew_ros.nodes.params_yaml`` writes them; ``--check`` says which differ (exit 1). A node's
defaults can follow the environment (``$BALLSCREW_THREAD_PRIORITY``), so both run without it.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import textwrap
from pathlib import Path
from typing import Any

from ballscrew_ros.loop import realtime
from ballscrew_ros.nodes.parameters import Param

NODES = ("plant", "controller", "reference")
"""The nodes whose params file is shipped in ``config/`` (the launch file reads them)."""
CONFIG = Path(__file__).resolve().parents[2] / "config"
WIDTH = 115


def scalar(value: Any) -> str:
    """``value`` as YAML that rcl reads back with the parameter's own type (a float keeps its dot, a string
    that YAML would take for a bool or a number is quoted)."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a YAML string
    return json.dumps(value)


def render(exe: str, params: tuple[Param, ...]) -> str:
    """The params file of node ``exe``: a wildcard node key (``/**/exe``: a namespace still picks it up)."""
    lines = [
        f"# Parameters of the {exe} node with their defaults:",
        f"#   ros2 run ballscrew_ros {exe} --ros-args --params-file config/{exe}.yaml",
        f"# Written from the node's parameter table by python -m ballscrew_ros.nodes.params_yaml ({exe} --help",
        "# says the same).",
        f"/**/{exe}:",
        "  ros__parameters:",
    ]
    for p in params:
        notes = "; ".join([p.description, *p.constraints(), *["start-up only"] * p.read_only])
        lines += textwrap.wrap(notes, WIDTH, initial_indent="    # ", subsequent_indent="    #   ")
        if p.default is None or p.default == []:
            lines.append(f"    # {p.name}: (unset)")
        else:
            lines.append(f"    {p.name}: {scalar(p.default)}")
    return "\n".join(lines) + "\n"


def expected() -> dict[Path, str]:
    """Each shipped params file and the text it must have (``$BALLSCREW_THREAD_PRIORITY`` unset)."""
    if os.environ.get(realtime.PRIORITY_ENV) not in (None, str(realtime.DEFAULT_PRIORITY)):
        raise RuntimeError(f"run without {realtime.PRIORITY_ENV}: the files hold the nodes' own defaults")
    out = {}
    for exe in NODES:
        module = importlib.import_module(f"ballscrew_ros.nodes.{exe}")
        out[CONFIG / f"{exe}.yaml"] = render(exe, tuple(module.PARAMS))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ballscrew_ros.nodes.params_yaml", description=__doc__)
    ap.add_argument("--check", action="store_true", help="exit 1 naming the files that differ; write nothing")
    args = ap.parse_args(argv)
    stale = [path for path, text in expected().items() if not path.is_file() or path.read_text() != text]
    if args.check:
        for path in stale:
            print(f"{path} differs from the node's parameter table: run python -m ballscrew_ros.nodes.params_yaml",
                  file=sys.stderr)  # fmt: skip
        return 1 if stale else 0
    for path, text in expected().items():
        path.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

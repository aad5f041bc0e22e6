"""The ``--params-file`` files given to a node: their paths in the ``--ros-args`` (:func:`params_files`), their
node keys as rcl reads them (:func:`read_params_file`), and the check that every key names a node of the package
and that this node is given something (:func:`check_node_keys`) — rcl itself ignores a key that matches nothing.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ballscrew_ros import yaml_file


def params_files(argv: Sequence[str]) -> list[Path]:
    """The ``--params-file`` paths of the ``--ros-args`` sections of ``argv`` (what rcl reads)."""
    files, inside = [], False
    for i, arg in enumerate(argv):
        if arg == "--ros-args":
            inside = True
        elif arg == "--":
            inside = False
        elif inside and arg == "--params-file" and i + 1 < len(argv):
            files.append(Path(argv[i + 1]))
    return files


def _node_keys(tree: Mapping[Any, Any], prefix: str = "") -> list[str]:
    """The node keys of a params file as rcl reads them: nested keys join into a namespace up to a
    ``ros__parameters`` (``x: {plant: {ros__parameters: ...}}`` is ``/x/plant``)."""
    keys = []
    for key, value in tree.items():
        if key == "ros__parameters":
            keys.append(prefix or "/")
        elif isinstance(value, Mapping):
            keys += _node_keys(value, f"{prefix.rstrip('/')}/{str(key).strip('/')}")
    return keys


def read_params_file(path: Path) -> list[str]:
    """The node keys of the params file ``path``; ValueError with a one-line reason if it cannot be read or is
    not YAML of node keys (rcl would end in an RCLError traceback)."""
    tree = yaml_file.load(path, "--params-file")
    keys = _node_keys(tree) if isinstance(tree, Mapping) else []
    if not keys:
        raise ValueError(f"--params-file {path}: no node key with ros__parameters (expected 'NODE: "
                         f"{{ros__parameters: {{name: value}}}}')")  # fmt: skip
    return keys


def _key_pattern(key: str) -> re.Pattern[str]:
    """A node key as rcl matches it against fully qualified names: ``/**`` any number of tokens, ``*`` one."""
    pattern = re.escape("/" + key.lstrip("/")).replace(r"/\*\*", "(/[^/]+)*").replace(r"\*", "[^/]*")
    return re.compile(pattern)


def check_node_keys(files: Mapping[Path, Sequence[str]], fqn: str, ours: Iterable[str]) -> None:
    """ValueError if a params file has a node key whose node name matches none of ``ours`` (the package's nodes,
    and this one, ``fqn``), or gives node ``fqn`` nothing: rcl would ignore it without a word."""
    names = sorted({*ours, fqn.rsplit("/", 1)[-1]})
    for path, keys in files.items():
        for key in keys:
            last = key.rstrip("/").rsplit("/", 1)[-1] or "**"
            if not any(re.fullmatch(last.replace("*", "[^/]*"), n) for n in names):
                hint = difflib.get_close_matches(last, names, n=1, cutoff=0.5)
                mean = f" (did you mean {key[: len(key) - len(last)] + hint[0]!r}?)" if hint else ""
                raise ValueError(f"--params-file {path}: node key {key!r} names no node of ballscrew_ros "
                                 f"({', '.join(names)}){mean}")  # fmt: skip
        if not any(_key_pattern(key).fullmatch(fqn) for key in keys):
            raise ValueError(f"--params-file {path} sets nothing for node {fqn}: its node keys are "
                             f"{', '.join(map(repr, keys))}")  # fmt: skip

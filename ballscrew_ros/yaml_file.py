"""One YAML file read with a one-line error — a params file, an axis file: ``WHAT PATH: no such file``, ``is a
folder``, ``cannot be read (...)``, ``not valid YAML at line L, column C: ...`` — instead of a traceback."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any


def load(path: str | os.PathLike[str], what: str, error: type[Exception] = ValueError) -> Any:
    """The YAML document of ``path`` (``yaml.safe_load``); ``error`` saying ``{what} {path}: why`` if the file
    cannot be read or is not valid YAML."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{what} {path}: no such file") from None
    except IsADirectoryError:
        raise error(f"{what} {path}: is a folder, not a YAML file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{what} {path}: cannot be read ({exc})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise error(f"{what} {path}: not valid YAML{at}: {problem}") from None

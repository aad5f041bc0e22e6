"""The README's fault matrix, generated from the ``fault`` markers of the tests in ``test/`` (read with :mod:`ast`:
no test module is imported, pytest does not run).

A fault is one row. Exactly one of its tests gives the row's text, under a short key that names the fault::

    @pytest.mark.fault("controller stalled", happens="<what happens>", counted="<what is counted>")

and every other test of that fault carries the key alone, ``@pytest.mark.fault("controller stalled")`` (a test
of two faults carries two markers). Rows are in the order of the markers that give them, by file then line,
numbered 1..N; each lists the files that test the fault and how many tests do.

``python test/fault_matrix.py`` prints the table; ``test_readme.py`` checks that the README holds it unchanged.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

TEST = Path(__file__).resolve().parent
HEADER = ("| # | fault | what happens | what is counted | tests |", "|---|---|---|---|---|")


@dataclass
class Fault:
    """One row: the key, its text, where the text is (file, line) and the tests (``file::function``)."""

    key: str
    happens: str = ""
    counted: str = ""
    at: tuple[str, int] | None = None
    tests: list[str] = field(default_factory=list)


def _dotted(node: ast.expr) -> str:
    if isinstance(node, ast.Attribute):
        return f"{_dotted(node.value)}.{node.attr}"
    return node.id if isinstance(node, ast.Name) else ""


def _is_fault(node: ast.expr) -> bool:
    return isinstance(node, ast.Call) and _dotted(node.func) in ("pytest.mark.fault", "mark.fault")


def _text(node: ast.expr, where: str) -> str:
    if not (isinstance(node, ast.Constant) and isinstance(node.value, str)):
        raise ValueError(f"{where}: a fault marker takes string literals only")
    text = " ".join(node.value.split())
    if not text or "|" in text:
        raise ValueError(f"{where}: empty, or a '|' (a table cell cannot hold one): {text!r}")
    return text


def _markers(path: Path) -> Iterator[tuple[str, int, str, dict[str, str]]]:
    """(test function, line, key, {"happens": ..., "counted": ...} or {}) of every fault marker of ``path``."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Assign) and any(_is_fault(n) for n in ast.walk(node.value)):
            raise ValueError(f"{path.name}:{node.lineno}: mark the tests themselves, not the module or a class")
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for marker in filter(_is_fault, node.decorator_list):
            assert isinstance(marker, ast.Call)
            where = f"{path.name}:{marker.lineno}"
            if len(marker.args) != 1 or {k.arg for k in marker.keywords} not in ({"happens", "counted"}, set()):
                raise ValueError(f'{where}: fault("key") or fault("key", happens="...", counted="...")')
            texts = {k.arg: _text(k.value, where) for k in marker.keywords if k.arg}
            yield node.name, marker.lineno, _text(marker.args[0], where), texts


def faults() -> list[Fault]:
    """The rows, in file and line order of the markers that give their text."""
    found: dict[str, Fault] = {}
    for path in sorted(TEST.glob("test_*.py")):
        for function, line, key, texts in _markers(path):
            fault = found.setdefault(key, Fault(key))
            test = f"{path.name}::{function}"
            if test in fault.tests:
                raise ValueError(f"{test} is marked fault({key!r}) twice")
            fault.tests.append(test)
            if texts:
                if fault.at:
                    first = f"{fault.at[0]}:{fault.at[1]}"
                    raise ValueError(f"fault {key!r}: its text is given twice, at {first} and {path.name}:{line}")
                fault.happens, fault.counted, fault.at = texts["happens"], texts["counted"], (path.name, line)
    if missing := [f"{k!r} ({', '.join(f.tests)})" for k, f in found.items() if not f.at]:
        raise ValueError(f"faults without a row (no test gives happens= and counted=): {'; '.join(missing)}")
    return sorted(found.values(), key=lambda f: f.at or ("", 0))


def table() -> str:
    """The Markdown table: number, fault, what happens, what is counted, where it is tested."""
    lines = list(HEADER)
    for n, fault in enumerate(faults(), 1):
        files = sorted({test.split("::")[0] for test in fault.tests})
        where = ", ".join(f"`{f}`" for f in files) + (f" ({len(fault.tests)})" if len(fault.tests) > 1 else "")
        happens, counted = fault.happens.rstrip("."), fault.counted.rstrip(".")
        lines.append(f"| {n} | {fault.key} | {happens} | {counted} | {where} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table())

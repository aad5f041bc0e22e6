"""The fault matrix of the README, generated from the tests of issue 14's cases: every ``test_case_NN_*``
function of ``test/`` is one test of case NN; the first of a case whose docstring reads ``case N: <what happens>.
Counted: <what is counted>.`` gives the case's row (the others start ``case N (also): ...``).

``python test/fault_matrix.py`` prints the table; ``test_readme.py`` checks that the README holds it unchanged.
"""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path

TEST = Path(__file__).resolve().parent
_NAME = re.compile(r"^test_case_(\d+)(?:_case_(\d+))?_")
_ROW = re.compile(r"^case (\d+)(?: and case (\d+))?: (.+?)\s+Counted: (.+?)\.?$", re.S)


def cases() -> dict[int, list[tuple[str, str]]]:
    """Case number -> [(test file :: function, docstring), ...] in file and line order."""
    out: dict[int, list[tuple[str, str]]] = defaultdict(list)
    for path in sorted(TEST.glob("test_*.py")):
        for node in ast.parse(path.read_text()).body:
            match = _NAME.match(node.name) if isinstance(node, ast.FunctionDef) else None
            if match:
                doc = " ".join((ast.get_docstring(node) or "").split())
                for n in filter(None, match.groups()):
                    out[int(n)].append((f"{path.name}::{node.name}", doc))
    return dict(sorted(out.items()))


def table() -> str:
    """The Markdown table: case, what happens, what is counted, where it is tested."""
    lines = ["| case | what happens | what is counted | tests |", "|---|---|---|---|"]
    for n, tests in cases().items():
        rows = [m for _, doc in tests if (m := _ROW.match(doc)) and n in {int(g) for g in m.groups()[:2] if g}]
        if not rows:
            raise ValueError(f"case {n} has no test whose docstring reads 'case {n}: ... Counted: ...'")
        files = sorted({name.split("::")[0] for name, _ in tests})
        where = ", ".join(f"`{f}`" for f in files) + (f" ({len(tests)})" if len(tests) > 1 else "")
        lines.append(f"| {n} | {rows[0][3].rstrip('.')} | {rows[0][4]} | {where} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table())

"""The README's Python example runs as written and its fault matrix is the tests' (documentation that cannot rot
silently)."""

import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.numeric

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_examples_run(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    assert blocks, "the README has a Python example"
    for code in blocks:
        exec(compile(code, str(README), "exec"), {})
    out = capsys.readouterr().out
    assert "µm" in out and "step_1mm" in out


def test_the_fault_matrix_is_generated_from_the_tests():
    """The table of the README's "Bad input and faults" section is, unchanged, what ``python test/fault_matrix.py``
    prints from the tests' ``fault`` markers (which also checks the markers: each fault's text given by exactly
    one test)."""
    from fault_matrix import faults, table

    assert faults(), "no test carries a fault marker"
    section = README.read_text(encoding="utf-8").split("\n## Bad input and faults\n", 1)[1].split("\n## ", 1)[0]
    in_readme = "\n".join(line for line in section.splitlines() if line.startswith("|"))
    assert in_readme == table(), "regenerate: python test/fault_matrix.py"

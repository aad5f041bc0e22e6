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
    """The README's fault matrix is what ``python test/fault_matrix.py`` prints from the test_case_NN tests, and
    every numbered case of the hardening list (1-13) has its tests."""
    from fault_matrix import cases, table

    assert set(cases()) == set(range(1, 14))
    assert table() in README.read_text(encoding="utf-8"), "regenerate: python test/fault_matrix.py"

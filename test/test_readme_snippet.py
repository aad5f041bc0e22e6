"""The venv holds the package: ``scripts/bootstrap.sh`` installs ballscrew_ros into it in editable mode, so the
README's Python example, saved as a file, and ``python -m ballscrew_ros`` run with the venv's interpreter from a
folder outside the repository (no PYTHONPATH, the repository not the working directory), on this working copy's
code; and a second bootstrap does nothing. (``test_readme.py`` runs the example in this process, from the
repository.)"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

from conftest import ROOT

README = ROOT / "README.md"


def _outside(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """A working directory outside the repository and an environment without PYTHONPATH."""
    assert ROOT not in tmp_path.resolve().parents, tmp_path
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    return tmp_path, env


def _venv_python() -> str:
    assert sys.prefix != sys.base_prefix, "the tests run on the venv of scripts/bootstrap.sh"
    return sys.executable


def test_the_readme_python_example_runs_as_a_file_from_another_folder(tmp_path: Path) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    assert blocks, "the README has a Python example"
    cwd, env = _outside(tmp_path)
    script = cwd / "example.py"
    script.write_text("\n".join(blocks), encoding="utf-8")
    out = subprocess.run([_venv_python(), str(script)], cwd=cwd, env=env, capture_output=True, text=True,
                         timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    assert "µm" in out.stdout and "step_1mm" in out.stdout, out.stdout


def test_python_m_ballscrew_ros_runs_from_another_folder_on_this_working_copy(tmp_path: Path) -> None:
    cwd, env = _outside(tmp_path)
    py = _venv_python()
    out = subprocess.run([py, "-m", "ballscrew_ros", "--help"], cwd=cwd, env=env, capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    assert "usage: python -m ballscrew_ros" in out.stdout and "simulate" in out.stdout, out.stdout
    # editable: the code imported is this repository's, not a copy made at install time
    code = "import ballscrew_ros; print(ballscrew_ros.__file__)"
    where = subprocess.run([py, "-c", code], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert where.returncode == 0, where.stderr
    assert Path(where.stdout.strip()) == ROOT / "ballscrew_ros" / "__init__.py", where.stdout
    # the editable install maps the package alone, not the repository's root: launch/ and benchmarks/ would
    # otherwise import as namespace packages (a venv has no ROS `launch`)
    code = "import importlib.util as u; print([u.find_spec(m) is None for m in ('launch', 'benchmarks')])"
    hidden = subprocess.run([py, "-c", code], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert hidden.stdout.strip() == "[True, True]", hidden.stdout + hidden.stderr


def test_bootstrap_is_a_quick_no_op_once_done_and_the_readme_names_it() -> None:
    """The README says how to get the venv alone; a second ``scripts/bootstrap.sh`` installs nothing."""
    assert "./scripts/bootstrap.sh" in README.read_text(encoding="utf-8")
    venv = Path(os.environ.get("BALLSCREW_VENV", ".venv"))
    venv = venv if venv.is_absolute() else ROOT / venv
    assert Path(sys.prefix).resolve() == venv.resolve(), (
        f"the tests run on {sys.prefix}, not on bootstrap's {venv}"
    )
    bootstrap = [str(ROOT / "scripts" / "bootstrap.sh")]
    first = subprocess.run(bootstrap, capture_output=True, text=True, timeout=900)  # up to date, or made so
    assert first.returncode == 0, first.stderr
    t0 = time.monotonic()
    again = subprocess.run(bootstrap, capture_output=True, text=True, timeout=120)
    elapsed = time.monotonic() - t0
    assert again.returncode == 0, again.stderr
    assert again.stdout.strip() == str(venv / "bin" / "python"), again.stdout
    assert again.stderr == "", again.stderr  # nothing created, nothing installed
    assert elapsed < 10, elapsed  # no pip, no interpreter started
    assert (venv / ".editable.sha256").is_file()

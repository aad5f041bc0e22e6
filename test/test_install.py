"""Installs like a ROS package: ``pip install .`` and ``colcon build`` both put the executables at
``<prefix>/lib/ballscrew_ros/<exe>``, where ``ros2 run`` finds them through the ament index; the installed
plant runs.

pip builds in an isolated environment (setuptools and wheel from the package index, as any ``pip install .``).
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from conftest import ROOT, ros_args

pytestmark = pytest.mark.ros


def _executables() -> list[str]:
    """The names of setup.py's EXECUTABLES (read, not imported: importing setup.py would run setup())."""
    for node in ast.walk(ast.parse((ROOT / "setup.py").read_text())):
        if isinstance(node, ast.AnnAssign) and getattr(node.target, "id", "") == "EXECUTABLES":
            return list(ast.literal_eval(node.value))
    raise AssertionError("setup.py has no EXECUTABLES")


EXES = _executables()
SITE = Path(sysconfig.get_path("purelib")).relative_to(sysconfig.get_path("data"))  # lib/python3.x/site-packages


def _copy_source(dst: Path) -> Path:
    """The package sources (what a clone has), without the venv, caches and build products."""
    ignore = shutil.ignore_patterns(
        ".venv", ".git", "build", "install", "log", "__pycache__", "*.egg-info", "bags"
    )
    shutil.copytree(ROOT, dst, ignore=ignore)
    return dst


def _env(prefix: Path, extra_pythonpath: list[Path]) -> dict[str, str]:
    """A ROS-like environment for the prefix: AMENT_PREFIX_PATH, PYTHONPATH, the venv's python3 first on PATH."""
    env = dict(os.environ)
    env["AMENT_PREFIX_PATH"] = str(prefix)
    env["PYTHONPATH"] = os.pathsep.join(str(p) for p in extra_pythonpath)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return env


def _lookup(env: dict[str, str], exe: str) -> Path:
    """Exactly what ``ros2 run`` does: get_package_prefix + lib/<package>/<exe> (run in a clean interpreter)."""
    code = (
        "import os, sys; from ament_index_python.packages import get_package_prefix; "
        f"p = os.path.join(get_package_prefix('ballscrew_ros'), 'lib', 'ballscrew_ros', {exe!r}); "
        "assert os.path.isfile(p) and os.access(p, os.X_OK), p; print(p)"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return Path(out.stdout.strip())


def _run_installed_plant(path: Path, env: dict[str, str], cwd: Path) -> str:
    """Run the installed plant alone (realtime, nobody awaited, watchdog torque 0) for 5 samples; its output."""
    args = ros_args(mode="realtime", wait_for_subscribers=0, duration=0.005)
    out = subprocess.run([str(path), *args], env=env, cwd=cwd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout + out.stderr


def test_every_executable_has_a_launcher_and_a_command() -> None:
    from ballscrew_ros.__main__ import COMMANDS

    for exe in EXES:
        launcher = ROOT / "ballscrew_ros" / "nodes" / "bin" / exe
        assert launcher.is_file() and os.access(launcher, os.X_OK), launcher
        assert exe in COMMANDS
    assert "ros2" not in EXES
    # `launch` is not on PyPI: the launch file can only be compiled here, and must name only real executables
    source = (ROOT / "launch" / "ballscrew.launch.py").read_text()
    compile(source, "ballscrew.launch.py", "exec")
    assert all(f'"{exe}"' in source for exe in ("plant", "controller", "reference"))


def test_pip_install_puts_executables_where_ros2_run_looks(tmp_path: Path, ros_domain: int) -> None:
    src = _copy_source(tmp_path / "src")
    prefix = tmp_path / "prefix"
    pip = [sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--prefix"]
    out = subprocess.run([*pip, str(prefix), str(src)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert not (prefix / "bin" / "ros2").exists()
    assert not any((prefix / "bin").glob("*")) if (prefix / "bin").exists() else True  # nothing put on PATH
    env = _env(prefix, [prefix / SITE])
    for exe in EXES:
        assert _lookup(env, exe) == prefix / "lib" / "ballscrew_ros" / exe
    log = _run_installed_plant(prefix / "lib" / "ballscrew_ros" / "plant", env, tmp_path)
    assert "done after 5 samples" in log
    # it ran the installed copy, not the source tree
    code = "import ballscrew_ros, sys; print(ballscrew_ros.__file__)"
    where = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True)
    assert where.stdout.strip().startswith(str(prefix)), where.stdout


def test_colcon_build_installs_a_runnable_plant(tmp_path: Path, ros_domain: int) -> None:
    colcon = Path(sys.executable).parent / "colcon"
    assert colcon.exists(), "colcon-common-extensions is a pinned test dependency"
    ws = tmp_path / "ws"
    _copy_source(ws / "src" / "ballscrew_ros")
    env = dict(os.environ, PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    out = subprocess.run(
        [str(colcon), "build", "--packages-select", "ballscrew_ros", "--event-handlers", "console_direct-"],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    prefix = ws / "install" / "ballscrew_ros"
    site = prefix / SITE
    env = _env(prefix, [site])
    for exe in EXES:
        assert _lookup(env, exe) == prefix / "lib" / "ballscrew_ros" / exe
    assert (prefix / "share" / "ballscrew_ros" / "package.xml").is_file()
    assert (prefix / "share" / "ballscrew_ros" / "launch" / "ballscrew.launch.py").is_file()
    assert list((prefix / "share" / "ballscrew_ros" / "config").glob("*.yaml"))
    log = _run_installed_plant(prefix / "lib" / "ballscrew_ros" / "plant", env, tmp_path)
    assert "done after 5 samples" in log

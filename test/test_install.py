"""Installs like a ROS package: ``pip install .`` and ``colcon build`` both put the executables at
``<prefix>/lib/ballscrew_ros/<exe>``, where ``ros2 run`` finds them through the ament index; the installed
plant runs.

pip builds in an isolated environment (setuptools and wheel from the package index, as any ``pip install .``).
Both installs are built once per session, concurrently (the ``builds`` fixture), each from its own copy of the
sources; the tests then check their own prefix. Every executable of setup.py's EXECUTABLES is checked, so a new
one (e.g. ``relay``) needs no change here.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import sysconfig
from collections.abc import Iterator
from dataclasses import dataclass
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


def _lookup(env: dict[str, str], exes: list[str]) -> list[Path]:
    """Exactly what ``ros2 run`` does: get_package_prefix + lib/<package>/<exe> (run in a clean interpreter)."""
    code = (
        "import os, sys; from ament_index_python.packages import get_package_prefix\n"
        "for exe in sys.argv[1:]:\n"
        "    p = os.path.join(get_package_prefix('ballscrew_ros'), 'lib', 'ballscrew_ros', exe)\n"
        "    assert os.path.isfile(p) and os.access(p, os.X_OK), p\n"
        "    print(p)\n"
    )
    out = subprocess.run([sys.executable, "-c", code, *exes], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return [Path(line) for line in out.stdout.splitlines()]


@dataclass
class Build:
    """One install of a copy of the sources, started in the background."""

    root: Path
    proc: subprocess.Popen[str]

    def wait(self) -> None:
        out, err = self.proc.communicate(timeout=600)
        assert self.proc.returncode == 0, out[-3000:] + err[-3000:]


@pytest.fixture(scope="session")
def builds(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Build]]:
    """``pip install --prefix`` and ``colcon build`` of the package, both started at once, once per session."""
    pip_root = tmp_path_factory.mktemp("pip")
    src = _copy_source(pip_root / "src")
    pip = [sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--prefix", str(pip_root / "prefix")]
    colcon_root = tmp_path_factory.mktemp("colcon")
    ws = colcon_root / "ws"
    _copy_source(ws / "src" / "ballscrew_ros")
    colcon = Path(sys.executable).parent / "colcon"
    assert colcon.exists(), "colcon-common-extensions is a pinned test dependency"
    env = dict(os.environ, PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    cmd = [str(colcon), "build", "--packages-select", "ballscrew_ros", "--event-handlers", "console_direct-"]
    run = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True}
    out = {
        "pip": Build(pip_root, subprocess.Popen([*pip, str(src)], **run)),
        "colcon": Build(colcon_root, subprocess.Popen(cmd, cwd=ws, env=env, **run)),
    }
    try:
        yield out
    finally:
        for b in out.values():
            if b.proc.poll() is None:
                b.proc.kill()
                b.proc.communicate()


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


def test_pip_install_puts_executables_where_ros2_run_looks(builds: dict[str, Build], ros_domain: int) -> None:
    build = builds["pip"]
    build.wait()
    prefix = build.root / "prefix"
    assert not (prefix / "bin" / "ros2").exists()
    assert not any((prefix / "bin").glob("*")) if (prefix / "bin").exists() else True  # nothing put on PATH
    env = _env(prefix, [prefix / SITE])
    assert _lookup(env, EXES) == [prefix / "lib" / "ballscrew_ros" / exe for exe in EXES]
    log = _run_installed_plant(prefix / "lib" / "ballscrew_ros" / "plant", env, build.root)
    assert "done after 5 samples" in log
    # it ran the installed copy, not the source tree
    code = "import ballscrew_ros, sys; print(ballscrew_ros.__file__)"
    where = subprocess.run(
        [sys.executable, "-c", code], env=env, cwd=build.root, capture_output=True, text=True, timeout=60
    )
    assert where.stdout.strip().startswith(str(prefix)), where.stdout


def test_colcon_build_installs_a_runnable_plant(builds: dict[str, Build], ros_domain: int) -> None:
    build = builds["colcon"]
    build.wait()
    prefix = build.root / "ws" / "install" / "ballscrew_ros"
    env = _env(prefix, [prefix / SITE])
    assert _lookup(env, EXES) == [prefix / "lib" / "ballscrew_ros" / exe for exe in EXES]
    assert (prefix / "share" / "ballscrew_ros" / "package.xml").is_file()
    assert (prefix / "share" / "ballscrew_ros" / "launch" / "ballscrew.launch.py").is_file()
    assert list((prefix / "share" / "ballscrew_ros" / "config").glob("*.yaml"))
    log = _run_installed_plant(prefix / "lib" / "ballscrew_ros" / "plant", env, build.root)
    assert "done after 5 samples" in log

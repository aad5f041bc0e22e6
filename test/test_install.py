"""Installs like a ROS package: ``colcon build`` puts the executables at ``<prefix>/lib/ballscrew_ros/<exe>``,
where ``ros2 run``, ``ros2 pkg executables`` and launch find them through the ament index, as console_scripts
bound to the interpreter that built them (they start whatever ``python3`` is first on PATH, and under a
``ros2 run --prefix``-style wrapper); ``pip install .`` installs the same entry points (in bin/), the package
with its Python dependencies and the ``venv`` extra of the ROS wheels, and ``python -m ballscrew_ros`` runs them.

pip builds in an isolated environment (setuptools and wheel from the package index, as any ``pip install .``).
Both installs are built once per session, concurrently (the ``builds`` fixture), each from its own copy of the
sources; the tests then check their own prefix. Every ROS executable of the command table is checked, so a new
one needs no change here.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, ros_args

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _executables() -> list[str]:
    """The ROS executables: the ``nodes`` commands of ``python -m ballscrew_ros`` and ``bringup`` (setup.py
    derives its console_scripts from the same table; this is the rule, stated independently)."""
    from ballscrew_ros.__main__ import COMMANDS

    return [
        n for n, (module, _) in COMMANDS.items() if module.startswith("ballscrew_ros.nodes.") or n == "bringup"
    ]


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
    # --ignore-installed: pip would otherwise uninstall the venv's own (editable) ballscrew_ros, pypa/pip#7355
    pip = [sys.executable, "-m", "pip", "install", "--no-deps", "--ignore-installed", "--quiet", "--prefix",
           str(pip_root / "prefix")]  # fmt: skip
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


def _run_installed_plant(argv: list[str], env: dict[str, str], cwd: Path) -> str:
    """Run an installed plant alone (realtime, nobody awaited, watchdog torque 0) for 5 samples; its output."""
    args = ros_args(mode="realtime", wait_for_subscribers=0, duration=0.005)
    out = subprocess.run([*argv, *args], env=env, cwd=cwd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout + out.stderr


def _shebang(path: Path) -> str:
    first = path.read_text().splitlines()[0]
    assert first.startswith("#!"), (path, first)
    return first[2:].strip()


def _requires(prefix: Path) -> list[str]:
    """Requires-Dist of the installed distribution's metadata."""
    (meta,) = prefix.glob(f"{SITE}/ballscrew_ros-*.dist-info/METADATA")
    return [
        line.split(":", 1)[1].strip()
        for line in meta.read_text().splitlines()
        if line.startswith("Requires-Dist:")
    ]


def _split(requirement: str, op: str) -> tuple[str, str]:
    """``name[extras]<op>version`` -> (name[extras], version)."""
    name, version = requirement.split("#")[0].split(op)
    return name.strip(), version.strip()


def _version(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in text.split("."))


def test_every_executable_is_a_command_and_the_launchers_are_gone() -> None:
    from ballscrew_ros.__main__ import COMMANDS

    assert {"plant", "controller", "reference", "recorder", "relay", "bringup"} <= set(EXES)
    assert all(exe in COMMANDS for exe in EXES)
    assert "ros2" not in EXES
    assert not (ROOT / "ballscrew_ros" / "nodes" / "bin").exists()  # the old shell launchers
    # `launch` is not on PyPI: the launch file can only be compiled here, and must name only real executables
    source = (ROOT / "launch" / "ballscrew.launch.py").read_text()
    compile(source, "ballscrew.launch.py", "exec")
    assert all(f'"{exe}"' in source for exe in ("plant", "controller", "reference"))


def test_pip_install_has_the_dependencies_and_the_entry_points(builds: dict[str, Build], ros_domain: int) -> None:
    build = builds["pip"]
    build.wait()
    prefix = build.root / "prefix"
    # console_scripts of a wheel land in the environment's bin/, bound to the installing interpreter
    assert sorted(p.name for p in (prefix / "bin").iterdir()) == sorted(EXES)
    assert all(_shebang(prefix / "bin" / exe) == sys.executable for exe in EXES)
    requires = _requires(prefix)
    for name in ("numpy", "scipy", "matplotlib", "numba", "PyYAML", "tqdm", "rosbags", "mcap"):
        assert any(r.startswith(f"{name}>=") for r in requires), (name, requires)
    # `pip install .[venv]` pulls the ROS wheels requirements.txt pins (same names and extras), with floors
    # those pins meet
    venv = dict(_split(r.split(";")[0], ">=") for r in requires if r.replace(" ", "").endswith(';extra=="venv"'))
    lines = (ROOT / "requirements.txt").read_text().splitlines()
    pins = dict(_split(line, "==") for line in lines if line.startswith("ros-"))
    assert set(venv) == set(pins), (venv, pins)
    assert all(_version(pins[name]) >= _version(floor) for name, floor in venv.items()), (venv, pins)
    env = _env(prefix, [prefix / SITE])
    log = _run_installed_plant([sys.executable, "-m", "ballscrew_ros", "plant"], env, build.root)
    assert "done after 5 samples" in log
    log = _run_installed_plant([str(prefix / "bin" / "plant")], env, build.root)
    assert "done after 5 samples" in log
    # it ran the installed copy, not the source tree
    code = "import ballscrew_ros, sys; print(ballscrew_ros.__file__)"
    where = subprocess.run(
        [sys.executable, "-c", code], env=env, cwd=build.root, capture_output=True, text=True, timeout=60
    )
    assert where.stdout.strip().startswith(str(prefix)), where.stdout


def test_colcon_build_installs_entry_points_bound_to_the_building_python(
    builds: dict[str, Build], ros_domain: int, tmp_path: Path
) -> None:
    build = builds["colcon"]
    build.wait()
    prefix = build.root / "ws" / "install" / "ballscrew_ros"
    lib = prefix / "lib" / "ballscrew_ros"
    env = _env(prefix, [prefix / SITE])
    assert _lookup(env, EXES) == [lib / exe for exe in EXES]
    # what `ros2 pkg executables ballscrew_ros` lists: the executable files of lib/ballscrew_ros
    assert sorted(p.name for p in lib.iterdir() if p.is_file() and os.access(p, os.X_OK)) == sorted(EXES)
    assert not (prefix / "bin").exists()
    assert (prefix / "share" / "ballscrew_ros" / "package.xml").is_file()
    assert (prefix / "share" / "ballscrew_ros" / "launch" / "ballscrew.launch.py").is_file()
    assert list((prefix / "share" / "ballscrew_ros" / "config").glob("*.yaml"))
    for exe in EXES:  # a Python script bound to the interpreter colcon ran with (this venv's)
        assert _shebang(lib / exe) == sys.executable, exe
        compile((lib / exe).read_text(), str(lib / exe), "exec")
    # a python3 that fails first on PATH: the executables must not depend on which python3 PATH finds
    bad = tmp_path / "bad-python"
    bad.mkdir()
    (bad / "python3").write_text("#!/bin/sh\nexit 1\n")
    (bad / "python3").chmod(0o755)
    env["PATH"] = os.pathsep.join([str(bad), os.environ.get("PATH", "")])
    assert subprocess.run(["python3", "-c", "pass"], env=env, timeout=30).returncode == 1  # it is the one found
    for wrapper in ([], ["env"], ["nice", "-n", "0"]):  # ros2 run --prefix 'X' runs: X <executable> <args>
        log = _run_installed_plant([*wrapper, str(lib / "plant")], env, build.root)
        assert "done after 5 samples" in log, wrapper


def _pip_keys() -> set[str]:
    """package.xml's rosdep keys that resolve to pip, not apt: rosdistro's ``*-pip`` keys, the pip rules of
    rosdep/ballscrew_ros.yaml, and a key named after a package of requirements-ros.txt (the pip-only packages of
    an apt install: ``mcap-ros2-support``)."""
    keys = {el.text.strip() for el in ET.parse(ROOT / "package.xml").getroot() if str(el.tag).endswith("depend")}
    custom = yaml.safe_load((ROOT / "rosdep" / "ballscrew_ros.yaml").read_text())
    reqs = [line.split("#")[0].strip() for line in (ROOT / "requirements-ros.txt").read_text().splitlines()]
    pip_only = {re.split(r"[=<>\[;\s]", r)[0] for r in reqs if r}

    def pip_names(key: str) -> set[str]:
        if key in custom:
            return {p for rule in custom[key].values() for p in rule.get("pip", {}).get("packages", [])}
        if key.startswith("python3-") and key.endswith("-pip"):
            return {key.removeprefix("python3-").removesuffix("-pip")}
        return {key} & pip_only

    found = {k for k in keys if k.endswith("-pip") or pip_names(k)}
    assert all(pip_names(k) <= pip_only for k in found), {k: pip_names(k) for k in found}
    return found


def test_the_rosdep_install_of_doc_install_skips_every_pip_key_of_package_xml() -> None:
    """Ubuntu 24.04's Python refuses rosdep's ``sudo pip install`` (PEP 668): doc/install.md's ``rosdep
    install --skip-keys`` must leave out every pip key package.xml declares, and nothing else (the apt keys it
    installs)."""
    pip_keys = _pip_keys()
    assert {"python3-foxglove-sdk-pip", "python3-mcap-pip", "mcap-ros2-support"} <= pip_keys  # the scan sees them
    doc = (ROOT / "doc" / "install.md").read_text().replace("\\\n", " ")  # shell line continuations
    lists = re.findall(r"rosdep install [^\n]*--skip-keys\s+\"([^\"]*)\"", doc)
    assert lists, "doc/install.md has a rosdep install --skip-keys"
    for skipped in lists:
        assert set(skipped.split()) == pip_keys, (sorted(set(skipped.split()) - pip_keys),
                                                  sorted(pip_keys - set(skipped.split())))  # fmt: skip

"""package.xml is complete for ``rosdep install``: every ROS package and third-party module that ballscrew_ros
(and launch/) imports is an ``exec_depend`` by its rosdep key, every one the tests import a ``test_depend`` (or
an exec one), nothing is declared that nothing needs, and real ``rosdep keys`` reports exactly the declared keys.

The keys of :data:`MODULE_KEYS` are rosdistro's (``rosdep/python.yaml``, ``jazzy/distribution.yaml``) except the
ones of ``rosdep/ballscrew_ros.yaml``, which rosdistro lacks; rosdep runs here on an isolated cache holding only
that file (the machine needs no ``rosdep init``, and no network).
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import pytest
import yaml
from conftest import ROOT

# import name -> rosdep key (None: optional, imported lazily behind an ImportError, see setup.py extras)
MODULE_KEYS: dict[str, str | None] = {
    # ROS packages (their rosdep key is the package name)
    "rclpy": "rclpy",
    "builtin_interfaces": "builtin_interfaces",
    "diagnostic_msgs": "diagnostic_msgs",
    "rcl_interfaces": "rcl_interfaces",
    "rosgraph_msgs": "rosgraph_msgs",
    "sensor_msgs": "sensor_msgs",
    "std_msgs": "std_msgs",
    "std_srvs": "std_srvs",
    "lifecycle_msgs": "lifecycle_msgs",
    "trajectory_msgs": "trajectory_msgs",
    "ament_index_python": "ament_index_python",
    "launch": "launch",
    "launch_ros": "launch_ros",
    # third-party Python
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "matplotlib": "python3-matplotlib",
    "numba": "python3-numba",
    "yaml": "python3-yaml",
    "tqdm": "python3-tqdm",
    "rosbags": "python3-rosbags-pip",
    "mcap": "python3-mcap-pip",
    "foxglove": "python3-foxglove-sdk-pip",
    "websockets": "python3-websockets",
    "mcap_ros2": "mcap-ros2-support",
    "skfuzzy": "python3-scikit-fuzzy-pip",
    "pytest": "python3-pytest",
    "distributed": None,  # sweep --scheduler only (extra "dask")
    "optuna": None,  # tune only (extra "tune"; rosdistro has no key for it)
}
# test dependencies no test imports: tools the tests run, and a package a test dependency needs optionally
TEST_TOOLS = {
    "python3-colcon-common-extensions": "test_install.py runs colcon build",
    "python3-rosdep": "this file runs rosdep keys",
    "python3-networkx": "skfuzzy.control (the fuzzy test oracle) needs it",
}
BUILD_TOOLS: set[str] = set()  # ament_python has none: its build type is the <export>
LOCAL = {"ballscrew_ros"} | {p.stem for p in (ROOT / "test").glob("*.py")}  # this package, the test modules
CUSTOM = yaml.safe_load((ROOT / "rosdep" / "ballscrew_ros.yaml").read_text())
# the PyPI distributions behind the pip keys (for their minimum versions, stated in package.xml and setup.py)
PIP_NAMES = {
    "python3-numpy": "numpy",
    "python3-scipy": "scipy",
    "python3-matplotlib": "matplotlib",
    "python3-numba": "numba",
    "python3-yaml": "PyYAML",
    "python3-tqdm": "tqdm",
    "python3-rosbags-pip": "rosbags",
    "python3-mcap-pip": "mcap",
    "python3-foxglove-sdk-pip": "foxglove-sdk",
}


def _depends() -> dict[str, dict[str, str | None]]:
    """package.xml's dependencies: tag -> {key: version_gte}."""
    out: dict[str, dict[str, str | None]] = {}
    for el in ET.parse(ROOT / "package.xml").getroot():
        if isinstance(el.tag, str) and el.tag.endswith("depend"):
            out.setdefault(el.tag, {})[el.text.strip()] = el.get("version_gte")
    return out


def _imports(*roots: Path) -> dict[str, set[str]]:
    """Top-level names of the absolute imports of every module under ``roots`` (stdlib and local ones left
    out) -> the files importing them."""
    found: dict[str, set[str]] = {}
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    top = name.split(".")[0]
                    if top not in sys.stdlib_module_names and top not in LOCAL:
                        found.setdefault(top, set()).add(str(path.relative_to(ROOT)))
    return found


def _keys(modules: dict[str, set[str]]) -> set[str]:
    unknown = {m: sorted(files) for m, files in modules.items() if m not in MODULE_KEYS}
    assert not unknown, f"imports without a rosdep key in MODULE_KEYS: {unknown}"
    return {key for m in modules if (key := MODULE_KEYS[m]) is not None}


def test_the_import_scan_sees_the_package() -> None:
    runtime = _imports(ROOT / "ballscrew_ros", ROOT / "launch")
    assert {"rclpy", "numpy", "rosbags", "mcap", "launch_ros", "diagnostic_msgs", "scipy"} <= set(runtime)
    assert "os" not in runtime and "ballscrew_ros" not in runtime


def test_every_runtime_import_is_an_exec_depend_and_nothing_more() -> None:
    deps = _depends()
    needed = _keys(_imports(ROOT / "ballscrew_ros", ROOT / "launch"))
    exec_ = set(deps["exec_depend"])
    assert needed - exec_ == set(), "imported but not in package.xml"
    assert exec_ - needed == set(), "in package.xml but imported by nothing"
    assert set(deps.get("buildtool_depend", {})) == BUILD_TOOLS
    assert set(deps) == {"exec_depend", "test_depend"}


def test_every_test_import_is_declared() -> None:
    deps = _depends()
    needed = _keys(_imports(ROOT / "test"))
    test = set(deps["test_depend"])
    assert needed - test - set(deps["exec_depend"]) == set(), "imported by the tests but not in package.xml"
    assert test - needed - set(TEST_TOOLS) == set(), "test_depend that no test needs"
    assert set(TEST_TOOLS) <= test


def test_minimum_versions_agree_with_setup_py() -> None:
    """package.xml's version_gte of each third-party key is setup.py's ``>=`` floor of its distribution."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    reqs = next(
        ast.literal_eval(n.value)
        for n in ast.walk(tree)
        if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "INSTALL_REQUIRES"
    )
    floors = dict(r.split(">=") for r in reqs)
    exec_ = _depends()["exec_depend"]
    assert {PIP_NAMES[k]: v for k, v in exec_.items() if k in PIP_NAMES} == floors
    # the package's own import-time check (ballscrew_ros.MINIMUM_VERSIONS) states the same floors
    import ballscrew_ros

    for name, floor in getattr(ballscrew_ros, "MINIMUM_VERSIONS", {}).items():
        assert floors[name] == ".".join(map(str, floor)), (name, floors[name], floor)
    # the installed (pinned) versions meet the floors
    for name, floor in floors.items():
        have = tuple(int(x) for x in metadata.version(name).split(".")[:2])
        assert have >= tuple(int(x) for x in floor.split(".")), (name, have, floor)


def test_custom_keys_are_the_declared_keys_rosdistro_lacks() -> None:
    deps = _depends()
    declared = set(deps["exec_depend"]) | set(deps["test_depend"])
    assert set(CUSTOM) <= declared
    assert {"python3-mcap-pip", "python3-scikit-fuzzy-pip", "python3-foxglove-sdk-pip"} == set(CUSTOM)
    for key, rule in CUSTOM.items():
        assert set(rule) == {"debian", "ubuntu"}, key
        for os_rule in rule.values():
            for package in os_rule["pip"]["packages"]:
                metadata.version(package)  # the pip package exists (installed from requirements.txt)


@pytest.fixture(scope="module")
def rosdep_env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """An isolated rosdep: sources list of rosdep/ballscrew_ros.yaml only, an empty local rosdistro index, its
    own cache; ``rosdep update`` run on it."""
    tmp = tmp_path_factory.mktemp("rosdep")
    (tmp / "sources").mkdir()
    (tmp / "sources" / "50-ballscrew_ros.list").write_text(
        f"yaml {(ROOT / 'rosdep' / 'ballscrew_ros.yaml').as_uri()}\n"
    )
    (tmp / "index-v4.yaml").write_text("%YAML 1.1\n---\ndistributions: {}\ntype: index\nversion: 4\n")
    env = dict(
        os.environ,
        ROSDEP_SOURCE_PATH=str(tmp / "sources"),
        ROS_HOME=str(tmp / "home"),
        ROSDISTRO_INDEX_URL=(tmp / "index-v4.yaml").as_uri(),
        ROS_DISTRO="jazzy",
        ROS_PYTHON_VERSION="3",
    )
    out = _rosdep(env, "update")
    assert "updated cache" in out, out
    return env


def _rosdep(env: dict[str, str], *args: str) -> str:
    rosdep = Path(sys.executable).parent / "rosdep"
    assert rosdep.exists(), "rosdep is a pinned test dependency (requirements.txt)"
    out = subprocess.run([str(rosdep), *args], env=env, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


def test_rosdep_keys_are_exactly_the_declared_ones(rosdep_env: dict[str, str]) -> None:
    out = _rosdep(rosdep_env, "keys", "--from-paths", str(ROOT), "--ignore-src")
    declared = set().union(*(set(v) for v in _depends().values()))
    assert set(out.split()) == declared


def test_the_custom_keys_resolve_to_pip_packages_on_noble(rosdep_env: dict[str, str]) -> None:
    for key, rule in CUSTOM.items():
        out = _rosdep(rosdep_env, "resolve", key, "--os=ubuntu:noble")
        assert out.split() == ["#pip", *rule["ubuntu"]["pip"]["packages"]], out


def test_requirements_ros_has_no_ros_wheels_and_the_pins_of_requirements_txt() -> None:
    def pins(name: str) -> dict[str, str]:
        lines = (ROOT / name).read_text().splitlines()
        reqs = [line.split("#")[0].strip() for line in lines]
        return dict(r.split("==") for r in reqs if r)

    ros, venv = pins("requirements-ros.txt"), pins("requirements.txt")
    assert not [n for n in ros if n.startswith("ros-") or n in ("numpy", "rclpy")]
    assert all(venv[n] == v for n, v in ros.items()), (ros, venv)
    # exactly the pip-only keys of package.xml
    pip_keys = {"python3-rosbags-pip", "python3-mcap-pip", "mcap-ros2-support", "python3-scikit-fuzzy-pip",
                "python3-foxglove-sdk-pip"}  # fmt: skip
    assert pip_keys <= set().union(*(set(v) for v in _depends().values()))
    assert set(ros) == {"rosbags", "mcap", "mcap-ros2-support", "scikit-fuzzy", "foxglove-sdk"}

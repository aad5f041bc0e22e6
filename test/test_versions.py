"""Minimum library versions (a ROS 2 Jazzy install's): checked at import, pinned by requirements-jazzy.txt."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

import ballscrew_ros
from ballscrew_ros import MINIMUM_VERSIONS, _release, require

pytestmark = pytest.mark.numeric

ROOT = Path(__file__).resolve().parents[1]


def _pins(name: str) -> dict[str, str]:
    pins = {}
    for line in (ROOT / name).read_text().splitlines():
        spec = line.split("#", 1)[0].strip()
        if "==" in spec:
            dist, version = spec.split("==", 1)
            pins[dist.split("[", 1)[0].strip().lower()] = version.strip()
    return pins


def test_release_parses_final_and_pre_releases() -> None:
    assert _release("1.26.4") == (1, 26, 4)
    assert _release("0.59.1") == (0, 59, 1)
    assert _release("2.0.0rc1") == (2, 0, 0)
    assert _release("1.11.0.dev0+git") == (1, 11, 0)


@pytest.mark.parametrize("dist", sorted(MINIMUM_VERSIONS))
def test_an_older_library_is_refused_in_one_line(dist: str, monkeypatch: pytest.MonkeyPatch) -> None:
    needed = ".".join(map(str, MINIMUM_VERSIONS[dist]))
    older = f"{MINIMUM_VERSIONS[dist][0]}.{MINIMUM_VERSIONS[dist][1] - 1}.9"
    monkeypatch.setattr(metadata, "version", lambda _name: older)
    with pytest.raises(ImportError) as err:
        require(dist)
    message = str(err.value)
    assert "\n" not in message
    assert f"{dist} >= {needed}" in message and f"{dist} {older} is installed" in message
    monkeypatch.setattr(metadata, "version", lambda _name: needed + ".0")
    require(dist)


def test_the_installed_libraries_pass() -> None:
    for dist in MINIMUM_VERSIONS:
        require(dist)


def test_the_import_check_imports_no_library() -> None:
    code = "import sys, ballscrew_ros; print(sorted({'numpy', 'numba', 'scipy'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"
    assert ballscrew_ros.__version__


def test_requirements_jazzy_pins_the_minimums_and_otherwise_those_of_requirements() -> None:
    main, jazzy = _pins("requirements.txt"), _pins("requirements-jazzy.txt")
    for dist, minimum in MINIMUM_VERSIONS.items():
        assert _release(jazzy[dist])[:2] == minimum, (dist, jazzy[dist])
    changed = {"numpy", "scipy", "matplotlib", "numba", "llvmlite"}
    same = {d: v for d, v in main.items() if d not in changed}
    assert {d: jazzy.get(d) for d in same} == same  # every other pin of requirements.txt, at its version
    assert _release(jazzy["matplotlib"])[:2] == (3, 6)

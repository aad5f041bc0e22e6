"""Every dependency key of package.xml is one ``rosdep install`` can resolve on Jazzy: a key of rosdistro (a
released Jazzy package of ``jazzy/distribution.yaml``, or a key of ``rosdep/base.yaml`` / ``rosdep/python.yaml``)
or a key of the project's ``rosdep/ballscrew_ros.yaml``. An unknown key (as ``<buildtool_depend>ament_python``
was: ``ament_python`` is a build type, not a package) stops rosdep with "Cannot locate rosdep definition".

rosdistro is read from test/data/rosdistro_jazzy_keys.txt, the full list of its keys at one commit (named in the
file's header), so the check needs no network; test/update_rosdistro_keys.py rebuilds it from a rosdistro
checkout.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import pytest
import update_rosdistro_keys
import yaml
from conftest import ROOT

SNAPSHOT = ROOT / "test" / "data" / "rosdistro_jazzy_keys.txt"
CUSTOM = ROOT / "rosdep" / "ballscrew_ros.yaml"
HEADER = re.compile(
    r"# ros/rosdistro (?P<commit>[0-9a-f]{40}) \(\d{4}-\d{2}-\d{2}\): .*"
    r"regenerate: python test/update_rosdistro_keys.py <rosdistro checkout>"
)
# every dependency tag of package format 3 (REP 149); <group_depend> names a package group, not a rosdep key
DEPEND_TAGS = (
    "depend",
    "build_depend",
    "build_export_depend",
    "buildtool_depend",
    "buildtool_export_depend",
    "exec_depend",
    "test_depend",
    "doc_depend",
)
NOT_KEYS = {"group_depend"}


def _snapshot() -> tuple[str, list[str]]:
    header, *keys = SNAPSHOT.read_text().splitlines()
    return header, keys


def known_keys() -> set[str]:
    return set(_snapshot()[1]) | set(yaml.safe_load(CUSTOM.read_text()))


def dependency_keys(package_xml: str) -> list[tuple[str, str]]:
    """(tag, key) of every ``*depend`` element of a package.xml (children of ``<package>``, as rosdep reads)."""
    root = ET.fromstring(package_xml)
    assert root.tag == "package", root.tag
    return [
        (el.tag, (el.text or "").strip())
        for el in root
        if isinstance(el.tag, str) and el.tag.endswith("depend") and el.tag not in NOT_KEYS
    ]


def unknown_keys(package_xml: str) -> list[tuple[str, str]]:
    known = known_keys()
    return [(tag, key) for tag, key in dependency_keys(package_xml) if key not in known]


def _package_xml() -> str:
    return (ROOT / "package.xml").read_text()


def test_every_dependency_key_of_package_xml_is_in_rosdistro_or_rosdep_ballscrew_ros_yaml() -> None:
    deps = dependency_keys(_package_xml())
    assert len(deps) >= 20 and {"exec_depend", "test_depend"} <= {tag for tag, _ in deps}  # the scan sees them
    assert unknown_keys(_package_xml()) == []


def test_package_xml_has_no_ament_python_buildtool_depend() -> None:
    """``ros2 pkg create --build-type ament_python`` writes no buildtool_depend; the build type is the export."""
    root = ET.fromstring(_package_xml())
    assert root.findall("buildtool_depend") == []
    assert [el.text for el in root.findall("export/build_type")] == ["ament_python"]


def test_the_old_ament_python_buildtool_depend_is_reported() -> None:
    old = "  <buildtool_depend>ament_python</buildtool_depend>\n"
    text = _package_xml().replace("</license>\n", "</license>\n\n" + old, 1)
    assert old in text
    assert unknown_keys(text) == [("buildtool_depend", "ament_python")]


@pytest.mark.parametrize("tag", [*DEPEND_TAGS, "some_future_depend"])
def test_an_unknown_key_in_any_depend_tag_is_reported(tag: str) -> None:
    text = _package_xml().replace("</license>\n", f"</license>\n  <{tag}>python3-no-such-key</{tag}>\n", 1)
    assert unknown_keys(text) == [(tag, "python3-no-such-key")]


def test_a_group_depend_is_not_a_key() -> None:
    text = _package_xml().replace("</license>\n", "</license>\n  <group_depend>some_group</group_depend>\n", 1)
    assert unknown_keys(text) == []


def test_the_snapshot_is_rosdistros_full_sorted_key_list_at_a_named_commit() -> None:
    header, keys = _snapshot()
    assert HEADER.fullmatch(header), header
    assert keys == sorted(set(keys)), "sorted, one key a line, no duplicates"
    assert all(k and not k.startswith("#") and k == k.strip() and " " not in k for k in keys)
    # the full lists, not only the keys package.xml needs: Jazzy packages, base.yaml and python.yaml keys
    assert len(keys) > 4000, len(keys)
    assert {"rclpy", "builtin_interfaces", "ackermann_msgs", "nav2_bringup"} <= set(keys)  # jazzy/distribution
    assert {"cmake", "git", "boost"} <= set(keys)  # rosdep/base.yaml
    assert {"python3-numpy", "python3-opencv", "python3-rosbags-pip"} <= set(keys)  # rosdep/python.yaml
    assert "ament_python" not in keys


def test_the_keys_of_rosdep_ballscrew_ros_yaml_are_ones_rosdistro_lacks() -> None:
    """A key of both would be defined twice (rosdep takes the first source's rule)."""
    custom = set(yaml.safe_load(CUSTOM.read_text()))
    assert custom and custom.isdisjoint(_snapshot()[1]), sorted(custom & set(_snapshot()[1]))


def _write_rosdistro(root) -> None:
    distribution = {
        "type": "distribution",
        "version": 2,
        "release_platforms": {"ubuntu": ["noble"]},
        "repositories": {
            "multi": {  # a repository releasing several packages
                "release": {
                    "packages": ["multi_a", "multi_b"],
                    "tags": {"release": "release/jazzy/{package}/{version}"},
                    "url": "https://example.invalid/multi-release.git",
                    "version": "1.0.0-1",
                },
            },
            "single": {  # no packages list: the repository's one package, named as it
                "release": {
                    "tags": {"release": "release/jazzy/{package}/{version}"},
                    "url": "https://example.invalid/single-release.git",
                    "version": "2.0.0-1",
                },
            },
            "unreleased": {"release": {"url": "https://example.invalid/unreleased-release.git"}},
            "source_only": {"source": {"type": "git", "url": "https://example.invalid/s.git", "version": "main"}},
        },
    }
    (root / "jazzy").mkdir(parents=True)
    (root / "rosdep").mkdir()
    (root / "jazzy" / "distribution.yaml").write_text(yaml.safe_dump(distribution))
    (root / "rosdep" / "base.yaml").write_text("cmake:\n  ubuntu: [cmake]\nboost:\n  ubuntu: [libboost-all-dev]\n")
    (root / "rosdep" / "python.yaml").write_text("python3-numpy:\n  ubuntu: [python3-numpy]\n")
    (root / "rosdep" / "gentoo.yaml").write_text("not-read:\n  gentoo: [x]\n")


def test_the_update_script_reads_rosdistro_as_rosdep_does(tmp_path) -> None:
    """The script's Jazzy package names are what rosdistro's DistributionFile lists as ``release_packages`` (the
    packages rosdep makes keys of: each repository with a ``release`` entry, by its ``packages`` or its own name),
    and it writes the header and sorted list the snapshot has."""
    _write_rosdistro(tmp_path)
    distribution = yaml.safe_load((tmp_path / "jazzy" / "distribution.yaml").read_text())
    names = update_rosdistro_keys.package_names(distribution)
    assert names == {"multi_a", "multi_b", "single", "unreleased"}
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t.invalid"]
    for args in (["init", "-q"], ["add", "."], ["commit", "-q", "-m", "snapshot"]):
        subprocess.run([*git, *args], check=True, capture_output=True)
    commit = subprocess.run([*git, "rev-parse", "HEAD"], check=True, capture_output=True, text=True).stdout.strip()
    out = tmp_path / "keys.txt"
    for checkout in (tmp_path, tmp_path / ".git"):  # a work tree, and a bare git directory read at HEAD
        assert update_rosdistro_keys.main([str(checkout), "-o", str(out)]) == 0
        header, *keys = out.read_text().splitlines()
        match = HEADER.fullmatch(header)
        assert match and match["commit"] == commit, header
        assert keys == ["boost", "cmake", "multi_a", "multi_b", "python3-numpy", "single", "unreleased"]

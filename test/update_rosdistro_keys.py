"""Rebuild test/data/rosdistro_jazzy_keys.txt, the rosdistro snapshot test/test_package_keys.py checks package.xml
against, from a checkout of https://github.com/ros/rosdistro (a work tree, or a bare git directory, read at HEAD):

    python test/update_rosdistro_keys.py ~/src/rosdistro

The snapshot holds every key ``rosdep`` resolves for Jazzy from rosdistro, one per line, sorted: the package names
of ``jazzy/distribution.yaml`` (each repository with a ``release`` entry contributes its ``release.packages``, or
its own name when that list is absent, as rosdistro's ReleaseRepositorySpecification reads it) and the top-level
keys of ``rosdep/base.yaml`` and ``rosdep/python.yaml``. A header line names the rosdistro commit.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import yaml

OUT = Path(__file__).resolve().parent / "data" / "rosdistro_jazzy_keys.txt"
DISTRIBUTION = "jazzy/distribution.yaml"
ROSDEP_FILES = ("rosdep/base.yaml", "rosdep/python.yaml")


def _git(checkout: Path, *args: str) -> str:
    flag = ["--git-dir", str(checkout)] if (checkout / "HEAD").is_file() else ["-C", str(checkout)]
    return subprocess.run(["git", *flag, *args], capture_output=True, text=True, check=True).stdout


def _read(checkout: Path, path: str) -> str:
    """``path`` of the checkout: the work tree's file, or HEAD's blob of a bare git directory."""
    if (checkout / path).is_file():
        return (checkout / path).read_text()
    return _git(checkout, "show", f"HEAD:{path}")


def package_names(distribution: dict) -> set[str]:
    """The released package names of a rosdistro distribution file (the keys rosdep makes ``ros-<distro>-*``)."""
    names: set[str] = set()
    for repo_name, repo in (distribution.get("repositories") or {}).items():
        release = repo.get("release")
        if release is None:
            continue  # doc/source-only repository: rosdep has no key for it
        names.update(release.get("packages") or [repo_name])
    return names


def rosdistro_keys(read) -> set[str]:
    """Every Jazzy key; ``read(path)`` returns the text of a rosdistro file."""
    keys = package_names(yaml.safe_load(read(DISTRIBUTION)))
    for path in ROSDEP_FILES:
        keys.update(yaml.safe_load(read(path)))
    odd = sorted(repr(k) for k in keys if not isinstance(k, str))  # a YAML 1.1 `yes:`/`on:` key read as a bool
    if odd:
        raise ValueError(f"keys that are not strings: {odd}")
    return keys


def render(keys: set[str], commit: str, date: str) -> str:
    header = (
        f"# ros/rosdistro {commit} ({date}): package names of {DISTRIBUTION} and keys of "
        f"{' and '.join(ROSDEP_FILES)}; regenerate: python test/update_rosdistro_keys.py <rosdistro checkout>"
    )
    return "\n".join([header, *sorted(keys)]) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkout", type=Path, help="ros/rosdistro work tree or bare git directory")
    parser.add_argument("-o", "--output", type=Path, default=OUT)
    args = parser.parse_args(argv)
    commit, date = _git(args.checkout, "log", "-1", "--format=%H %cs", "HEAD").split()
    keys = rosdistro_keys(lambda path: _read(args.checkout, path))
    args.output.write_text(render(keys, commit, date))
    print(f"{args.output}: {len(keys)} keys from rosdistro {commit}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The compiled kernels' cache is keyed by their sources: a kernel that inlines a function of another file is
compiled afresh when that file changes (numba alone checks only the defining file's time stamp)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from conftest import PYTHON

from ballscrew_ros.physics import jit


def _copy_sources(dst: Path) -> None:
    package = Path(jit.PACKAGE)
    for entry in jit.KERNEL_SOURCES:
        src = package / entry
        if src.is_dir():
            shutil.copytree(src, dst / entry, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            (dst / entry).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / entry)


def test_the_key_follows_every_kernel_source_and_nothing_else(tmp_path: Path) -> None:
    _copy_sources(tmp_path)
    assert jit.source_key(str(tmp_path)) == jit.source_key()
    (tmp_path / "README.md").write_text("not a kernel source")
    assert jit.source_key(str(tmp_path)) == jit.source_key()
    stage = tmp_path / "physics" / "twomass_stage.py"  # inlined into twomass.advance, defined elsewhere
    stage.write_text(stage.read_text() + "\n# changed\n")
    assert jit.source_key(str(tmp_path)) != jit.source_key()


def test_a_process_caches_its_kernels_under_the_key() -> None:
    code = "import numba\nfrom ballscrew_ros.physics import jit\nprint(jit.CACHE, numba.config.CACHE_DIR)"
    out = subprocess.run([PYTHON, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out[0] == "True" and Path(out[1]).name == jit.source_key()

"""What the runs used: Tables 1–2, the §6 gains and controller options (:func:`parameters`), the software
(:func:`software_versions`), the git commit of the code (:func:`code_revision`), and the report's "Parameters and
software" section (:func:`parameters_section`)."""

from __future__ import annotations

import platform
import subprocess
import sys
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

from ballscrew_ros.reporting.document import Heading, Paragraph, Section, Table

PACKAGES = (
    "numpy",
    "scipy",
    "numba",
    "matplotlib",
    "scikit-fuzzy",
    "rosbags",
    "mcap",
    "mcap-ros2-support",
    "rclpy",
)
FUZZY_INPUT_SETS = ("N", "Z", "P")
FUZZY_OUTPUT_SETS = ("NB", "NS", "ZO", "PS", "PB")
GAINS = ("lam", "eta", "phi")
FRICTION_UNITS = "LuGre friction, SI: N·m/rad, N·m·s/rad, N·m, rad/s"


def parameters() -> dict[str, Any]:
    """Tables 1–2, the §6 gains and the controller options (fuzzy MFs, scales, reading) the runs use."""
    from ballscrew_ros.control.config import CHAPTER_GAINS, ControllerConfig
    from ballscrew_ros.physics.params import BOUND, MECHANICS, NOMINAL, TRUE

    cfg = ControllerConfig()
    return {
        "mechanics": {"J_rot": MECHANICS.J_rot, "m": MECHANICS.m, "l_p": MECHANICS.l_p, "J": MECHANICS.J},
        "friction": {"true": TRUE.as_dict(), "nominal (hat)": NOMINAL.as_dict(), "bound (tilde)": BOUND.as_dict()},
        "gains": CHAPTER_GAINS,
        "options": {
            k: v for k, v in cfg.as_dict().items() if k not in (*GAINS, "dt", "fuzzy_input_mf", "fuzzy_output_mf")
        },
        "fuzzy_input_mf": dict(zip(FUZZY_INPUT_SETS, cfg.fuzzy_input_mf, strict=True)),
        "fuzzy_output_mf": dict(zip(FUZZY_OUTPUT_SETS, cfg.fuzzy_output_mf, strict=True)),
    }


def software_versions() -> dict[str, str]:
    """Python, platform, this package and the libraries the runs used (``importlib.metadata``, no imports)."""
    from ballscrew_ros import __version__

    out = {"ballscrew_ros": __version__, "python": sys.version.split()[0], "platform": platform.platform()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The ``ballscrew_ros`` folder whose git checkout :func:`code_revision` reads."""
UNKNOWN = "unknown"


def code_revision(package_dir: Path = PACKAGE_DIR) -> dict[str, Any]:
    """The code that runs: ``{"commit": <git rev-parse HEAD>, "dirty": <uncommitted or untracked changes>}`` when
    ``package_dir`` is tracked in a git checkout, else ``{"commit": "unknown", "dirty": None}`` (an installed
    package, no git, or a folder git does not track)."""

    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(package_dir), *args], capture_output=True, text=True, timeout=20,
                              check=True)  # fmt: skip
        return done.stdout.strip()

    try:
        git("ls-files", "--error-unmatch", "__init__.py")  # the package's own files are in this checkout
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain"))
    except (OSError, subprocess.SubprocessError):
        return {"commit": UNKNOWN, "dirty": None}
    return {"commit": commit, "dirty": dirty}


def revision_text(revision: Mapping[str, Any]) -> str:
    """A :func:`code_revision` as one line: ``git <sha>`` (``+ uncommitted changes``), or ``unknown (…)``."""
    if revision.get("commit", UNKNOWN) == UNKNOWN:
        return f"{UNKNOWN} (not run from a git checkout)"
    return f"git {revision['commit']}" + (" + uncommitted changes" if revision.get("dirty") else "")


def _pairs(items: Mapping[str, Any], prefix: str = "") -> list[list[Any]]:
    return [[f"{prefix}{k}", v] for k, v in items.items()]


def parameters_section(
    settings: Mapping[str, Any],
    timings: Mapping[str, float],
    processes: int = 0,
    revision: Mapping[str, Any] | None = None,
) -> Section:
    """Tables 1–2, the §6 gains, the controller options, the run ``settings``, the software (with the code's
    ``revision``, :func:`code_revision` if not given) and the wall ``timings`` (s) of the report's parts, and how
    many node ``processes`` its ROS graphs started."""
    sec = Section("Parameters and software", "parameters")
    p = parameters()
    m = p["mechanics"]
    rows = [["J_rot (kg·m²)", m["J_rot"]], ["m (kg)", m["m"]], ["l_p (m/rad)", m["l_p"]],
            ["J = J_rot + m·l_p² (kg·m²)", m["J"]]]  # fmt: skip
    sec.add(Heading("Table 1", "mechanics"), Table(["parameter", "value"], rows))
    names = list(next(iter(p["friction"].values())))
    rows = [[k, *(v[n] for n in names)] for k, v in p["friction"].items()]
    sec.add(Heading("Table 2", FRICTION_UNITS), Table(["preset", *names], rows))
    rows = [[c, *(g[k] for k in GAINS)] for c, g in p["gains"].items()]
    sec.add(Heading("§6 gains"), Table(["controller", "λ (1/s)", "η", "φ (rad/s)"], rows))
    rows = [*_pairs(p["options"]), *_pairs(p["fuzzy_input_mf"], "input MF "),
            *_pairs(p["fuzzy_output_mf"], "output MF ")]  # fmt: skip
    sec.add(Heading("Controller options and fuzzy MFs", "triangles on [−1, 1]"), Table(["option", "value"], rows))
    sec.add(Heading("Run settings"), Table(["setting", "value"], _pairs(settings)))
    code = revision_text(code_revision() if revision is None else revision)
    sec.add(Heading("Software"), Table(["software", "version"], [["ballscrew_ros code", code],
                                                                 *_pairs(software_versions())]))  # fmt: skip
    if timings:
        sec.add(Heading("Wall time (s)"), Table(["part", "s"], [[k, f"{v:.1f}"] for k, v in timings.items()]))
    if processes:
        sec.add(Paragraph(f"The ROS graphs started {processes} node processes (one log each under bags/logs)."))
    return sec

"""The axis description: one YAML file with the mechanics of Table 1 (J_rot, m, l_p) and the torque limit, the
LuGre set of Table 2 (σ₀, σ₁, σ₂, F_C, F_S, v_s; eqs 1-3), the optional backlash block of §2.1 and the encoder.

:class:`AxisDescription` is the typed value, :func:`load_axis` / :func:`dump_axis` its file (SI units, the keys of
:data:`KEYS`; doc/axis.md has the table). The presets of :mod:`ballscrew_ros.physics.params` are the source of
truth: ``config/axes/{true,nominal,bound}.yaml`` are written from them by :func:`write_presets` (``python -m
ballscrew_ros.physics.axis_file``) and test/test_axis_file.py checks the shipped files equal what it writes. An
invalid file is one ValueError line naming the file, the field and the rule: ``axis file my.yaml: friction.Fs =
0.1 must be >= friction.Fc (0.2)``. Pure Python (PyYAML), no ROS.
"""

from __future__ import annotations

import difflib
import math
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ballscrew_ros import yaml_file
from ballscrew_ros.physics import encoder
from ballscrew_ros.physics.params import (
    MECHANICS,
    PRESETS,
    BacklashParams,
    FrictionParams,
    MechanicalParams,
    get_preset,
)

if TYPE_CHECKING:
    from ballscrew_ros.physics.backlash import Plant


@dataclass(frozen=True, slots=True)
class Encoder:
    """The screw's rotary encoder: ``counts_per_rev`` counts per revolution, 0 = ideal (θ unquantized)."""

    counts_per_rev: float = 0.0

    def __post_init__(self) -> None:
        value = self.counts_per_rev
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            raise ValueError(f"Encoder.counts_per_rev must be finite and >= 0 (0 = ideal), got {value!r}")

    @property
    def resolution(self) -> float | None:
        """The quantum q = 2π / counts_per_rev (rad, :func:`~ballscrew_ros.physics.encoder.resolution`); None
        for the ideal encoder."""
        return encoder.resolution(self.counts_per_rev) if self.counts_per_rev else None


@dataclass(frozen=True, slots=True)
class AxisDescription:
    """One simulated axis: Table 1 ``mechanics``, a Table 2 ``friction`` set, the §2.1 ``backlash`` coupling
    (None: the rigid axis of eq (5)), the ``encoder`` and ``torque_limit``, the saturation of the applied torque
    (N·m; None: none given, the plant node's ``max_torque`` applies and the offline loop has none)."""

    mechanics: MechanicalParams
    friction: FrictionParams
    backlash: BacklashParams | None = None
    encoder: Encoder = field(default_factory=Encoder)
    torque_limit: float | None = None

    def __post_init__(self) -> None:
        limit = self.torque_limit
        if limit is not None and not (_is_number(limit) and math.isfinite(limit) and limit > 0.0):
            raise ValueError(f"AxisDescription.torque_limit must be finite and > 0 (None = none), got {limit!r}")

    def plant(self, state: tuple[float, ...] = (0.0, 0.0, 0.0)) -> Plant:
        """The plant of this axis (:func:`~ballscrew_ros.physics.backlash.make_plant`) at ``state``; the compiled
        integrator is loaded here, so a node that only reads the file (the reference) never loads numba."""
        from ballscrew_ros.physics.backlash import make_plant

        return make_plant(self.friction, self.mechanics, self.backlash, state)

    def as_dict(self) -> dict[str, Any]:
        """The file's structure (:data:`KEYS`) as plain values: what :func:`dump_axis` writes and the plant's
        run description records."""
        return {
            "mechanics": {**asdict(self.mechanics), "torque_limit": self.torque_limit},
            "friction": self.friction.as_dict(),
            "backlash": None if self.backlash is None else self.backlash.as_dict(),
            "encoder": {"counts_per_rev": self.encoder.counts_per_rev},
        }


def preset_axis(name: str) -> AxisDescription:
    """The chapter's axis with Table 2 preset ``name``: Table 1 mechanics, rigid, ideal encoder, no torque
    limit (what ``preset:=name`` simulates)."""
    return AxisDescription(MECHANICS, get_preset(name))


# ------------------------------------------------------------------------------------------- the file format

Rule = Callable[[float], bool]
_POSITIVE: tuple[str, Rule] = ("> 0", lambda v: v > 0.0)
_NON_NEGATIVE: tuple[str, Rule] = (">= 0", lambda v: v >= 0.0)


@dataclass(frozen=True)
class Key:
    """One key of a block: unit, what it is (doc/axis.md's table), its rule, whether it may be left out (then
    ``default``) and whether it may be infinite (``.inf``) or null."""

    unit: str
    text: str
    rule: tuple[str, Rule] = _POSITIVE
    required: bool = True
    default: Any = None
    infinite: bool = False
    nullable: bool = False


_BL = BacklashParams()
KEYS: dict[str, dict[str, Key]] = {
    "mechanics": {
        "J_rot": Key("kg·m²", "screw + motor inertia J_rot (Table 1; J = J_rot + m·l_p², eqs 4-5)"),
        "m": Key("kg", "moving mass of the table m (Table 1)"),
        "l_p": Key("m/rad", "lead pitch l_p (Table 1): table travel x = l_p·θ"),
        "torque_limit": Key("N·m", "saturation of the applied torque; null = none (the plant node's max_torque)",
                            required=False, nullable=True),
    },
    "friction": {
        "sigma0": Key("N·m/rad", "bristle stiffness σ₀ (eq 1)"),
        "sigma1": Key("N·m·s/rad", "bristle damping σ₁ (eq 2)", _NON_NEGATIVE),
        "sigma2": Key("N·m·s/rad", "viscous coefficient σ₂ (eq 2)", _NON_NEGATIVE),
        "Fc": Key("N·m", "Coulomb torque F_C (eq 3)"),
        "Fs": Key("N·m", "static (break-away) torque F_S (eq 3), >= F_C"),
        "vs": Key("rad/s", "Stribeck velocity v_s (eq 3)"),
    },
    "backlash": {
        "backlash": Key("m", "total width of the deadband (m of table travel)", _NON_NEGATIVE),
        "asymmetry": Key("1", "split a of the deadband: b± = backlash·(1 ± a)/2", ("in (-1, 1)",
                         lambda v: -1.0 < v < 1.0), required=False, default=_BL.asymmetry),
        "stiffness": Key("N/m", "axial stiffness k_a of screw, nut and bearings; .inf = rigid (backlash 0 only)",
                         required=False, default=_BL.stiffness, infinite=True),
        "damping": Key("N·s/m", "damping c_a across the contact", _NON_NEGATIVE, required=False,
                       default=_BL.damping),
        "table_viscous": Key("N·s/m", "viscous friction c_t of the table's guides", _NON_NEGATIVE,
                             required=False, default=_BL.table_viscous),
    },
    "encoder": {
        "counts_per_rev": Key("1/rev", "encoder counts per screw revolution (q = 2π/counts rad); 0 = ideal",
                              _NON_NEGATIVE),
    },
}  # fmt: skip
"""Every block of the file and its keys (SI units). ``backlash`` is the one optional block (null or left out:
the rigid axis); the table's linear scale of full-closed feedback reads with the encoder's quantum as travel."""

OPTIONAL_BLOCKS = ("backlash",)


class AxisFileError(ValueError):
    """An invalid axis file: the message is one line, ``axis file PATH: FIELD ... RULE``."""


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(where: Callable[[str], AxisFileError], name: str, value: Any, key: Key) -> float | None:
    """``value`` of field ``name`` as a float (a string such as ``1e-3``, which YAML 1.1 reads as text, too),
    checked against ``key``; None if the key is nullable and null."""
    if value is None and key.nullable:
        return None
    number = value
    if isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            number = None
    if not _is_number(number):
        raise where(f"{name} = {value!r} must be a number ({key.unit})" + (" or null" if key.nullable else ""))
    number = float(number)
    if math.isnan(number) or (math.isinf(number) and not (key.infinite and number > 0)):
        raise where(f"{name} = {value!r} must be finite" + (" (or .inf)" if key.infinite else ""))
    text, ok = key.rule
    if not ok(number):
        raise where(f"{name} = {value!r} must be {text}")
    return number


def _block(where: Callable[[str], AxisFileError], name: str, data: Any) -> dict[str, float | None]:
    """The checked values of block ``name``: a mapping of :data:`KEYS` ``[name]``, no other key, none missing."""
    keys = KEYS[name]
    if not isinstance(data, Mapping):
        raise where(f"{name} must be a mapping of {', '.join(keys)}, got {data!r}")
    for k in data:
        if k not in keys:
            raise where(f"unknown key {name}.{k}{_closest(str(k), keys)}; {name} has {', '.join(keys)}")
    out: dict[str, float | None] = {}
    for k, key in keys.items():
        if k not in data:
            if key.required:
                raise where(f"{name}.{k} is missing ({key.text}, {key.unit})")
            out[k] = key.default
        else:
            out[k] = _number(where, f"{name}.{k}", data[k], key)
    return out


def _closest(name: str, known: Mapping[str, Any]) -> str:
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def axis_from_dict(data: Any, source: str = "<dict>") -> AxisDescription:
    """The :class:`AxisDescription` of a file's parsed YAML ``data``; :class:`AxisFileError` naming ``source``,
    the field and the rule (the cross-field rules too: F_S ≥ F_C, a deadband needs a finite stiffness)."""

    def where(message: str) -> AxisFileError:
        return AxisFileError(f"axis file {source}: {message}")

    if not isinstance(data, Mapping):
        raise where(f"expected a mapping of {', '.join(KEYS)}, got {data!r}")
    for k in data:
        if k not in KEYS:
            raise where(f"unknown key {k!r}{_closest(str(k), KEYS)}; the blocks are {', '.join(KEYS)}")
    for k in KEYS:
        if k not in data and k not in OPTIONAL_BLOCKS:
            raise where(f"{k} is missing (the blocks are {', '.join(KEYS)}; only backlash may be left out)")
    mech = _block(where, "mechanics", data["mechanics"])
    fr = _block(where, "friction", data["friction"])
    if fr["Fs"] < fr["Fc"]:
        raise where(f"friction.Fs = {fr['Fs']!r} must be >= friction.Fc ({fr['Fc']!r})")
    bl = None if data.get("backlash") is None else _block(where, "backlash", data["backlash"])
    if bl is not None and math.isinf(bl["stiffness"]) and bl["backlash"] > 0.0:
        raise where(f"backlash.backlash = {bl['backlash']!r} > 0 needs a finite backlash.stiffness (got .inf)")
    enc = _block(where, "encoder", data["encoder"])
    limit = mech.pop("torque_limit")
    try:  # the dataclasses' own checks, the last word (the rules above give the file's messages first)
        return AxisDescription(
            mechanics=MechanicalParams(**mech),
            friction=FrictionParams(**fr),
            backlash=None if bl is None else BacklashParams(**bl),
            encoder=Encoder(enc["counts_per_rev"]),
            torque_limit=limit,
        )
    except ValueError as exc:
        raise where(str(exc)) from None


def load_axis(path: str | os.PathLike[str]) -> AxisDescription:
    """The axis described by the YAML file ``path``; :class:`AxisFileError` (one line) if it cannot be read or
    is not a valid description."""
    path = Path(path)
    data = yaml_file.load(path, "axis file", AxisFileError)
    return axis_from_dict(data, str(path))


def _float(value: float | None) -> str:
    """A number as YAML 1.1 reads it back as the same float: repr (exact), a dot in the mantissa (``1.0e-05``,
    not ``1e-05``, which PyYAML reads as text), ``.inf``; None as ``null``."""
    if value is None:
        return "null"
    value = float(value)
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    text = repr(value)
    mantissa, e, exponent = text.partition("e")
    return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text


HEADER = """\
# Axis description of ballscrew_ros (doc/axis.md): the simulated plant, not the controller's model.
# SI units throughout (kg, m, rad, s, N·m); the unit of each key is in its comment.
"""


def axis_text(axis: AxisDescription, comment: str = "") -> str:
    """The YAML text of ``axis``: :data:`HEADER`, ``comment`` lines, then every block and key of :data:`KEYS`
    with its unit and meaning as a comment (``backlash: null`` for the rigid axis)."""
    lines = [HEADER.rstrip("\n"), *(f"# {line}" if line else "#" for line in comment.splitlines())]
    values = axis.as_dict()
    for block, keys in KEYS.items():
        if values[block] is None:
            lines.append(f"{block}: null  # optional: the deadband of §2.1 ({', '.join(keys)}); null = rigid")
            continue
        lines.append(f"{block}:")
        for k, key in keys.items():
            entry = f"  {k}: {_float(values[block][k])}"
            lines.append(f"{entry:<34s} # {key.unit}: {key.text}")
    return "\n".join(lines) + "\n"


def dump_axis(axis: AxisDescription, path: str | os.PathLike[str], comment: str = "") -> None:
    """Write ``axis`` to ``path`` as :func:`axis_text`; :func:`load_axis` reads back an equal description."""
    Path(path).write_text(axis_text(axis, comment), encoding="utf-8")


# ------------------------------------------------------------------------------------- the shipped presets

SHARE = ("share", "ballscrew_ros", "config", "axes")
"""Where setup.py installs ``config/axes/*.yaml``, under an install prefix."""


def preset_comment(name: str) -> str:
    """The comment of the shipped file of preset ``name``: where it comes from and how it is checked."""
    return (
        f"Table 1 mechanics with the Table 2 preset {name!r}: written from ballscrew_ros/physics/params.py\n"
        "(PRESETS) by `python -m ballscrew_ros.physics.axis_file`; test/test_axis_file.py checks this file.\n"
        "Copy it to describe your own axis; the chapter gives no torque limit, encoder or backlash."
    )


def axes_dir() -> Path | None:
    """The folder of the shipped axis files: the source tree's ``config/axes`` (a checkout, an editable
    install), else ``share/ballscrew_ros/config/axes`` of an install prefix (colcon's, found from the package's
    own location or AMENT_PREFIX_PATH; pip's, sys.prefix); None if none is found."""
    here = Path(__file__).resolve()
    candidates = [here.parents[2] / "config" / "axes"]
    candidates += [p.joinpath(*SHARE) for p in here.parents]  # <prefix>/lib/python3.x/site-packages/...
    ament = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    candidates += [Path(p).joinpath(*SHARE) for p in ament if p]
    candidates.append(Path(sys.prefix).joinpath(*SHARE))
    return next((c for c in candidates if c.is_dir()), None)


def shipped_axes() -> dict[str, Path]:
    """The shipped axis files by name (``true``, ``nominal``, ``bound``), those found in :func:`axes_dir`."""
    folder = axes_dir()
    return {} if folder is None else {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def resolve_axis(spec: str | os.PathLike[str]) -> Path:
    """The file ``spec`` names: a path, or, when no file of that name exists, a shipped axis's name (``true``,
    ``nominal``, ``bound``, with or without ``.yaml``); a missing file is left to :func:`load_axis` to report."""
    path = Path(spec)
    if path.exists() or path.parent != Path("."):
        return path
    return shipped_axes().get(path.stem if path.suffix == ".yaml" else path.name, path)


def write_presets(folder: str | os.PathLike[str]) -> list[Path]:
    """Write every preset of :data:`~ballscrew_ros.physics.params.PRESETS` as ``folder/<name>.yaml``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name in PRESETS:
        dump_axis(preset_axis(name), folder / f"{name}.yaml", preset_comment(name))
        written.append(folder / f"{name}.yaml")
    return written


def _field_names() -> dict[str, tuple[str, ...]]:
    """The dataclass fields each block maps onto (a check of :data:`KEYS` in the tests)."""
    return {
        "mechanics": (*(f.name for f in fields(MechanicalParams)), "torque_limit"),
        "friction": tuple(f.name for f in fields(FrictionParams)),
        "backlash": tuple(f.name for f in fields(BacklashParams)),
        "encoder": tuple(f.name for f in fields(Encoder)),
    }


if __name__ == "__main__":  # regenerate the shipped files: python -m ballscrew_ros.physics.axis_file [FOLDER]
    target = sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "config" / "axes"
    for written in write_presets(target):
        print(written)


def lead_of(spec: str) -> float:
    """The lead l_p (m/rad, x = l_p·θ) of the axis file ``spec`` (a path or a shipped axis's name; '' = Table
    1's): what turns mm of travel into screw angle for the reference, and the table's reading for the law."""
    return load_axis(resolve_axis(spec)).mechanics.l_p if spec else MECHANICS.l_p

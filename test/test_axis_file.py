"""The axis description file (physics/axis_file.py, doc/axis.md): dump and load round trip, the shipped files are
the presets, every invalid file is one line naming the field and the rule, ``simulate --axis`` equals the plant
built in code, and a real plant node run with ``axis:=FILE`` (lockstep, with its controller and reference)
equals the offline loop and records the file's values in its run description."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from conftest import Collector, description_qos, unique_by_stamp

from ballscrew_ros.control import ControllerConfig
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.plant_loop import PlantLoop, axis_of, describe
from ballscrew_ros.loop.trajectory import Step
from ballscrew_ros.physics import axis_file
from ballscrew_ros.physics.axis_file import (
    KEYS,
    AxisDescription,
    Encoder,
    axis_text,
    dump_axis,
    load_axis,
    preset_axis,
    preset_comment,
    resolve_axis,
    shipped_axes,
)
from ballscrew_ros.physics.backlash import TwoMassPlant, make_plant
from ballscrew_ros.physics.encoder import resolution
from ballscrew_ros.physics.params import MECHANICS, PRESETS, BacklashParams, FrictionParams, MechanicalParams

ROOT = Path(__file__).resolve().parents[1]
MINE = AxisDescription(
    mechanics=MechanicalParams(J_rot=3.0e-4, m=40.0, l_p=8.0e-4),
    friction=FrictionParams(sigma0=1.5e5, sigma1=300.0, sigma2=0.3, Fc=3.0, Fs=4.5, vs=2e-3),
    backlash=BacklashParams(backlash=4e-6, asymmetry=0.1),
    encoder=Encoder(8192),
    torque_limit=15.0,
)
"""A made-up axis (no preset): other mechanics and friction, a deadband, an encoder and a torque limit."""


def valid() -> dict[str, Any]:
    """The parsed YAML of :data:`MINE`."""
    return yaml.safe_load(axis_text(MINE))


def test_dump_then_load_gives_the_same_axis(tmp_path: Path) -> None:
    rigid_viscous = AxisDescription(MINE.mechanics, MINE.friction, BacklashParams(stiffness=math.inf,
                                    table_viscous=2.5), Encoder(), 1e-5)  # fmt: skip
    long_numbers = AxisDescription(
        MINE.mechanics, MINE.friction, None, Encoder(5026548.245743669), 12.345678901234567
    )
    for i, axis in enumerate((MINE, rigid_viscous, long_numbers, *map(preset_axis, PRESETS))):
        dump_axis(axis, tmp_path / f"{i}.yaml", "a comment\n\nof two paragraphs")
        assert load_axis(tmp_path / f"{i}.yaml") == axis
    text = (tmp_path / "1.yaml").read_text()
    assert "stiffness: .inf" in text and "torque_limit: 1.0e-05" in text  # YAML 1.1 reads both back as floats
    assert set(KEYS) == set(axis_file._field_names())
    assert {b: tuple(k) for b, k in KEYS.items()} == axis_file._field_names()  # a key per dataclass field


def test_the_shipped_files_are_the_presets(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """config/axes/<preset>.yaml is what write_presets writes from PRESETS (params.py is the source of truth),
    setup.py installs them, and they are found in the source tree and under an install prefix."""
    assert set(shipped_axes()) == set(PRESETS)
    for name, path in shipped_axes().items():
        assert path == ROOT / "config" / "axes" / f"{name}.yaml"
        assert path.read_text(encoding="utf-8") == axis_text(preset_axis(name), preset_comment(name)), (
            f"{path} differs from PRESETS[{name!r}]: python -m ballscrew_ros.physics.axis_file rewrites it"
        )
        assert load_axis(path) == preset_axis(name) and resolve_axis(name) == resolve_axis(f"{name}.yaml") == path
    assert 'glob("config/axes/*.yaml")' in (ROOT / "setup.py").read_text()
    # an install (colcon's or pip's prefix): <prefix>/lib/python3.x/site-packages/ballscrew_ros/physics
    installed = tmp_path / "lib" / "python3" / "site-packages" / "ballscrew_ros" / "physics" / "axis_file.py"
    share = tmp_path.joinpath(*axis_file.SHARE)
    axis_file.write_presets(share)
    monkeypatch.setattr(axis_file, "__file__", str(installed))
    assert axis_file.axes_dir() == share and resolve_axis("bound") == share / "bound.yaml"


def rule_cases() -> list[tuple[str, Any, str]]:
    """(field, value, the message after ``axis file PATH: ``); field ``a.b`` is set (``None``: deleted)."""
    return [
        ("friction.Fs", 0.1, "friction.Fs = 0.1 must be >= friction.Fc (3.0)"),
        ("friction.Fc", 0, "friction.Fc = 0 must be > 0"),
        ("friction.vs", -0.001, "friction.vs = -0.001 must be > 0"),
        ("friction.sigma0", 0.0, "friction.sigma0 = 0.0 must be > 0"),
        ("friction.sigma1", -1.0, "friction.sigma1 = -1.0 must be >= 0"),
        ("friction.sigma2", -0.5, "friction.sigma2 = -0.5 must be >= 0"),
        ("friction.Fs", None, "friction.Fs is missing (static (break-away) torque F_S (eq 3), >= F_C, N·m)"),
        ("friction.Fcc", 1.0, "unknown key friction.Fcc (did you mean 'Fc'?); friction has sigma0, sigma1, "
                              "sigma2, Fc, Fs, vs"),
        ("friction.vs", "fast", "friction.vs = 'fast' must be a number (rad/s)"),
        ("mechanics.m", 0, "mechanics.m = 0 must be > 0"),
        ("mechanics.J_rot", True, "mechanics.J_rot = True must be a number (kg·m²)"),
        ("mechanics.l_p", math.nan, "mechanics.l_p = nan must be finite"),
        ("mechanics.l_p", math.inf, "mechanics.l_p = inf must be finite"),
        ("mechanics.torque_limit", -5.0, "mechanics.torque_limit = -5.0 must be > 0"),
        ("mechanics.torque_limit", "none", "mechanics.torque_limit = 'none' must be a number (N·m) or null"),
        ("mechanics.J_rot", None, "mechanics.J_rot is missing (screw + motor inertia J_rot (Table 1; J = J_rot + "
                                  "m·l_p², eqs 4-5), kg·m²)"),
        ("encoder.counts_per_rev", -1, "encoder.counts_per_rev = -1 must be >= 0"),
        ("encoder", None, "encoder is missing (the blocks are mechanics, friction, backlash, encoder; only "
                          "backlash may be left out)"),
        ("backlash.asymmetry", 1.0, "backlash.asymmetry = 1.0 must be in (-1, 1)"),
        ("backlash.stiffness", math.inf, "backlash.backlash = 4e-06 > 0 needs a finite backlash.stiffness (got "
                                         ".inf)"),
        ("backlash.stiffness", -math.inf, "backlash.stiffness = -inf must be finite (or .inf)"),
        ("backlash.damping", -1.0, "backlash.damping = -1.0 must be >= 0"),
        ("friction", [1, 2], "friction must be a mapping of sigma0, sigma1, sigma2, Fc, Fs, vs, got [1, 2]"),
        ("frction", {}, "unknown key 'frction' (did you mean 'friction'?); the blocks are mechanics, friction, "
                        "backlash, encoder"),
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "value", "message"), rule_cases(), ids=[f"{c[0]}={c[1]!r}" for c in rule_cases()]
)
def test_every_invalid_file_is_one_line_naming_the_field_and_the_rule(
    tmp_path: Path, name: str, value: Any, message: str
) -> None:
    data = valid()
    *blocks, key = name.split(".")
    target = data[blocks[0]] if blocks else data
    if value is None:
        del target[key]
    else:
        target[key] = value
    path = tmp_path / "my.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ValueError) as exc:
        load_axis(path)
    assert str(exc.value) == f"axis file {path}: {message}"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "mechanics: [",
            "not valid YAML at line 1, column 13: expected the node content, but found '<stream end>'",
        ),
        ("- 1\n- 2\n", "expected a mapping of mechanics, friction, backlash, encoder, got [1, 2]"),
        ("", "expected a mapping of mechanics, friction, backlash, encoder, got None"),
    ],
)
def test_a_file_that_is_no_description_is_one_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as exc:
        load_axis(path)
    assert str(exc.value) == f"axis file {path}: {message}"
    with pytest.raises(ValueError, match=r"^axis file .*missing\.yaml: no such file$"):
        load_axis(tmp_path / "missing.yaml")


@pytest.mark.slow  # compiles the two-mass kernels: the long runs, ./scripts/test -m slow
def test_simulate_with_an_axis_file_equals_the_plant_built_in_code(tmp_path: Path, run_cli) -> None:
    """``simulate --axis`` runs the file's plant, encoder and torque limit (as the law's saturation, the plant
    node's max_torque offline); numbers like 2e-3, which YAML 1.1 reads as text, are numbers."""
    path = tmp_path / "mine.yaml"
    path.write_text(axis_text(MINE).replace("vs: 0.002 ", "vs: 2e-3  "), encoding="utf-8")
    assert "vs: 2e-3" in path.read_text() and load_axis(path) == MINE
    out = json.loads(run_cli("simulate", "--axis", str(path), "--duration", "0.3", "--json",
                             "--out", str(tmp_path / "run.npz")).out)  # fmt: skip
    assert out["axis"] == {"file": str(path), **MINE.as_dict()} and out["config"]["max_torque"] == 15.0
    plant = make_plant(
        FrictionParams(sigma0=1.5e5, sigma1=300.0, sigma2=0.3, Fc=3.0, Fs=4.5, vs=0.002),
        MechanicalParams(J_rot=3e-4, m=40.0, l_p=8e-4),
        BacklashParams(backlash=4e-6, asymmetry=0.1),
    )
    cfg = ControllerConfig.for_controller("smc", max_torque=15.0)
    ref = Step(amplitude_mm=1.0)  # simulate's default reference
    res = sim.run("smc", ref, 0.3, 1000.0, cfg, plant=plant, encoder_resolution=resolution(8192))
    saved = np.load(tmp_path / "run.npz")
    for name in ("theta", "omega", "torque", "x", "theta_measured"):
        np.testing.assert_array_equal(saved[name], getattr(res, name), err_msg=name)
    assert np.max(np.abs(res.torque)) == 15.0  # the limit acted
    default = sim.run("smc", ref, 0.3, 1000.0)
    assert not np.array_equal(default.theta, res.theta)


def test_simulate_and_compare_with_a_shipped_axis_equal_the_default(tmp_path: Path, run_cli) -> None:
    """The shipped ``true`` axis is the default plant: the same figures, offline run for run."""
    plain = json.loads(run_cli("simulate", "--duration", "0.2", "--json").out)
    shipped = json.loads(run_cli("simulate", "--axis", "true", "--duration", "0.2", "--json").out)
    assert shipped["figures"] == plain["figures"] and shipped["axis"]["friction"] == PRESETS["true"].as_dict()
    args = ("compare", "--time-scale", "0.02", "--json")
    a, b = (json.loads(run_cli(*args, *extra).out) for extra in ((), ("--axis", "config/axes/true.yaml")))
    assert a["table"] == b["table"]


@pytest.mark.parametrize(
    ("argv", "error"),
    [
        (("simulate", "--axis", "true", "--encoder-counts", "4096"), "--encoder-counts: the axis file sets"),
        (("bringup", "--axis", "nope.yaml"), "argument --axis: axis file"),
    ],
)
def test_the_clis_refuse_a_conflict_or_a_bad_file_in_one_line(argv: tuple[str, ...], error: str, capsys) -> None:
    from ballscrew_ros.__main__ import main

    with pytest.raises(SystemExit) as exc:
        main(list(argv))
    assert exc.value.code == 2 and error in capsys.readouterr().err


def test_bringup_passes_the_axis_file_to_the_plant_and_its_lead_to_the_others(tmp_path: Path) -> None:
    """The plant takes the whole file; the reference turns mm into screw angle and the controller the table's
    reading and its µm with the file's lead, not Table 1's."""
    from ballscrew_ros.cli.bringup import graph, parse_args
    from ballscrew_ros.loop.control_loop import ControlLoop
    from ballscrew_ros.nodes.controller import PARAMS as CONTROLLER
    from ballscrew_ros.nodes.reference import PARAMS as REFERENCE
    from ballscrew_ros.nodes.reference import build_reference

    dump_axis(MINE, tmp_path / "mine.yaml")
    args = parse_args(["--axis", str(tmp_path / "mine.yaml"), "--mode", "lockstep"])
    nodes = {n.executable: n for n in graph(args).nodes}
    assert {nodes[e].params["axis"] for e in ("plant", "controller", "reference")} == {str(tmp_path / "mine.yaml")}
    assert MINE.mechanics.l_p != MECHANICS.l_p
    reference = {p.name: p.default for p in REFERENCE} | {"axis": str(tmp_path / "mine.yaml")}
    assert build_reference(reference).sample(1.0).theta == pytest.approx(1e-3 / MINE.mechanics.l_p, rel=1e-15)
    values = {p.name: p.default for p in CONTROLLER} | {"axis": str(tmp_path / "mine.yaml")}
    assert ControlLoop(values, 1000, print, print, print).l_p == MINE.mechanics.l_p


def test_the_plant_loop_takes_the_axis_and_refuses_a_conflicting_parameter(tmp_path: Path) -> None:
    from test_plant_loop import VALUES

    dump_axis(MINE, tmp_path / "mine.yaml")
    defaults = {**VALUES, "axis": "", "backlash": 0.0, "backlash_asymmetry": 0.0, "axial_stiffness": 1e8,
                "contact_damping": 1.0, "table_viscous": 0.0, "max_torque": 100.0}  # fmt: skip
    values = {**defaults, "axis": str(tmp_path / "mine.yaml")}
    axis = axis_of(values, defaults)
    assert axis == MINE and axis_of(defaults, defaults) is None
    loop = PlantLoop(values, 1_000_000, lambda _: None, lambda: None, lambda *_: None, axis)
    assert isinstance(loop.plant, TwoMassPlant) and loop.plant.mechanics == MINE.mechanics
    assert loop.resolution == resolution(8192) and loop.plant.friction == MINE.friction
    desc = describe(values, {}, axis)
    assert desc["axis"] == {"file": str(tmp_path / "mine.yaml"), **MINE.as_dict()} and desc["l_p"] == 8e-4
    for name, value in (
        ("preset", "bound"),
        ("encoder_resolution", 1e-3),
        ("backlash", 1e-5),
        ("max_torque", 5.0),
    ):
        with pytest.raises(ValueError, match=rf"describes the axis; leave out {name}:={value}"):
            axis_of({**values, name: value}, defaults)


# -------------------------------------------------------------------------------------- a real plant node

DURATION = 0.1  # s of simulated time (100 samples)


@pytest.mark.ros
@pytest.mark.numeric
def test_a_plant_node_with_an_axis_file_runs_it_and_describes_it(tmp_path: Path, start_graph, ros_node) -> None:
    """plant axis:=FILE (lockstep, with controller and reference) equals ``sim.run`` of the same axis bit for
    bit (θ quantized by the file's encoder, the table a second joint, the applied torque clipped at the file's
    limit) and its latched run description holds the file's values."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
    from ballscrew_ros.loop.trajectory import reference_params

    path = tmp_path / "mine.yaml"
    dump_axis(MINE, path)
    ref = Step(amplitude_mm=1.0)
    states = Collector(ros_node, JointState, "/ax/joint_states")
    descriptions: list[dict[str, Any]] = []
    ros_node.create_subscription(String, "/ax/run_description", lambda m: descriptions.append(json.loads(m.data)),
                                 description_qos())  # fmt: skip
    nodes = (
        NodeSpec("controller", {"controller": "smc"}, "ax"),
        NodeSpec("reference", reference_params(ref), "ax"),
        NodeSpec("plant", {"mode": "lockstep", "duration": DURATION, "axis": str(path)}, "ax"),
    )
    procs = start_graph(GraphSpec(nodes, listeners=(("ax", "joint_states"),)))
    assert procs["ax.plant"].wait(120) == 0, procs["ax.plant"].log()
    n = round(DURATION * 1000)
    assert states.wait_for(n + 1, 30), len(states)
    got = unique_by_stamp(states.messages)
    cfg, plant = sim.axis_arguments(MINE, ControllerConfig.for_controller("smc"))
    offline = sim.run("smc", ref, DURATION, 1000.0, cfg, **plant)
    assert [m.name for m in got[:1]] == [["screw", "table"]]
    np.testing.assert_array_equal([m.position[0] for m in got[:n]], offline.theta_measured)
    np.testing.assert_array_equal([m.velocity[0] for m in got[:n]], offline.omega)
    np.testing.assert_array_equal([m.effort[0] for m in got[1:]], offline.torque)  # clipped at 15 N·m
    assert np.max(np.abs(offline.torque)) == 15.0
    plant_desc = next(d for d in descriptions if d["node"] == "plant")
    assert plant_desc["axis"] == {"file": str(path), **MINE.as_dict()}
    assert plant_desc["l_p"] == 8e-4 and plant_desc["preset"] is None
    assert plant_desc["coupling"] == MINE.backlash.as_dict()


@pytest.mark.ros
def test_a_plant_node_refuses_an_invalid_file_or_a_conflict_in_one_line(tmp_path: Path, start_node) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(axis_text(MINE).replace("Fs: 4.5", "Fs: 2.0"))
    for params, line in (
        (("-p", f"axis:={bad}"), f"error: axis file {bad}: friction.Fs = 2.0 must be >= friction.Fc (3.0)"),
        (("-p", "axis:=nominal", "-p", "preset:=bound"), "error: axis:=nominal describes the axis; leave out "
                                                         "preset:=bound (or edit the file)"),
    ):  # fmt: skip
        proc = start_node("plant", "--ros-args", *params)
        assert proc.wait(60) == 2, proc.log()
        assert line in proc.log().splitlines(), proc.log()

"""Start-up parameters a node would ignore (a misspelt name, a wrong node key, ``-p`` of an
undeclared name) and params files rcl cannot read are refused with one ``error:`` line, exit 2, before the run.

Real node processes (``python -m ballscrew_ros <node> --ros-args ...``) in the test's DDS domain; the shipped
config/*.yaml files, which the launch file passes, run a lockstep graph to its end as before.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ballscrew_ros.graph.spec import GraphSpec, NodeSpec

ROOT = Path(__file__).resolve().parents[1]
PLANT_YAML = ROOT / "config" / "plant.yaml"


def _refused(proc, *words: str) -> str:
    """The one ``error:`` line of a node that refused to start (exit 2, no traceback) naming every word."""
    code, log = proc.wait(30), proc.log()
    errors = [line for line in log.splitlines() if line.startswith("error:")]
    assert code == 2 and "Traceback" not in log and len(errors) == 1, f"exit {code}, log:\n{log}"
    assert all(w in errors[0] for w in words), errors[0]
    return errors[0]


def _shipped_graph(extra: tuple[str, ...] = ()) -> GraphSpec:
    """Plant, controller, reference, each with its config/<node>.yaml (as the launch file), lockstep, 0.2 s;
    ``extra`` params files go to the plant after its own (at normal priority: a lockstep ping-pong)."""
    nodes = []
    for exe, params in (("plant", {"mode": "lockstep", "duration": 0.2}), ("controller", {}), ("reference", {})):
        files = ("--params-file", str(ROOT / "config" / f"{exe}.yaml"))
        more = tuple(a for f in extra for a in ("--params-file", f)) if exe == "plant" else ()
        nodes.append(NodeSpec(exe, {**params, "thread_priority": 0}, args=("--ros-args", *files, *more)))
    return GraphSpec(tuple(nodes))


@pytest.mark.fault(
    "bad start-up parameters",
    happens="a misspelt name (comand_timeout), wrong node key, unknown -p, invalid value (λ = −1, NaN, an unknown"
    " controller) or unreadable params file stops the node at start (bringup: before any node starts): exit 2, one"
    " error line naming it and the closest known name or the reason",
    counted="nothing, it never runs",
)
def test_a_misspelt_parameter_in_a_params_file_stops_the_node(start_graph, tmp_path: Path) -> None:
    """comand_timeout in a params file stops the plant, naming command_timeout; the shipped files alone run."""
    typo = tmp_path / "typo.yaml"
    typo.write_text("/**/plant:\n  ros__parameters:\n    comand_timeout: 0.01\n")
    procs = start_graph(_shipped_graph())  # the shipped files alone: the run ends normally
    code, log = procs["plant"].wait(60), procs["plant"].log()
    assert code == 0 and "error:" not in log, log
    procs = start_graph(_shipped_graph((str(typo),)))
    _refused(procs["plant"], "'comand_timeout'", "'command_timeout'", "/plant")


@pytest.mark.fault("bad start-up parameters")
def test_a_wrong_node_key_in_a_params_file_stops_the_node(start_node, tmp_path: Path) -> None:
    """A params file whose node key names no node (plnat) or not this one stops the node, exit 2"""
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("/**/plnat:\n  ros__parameters:\n    duration: 0.5\n")
    other = tmp_path / "other.yaml"
    other.write_text("/y/plant:\n  ros__parameters:\n    duration: 0.5\n")
    a = start_node("plant", "--ros-args", "--params-file", str(wrong), "-p", "mode:=lockstep")
    b = start_node("plant", "--ros-args", "-r", "__ns:=/x", "--params-file", str(other), "-p", "mode:=lockstep")
    _refused(a, "'/**/plnat'", "'/**/plant'")
    _refused(b, "sets nothing for node /x/plant", "'/y/plant'")


@pytest.mark.fault("bad start-up parameters")
def test_an_unknown_minus_p_parameter_stops_the_node(start_node) -> None:
    """-p bogus:=1 (global or node-prefixed) stops the plant, exit 2, naming it"""
    a = start_node("plant", "--ros-args", "-p", "bogus:=1", "-p", "mode:=lockstep")
    b = start_node("plant", "--ros-args", "-p", "plant:comand_timeout:=0.1", "-p", "mode:=lockstep")
    _refused(a, "unknown parameter 'bogus'")
    _refused(b, "'comand_timeout'", "'command_timeout'")


BRINGUP_REFUSED = [
    (["-p", "plant:bogus=1"], "error: plant: unknown parameter 'bogus'"),
    (["--controller", "pid"], "error: controller: controller must be one of ['smc', 'csmc', 'fsmc'], got 'pid'"),
    (["--duration", "1e9"], "error: plant: duration must be finite and in [0, 1e+06], got 1000000000.0"),
    (["-p", "controller:lam=-3"], "error: controller: lam must be finite and in (0, 1e+06], got -3"),
    (["--reference", "bogus"], "error: reference: type must be one of ['step', 'sine'"),
    (["--amplitude-mm", "500"], "500 mm is beyond the axis' travel of ±100 mm"),
    (["--record", "/proc/no/bag"], "--record /proc/no/bag: cannot write in /proc"),
]


@pytest.mark.fault("bad start-up parameters")
@pytest.mark.parametrize(("args", "line"), BRINGUP_REFUSED, ids=[" ".join(a) for a, _ in BRINGUP_REFUSED])
def test_bringup_refuses_bad_arguments_before_any_node_starts(args: list[str], line: str) -> None:
    """Bringup checks every node's parameters against the node's own table (and the
    amplitude against the axis' travel, a --record folder by writing in it) before it starts a process: one
    error line, exit 2, no node's output, no traceback."""
    argv = [sys.executable, "-m", "ballscrew_ros", "bringup", "--mode", "lockstep", "--duration", "0.2", *args]
    run = subprocess.run(argv, capture_output=True, text=True, timeout=60, cwd=ROOT, env=dict(os.environ))
    out = run.stdout + run.stderr
    errors = [ln for ln in run.stderr.splitlines() if "error:" in ln]
    assert run.returncode == 2 and len(errors) == 1 and line in errors[0], out
    assert "Traceback" not in out and "[INFO]" not in out and "configured" not in out, out  # no node started


@pytest.mark.fault("bad start-up parameters")
def test_a_missing_or_malformed_params_file_stops_the_node(start_node, tmp_path: Path) -> None:
    """A missing, malformed or folder params file is one error line, exit 2, no RCLError trace"""
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**/plant:\n  ros__parameters: [1, \n    mode: }\n")
    cases = {
        "no such file": tmp_path / "missing.yaml",
        "not valid YAML at line": bad,
        "is a folder": tmp_path,
    }
    procs = {w: start_node("plant", "--ros-args", "--params-file", str(p)) for w, p in cases.items()}
    for words, proc in procs.items():
        _refused(proc, words)


@pytest.mark.fault("bad start-up parameters")
def test_a_recorder_with_an_unknown_parameter_leaves_no_bag(start_node, tmp_path: Path) -> None:
    """recorder -p bogus:=1 is refused before its bag folder exists"""
    bag = tmp_path / "bag"
    _refused(start_node("recorder", "-o", str(bag), "--ros-args", "-p", "bogus:=1"), "'bogus'", "/recorder")
    assert not bag.exists()

"""The shipped params files config/<node>.yaml are the nodes' parameter tables written out: the same names and
defaults, every one a value the node accepts."""

from __future__ import annotations

import os
import subprocess

import yaml
from conftest import PYTHON, ROOT

from ballscrew_ros.loop import realtime
from ballscrew_ros.nodes import params_yaml
from ballscrew_ros.nodes.parameters import node_params
from ballscrew_ros.nodes.params_file import read_params_file


def test_the_shipped_files_are_what_the_tables_write() -> None:
    env = {k: v for k, v in os.environ.items() if k != realtime.PRIORITY_ENV}
    out = subprocess.run([PYTHON, "-m", "ballscrew_ros.nodes.params_yaml", "--check"], cwd=ROOT, env=env,
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr


def test_every_value_in_a_shipped_file_is_declared_and_accepted() -> None:
    import importlib

    for exe in params_yaml.NODES:
        path = params_yaml.CONFIG / f"{exe}.yaml"
        assert read_params_file(path) == [f"/**/{exe}"]
        given = yaml.safe_load(path.read_text())[f"/**/{exe}"]["ros__parameters"]
        table = {p.name: p for p in node_params(importlib.import_module(f"ballscrew_ros.nodes.{exe}"))}
        unset = {name for name, p in table.items() if p.default is None or p.default == []}
        assert set(given) == set(table) - unset - {"autostart"}, exe
        for name, value in given.items():
            kind = list if table[name].kind is tuple else table[name].kind  # a YAML list is a list
            assert type(value) is kind and table[name].check(value) is None, (exe, name, value)


def test_a_changed_default_makes_the_check_fail(tmp_path, monkeypatch) -> None:
    monkeypatch.delenv(realtime.PRIORITY_ENV, raising=False)
    for path, text in params_yaml.expected().items():
        (tmp_path / path.name).write_text(text.replace("rate_hz: 1000.0", "rate_hz: 500.0"))
    monkeypatch.setattr(params_yaml, "CONFIG", tmp_path)
    assert params_yaml.main(["--check"]) == 1
    assert params_yaml.main([]) == 0 and params_yaml.main(["--check"]) == 0

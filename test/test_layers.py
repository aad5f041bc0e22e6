"""The package's layers: each folder imports only from the folders below it, and only nodes/ and graph/ import
rclpy or ROS message packages (the README's "Layout")."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "ballscrew_ros"
LAYERS = ("physics", "wire", "control", "loop", "bag", "analysis", "studies", "reporting", "nodes", "graph",
          "reproduction", "cli")  # fmt: skip
"""Bottom to top."""
ROS = {"rclpy", "rcl_interfaces", "sensor_msgs", "std_msgs", "trajectory_msgs", "diagnostic_msgs",
       "rosgraph_msgs", "builtin_interfaces", "lifecycle_msgs", "std_srvs"}  # fmt: skip


def imports(path: Path) -> set[str]:
    """Every module ``path`` imports, at any depth (lazy imports inside functions included)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            if node.module == "ballscrew_ros":
                out |= {f"ballscrew_ros.{a.name}" for a in node.names}
    return out


def modules() -> list[tuple[str, Path]]:
    """(layer, file) of every module in a layer folder."""
    return [
        (p.relative_to(PACKAGE).parts[0], p)
        for p in sorted(PACKAGE.rglob("*.py"))
        if len(p.relative_to(PACKAGE).parts) > 1
    ]


def test_every_folder_is_a_layer() -> None:
    assert {layer for layer, _ in modules()} == set(LAYERS)


def test_each_layer_imports_only_from_the_layers_below_it() -> None:
    wrong = []
    for layer, path in modules():
        for name in imports(path):
            parts = name.split(".")
            above = (
                parts[0] == "ballscrew_ros" and len(parts) > 1 and parts[1] in LAYERS[LAYERS.index(layer) + 1 :]
            )
            if above:
                wrong.append(f"{path.relative_to(PACKAGE)} imports {name}")
    assert not wrong, wrong


def test_only_nodes_and_graph_import_ros() -> None:
    wrong = [
        f"{path.relative_to(PACKAGE)} imports {name}"
        for layer, path in modules()
        for name in imports(path)
        if name.split(".")[0] in ROS and layer not in ("nodes", "graph")
    ]
    top = [p for p in PACKAGE.glob("*.py") if any(n.split(".")[0] in ROS for n in imports(p))]
    assert not wrong and not top, (wrong, top)

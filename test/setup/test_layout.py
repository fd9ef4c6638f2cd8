"""The house rules of the package layout (docs/ARCHITECTURE.md), checked on the source with the AST.

- at most six modules directly in core/; the rest in one sub-package per domain;
- dependencies point down: each area imports only the areas below it (the table ``ALLOWED``), the
  core never imports rclpy, the message package, rosbags, yaml or matplotlib, and the rclpy-free
  levels (core, messages, io, dashboard, plots) never import rclpy;
- every module in ros/ runs a node (a Node class, or a node it creates) and has ``main()``;
- a command only parses, calls and prints: no function in commands/ longer than 60 lines.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "sts_monitor"

#: area -> the areas it may import (besides itself, ``errors`` and the package's ``__version__``)
CORE_LOW = {"core.vocabulary", "core.stamps", "core.basin", "core.balance_map", "core.body", "core.segmentation",
            "core.rig"}
CORE_MID = CORE_LOW | {"core.profile", "core.synth"}
CORE_LIVE = CORE_MID | {"core.live"}
CORE_HIGH = CORE_LIVE | {"core.calibration", "core.evaluation"}
ALLOWED: dict[str, set[str]] = {
    "core.vocabulary": set(),
    "core.stamps": set(),
    **{a: CORE_LOW for a in CORE_LOW - {"core.vocabulary", "core.stamps"}},
    **{a: CORE_MID for a in CORE_MID - CORE_LOW},
    "core.live": CORE_LIVE,
    **{a: CORE_HIGH for a in CORE_HIGH - CORE_LIVE},
    "messages": CORE_HIGH,
    "io": CORE_HIGH | {"messages"},
    "dashboard": CORE_HIGH | {"messages"},
    "plots": CORE_HIGH | {"dashboard", "io", "messages"},
    "ros_support": CORE_HIGH | {"messages"},
    "ros": CORE_HIGH | {"messages", "io", "dashboard", "ros_support"},
    "apps": CORE_HIGH | {"messages", "io", "dashboard", "plots", "ros_support"},
    "commands": CORE_HIGH | {"messages", "io", "dashboard", "plots", "apps", "ros_support", "commands",
                              "installation"},
    "cli": {"commands"},
    "installation": CORE_HIGH | {"messages", "io"},
}
COMMON = {"errors", "sts_monitor"}
ROS_ONLY = {"rclpy", "sts_monitor_msgs", "rcl_interfaces", "std_msgs", "std_srvs", "geometry_msgs", "diagnostic_msgs",
            "builtin_interfaces", "lifecycle_msgs", "visualization_msgs"}
FORBIDDEN_EXTERNAL = {
    **{a: ROS_ONLY | {"rosbags", "yaml", "matplotlib"} for a in CORE_HIGH},
    "messages": ROS_ONLY | {"matplotlib"},
    "io": ROS_ONLY | {"matplotlib"},
    "dashboard": ROS_ONLY | {"matplotlib"},
    "plots": ROS_ONLY,
}


def _area(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1 or parts[1] in ("__init__", "errors", "__version__"):
        return "sts_monitor"
    if parts[1] == "core" and len(parts) > 2 and parts[2] != "__init__":
        return f"core.{parts[2]}"
    return "core.vocabulary" if parts[1] == "core" else parts[1]


def _modules() -> Iterator[tuple[str, Path]]:
    for f in sorted(PKG.rglob("*.py")):
        yield ".".join(f.relative_to(ROOT).with_suffix("").parts), f


def _imports(tree: ast.AST) -> Iterator[tuple[int, str]]:
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module
            for a in node.names:
                yield node.lineno, f"{node.module}.{a.name}"
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name


def test_core_has_at_most_six_modules_of_its_own() -> None:
    own = sorted(p.name for p in (PKG / "core").glob("*.py"))
    assert len(own) <= 6, f"core/ holds {own}: put a domain's modules in its sub-package"


def test_dependencies_point_down() -> None:
    wrong: list[str] = []
    for module, path in _modules():
        src = _area(module)
        if src == "sts_monitor":
            continue
        allowed = ALLOWED.get(src)
        assert allowed is not None, f"{module}: area {src!r} is not in the layout table (docs/ARCHITECTURE.md)"
        for line, name in _imports(ast.parse(path.read_text())):
            top = name.split(".")[0]
            if top == "sts_monitor":
                tgt = _area(name)
                if tgt not in allowed | COMMON | {src} and not name.startswith("sts_monitor.__version__"):
                    wrong.append(f"{path.relative_to(ROOT)}:{line} ({src}) imports {name} ({tgt})")
            elif top in FORBIDDEN_EXTERNAL.get(src, set()):
                wrong.append(f"{path.relative_to(ROOT)}:{line} ({src}) imports {name}")
    assert not wrong, "imports against the layout:\n" + "\n".join(wrong)


def test_every_ros_module_runs_a_node() -> None:
    for path in sorted((PKG / "ros").glob("*.py")):
        if path.name == "__init__.py":
            continue
        tree = ast.parse(path.read_text())
        names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
        node_class = any(isinstance(n, ast.ClassDef) and any(getattr(b, "id", getattr(b, "attr", "")) in
                                                             ("Node", "LifecycleNode") for b in n.bases)
                         for n in tree.body)
        creates_node = "create_node" in path.read_text()  # a tool node (player, recorder) made in main()
        assert node_class or creates_node, f"{path.relative_to(ROOT)} runs no node: ros/ holds nodes only"
        assert "main" in names, f"{path.relative_to(ROOT)} has no main()"


@pytest.mark.parametrize("path", sorted((PKG / "commands").glob("*.py")), ids=lambda p: p.name)
def test_commands_are_thin(path: Path) -> None:
    long = [f"{n.name} ({n.end_lineno - n.lineno + 1} lines)" for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno is not None
            and n.end_lineno - n.lineno + 1 > 60]
    assert not long, f"{path.relative_to(ROOT)}: {', '.join(long)} — move the library code to its domain"

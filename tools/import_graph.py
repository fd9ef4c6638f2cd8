"""Print the package-level import graph of sts_monitor, read from the source's AST.

One line per area (``core.<domain>``, ``messages``, ``io``, ``ros``, ...): the areas it imports,
module level and inside functions, and the outside libraries that matter for the layering
(``<rclpy>``, ``<rosbags>``, ``<yaml>``, ``<matplotlib>``, ``<sts_monitor_msgs>``). The rules the graph
must obey are checked by test/setup/test_layout.py; this script is for looking.

Usage: python3 tools/import_graph.py [CHECKOUT]   (default: this checkout)
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

OUTSIDE = ("rclpy", "rosbags", "sts_monitor_msgs", "yaml", "matplotlib")


def area(module: str) -> str:
    """The layout area of a dotted module name (``sts_monitor.core.basin.x`` → ``core.basin``)."""
    parts = module.split(".")
    if len(parts) == 1:
        return "sts_monitor"
    if parts[1] == "core" and len(parts) > 2:
        return f"core.{parts[2]}"
    return parts[1]


def imported_names(tree: ast.AST) -> list[str]:
    """Every absolute module (and ``module.name``) imported anywhere in ``tree``."""
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names += [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names += [a.name for a in node.names]
    return names


def graph(root: Path) -> dict[str, set[str]]:
    """Area → the areas and outside libraries it imports."""
    edges: dict[str, set[str]] = defaultdict(set)
    for f in sorted((root / "sts_monitor").rglob("*.py")):
        src = area(".".join(f.relative_to(root).with_suffix("").parts))
        for name in imported_names(ast.parse(f.read_text())):
            top = name.split(".")[0]
            if top == "sts_monitor" and area(name) != src:
                edges[src].add(area(name))
            elif top in OUTSIDE:
                edges[src].add(f"<{top}>")
    return edges


def main(argv: list[str]) -> int:
    root = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1]
    for src, targets in sorted(graph(root).items()):
        print(f"{src:18s} -> {', '.join(sorted(targets))}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

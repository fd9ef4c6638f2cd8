"""What ``launch/sts_monitor.launch.py`` starts, decided by plain code (no ``launch`` import).

The launch file declares :data:`LAUNCH_ARGUMENTS` and hands their values to :func:`launch_plan`,
which returns one :class:`NodeLaunch` per node: executable, name, namespace, the parameter files
from ``share/sts_monitor/config`` and the overrides. launch_ros writes the overrides to a
temporary file with ``yaml.dump`` (:func:`launch_ros_params_file` writes exactly that file), and
rcl reads it with YAML 1.1 rules where a plain ``N``, ``y`` or ``no`` is a boolean: so every
override here is a value that survives that trip as itself (the strategy goes by its name,
``natural``; the profile as an absolute path), and :func:`launch_plan` refuses one that would not.
The tests start the nodes with these files, so the launch file's parameters are tested without
the ``launch`` packages (which have no wheels for a pip install).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Union

import yaml

from sts_monitor.errors import StsMonitorError
from sts_monitor.io.node_params import ParamsError, strategy_name

Override = Union[str, int, float, bool]

#: name -> (default, description) of every ``ros2 launch sts_monitor sts_monitor.launch.py`` argument.
LAUNCH_ARGUMENTS: dict[str, tuple[str, str]] = {
    "profile": ("", "subject profile (.npz from `sts-monitor fit`); '' = UNKNOWN until LoadProfile"),
    "strategy": ("natural", "strategy whose basin is checked: natural | momentum_transfer | quasi_static "
                            "(or N | MT | QS)"),
    "controller": ("", "basin controller: inputbounds | fffb | lqr | naive ('' = config/balance_monitor.yaml's)"),
    "namespace": ("", "ROS namespace of every node and topic (e.g. rig1: /rig1/sts/alert); '' = none"),
    "use_com_estimator": ("true", "estimate the CoM from sts/markers (false: sts/com comes from elsewhere, "
                                  "e.g. OpenSim RT)"),
    "mocap_adapter": ("false", "start mocap_adapter: the lab's marker stream -> sts/markers"),
    "mocap_params": ("", "mocap_adapter parameter file (input type, topic, marker map, scale, axes); "
                         "'' = config/mocap_adapter.yaml"),
    "dashboard": ("true", "serve the operator dashboard (sts_dashboard, localhost)"),
    "dashboard_port": ("8080", "dashboard TCP port"),
    "scene_markers": ("true", "publish sts/visualization/markers (MarkerArray) for RViz / Foxglove"),
    "autostart": ("true", "balance_monitor configures and activates itself (false: it waits, unconfigured, for "
                          "`ros2 lifecycle set <ns>/balance_monitor configure` and `activate`)"),
}

_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


class LaunchPlanError(StsMonitorError):
    """A launch argument has a value the nodes cannot take (the message names it and what is accepted)."""


@dataclass(frozen=True)
class NodeLaunch:
    """One node of the launch: ``ros2 run sts_monitor <executable> --ros-args -r __node:=<name>
    [-r __ns:=<namespace>] --params-file <each file> --params-file <overrides as launch_ros writes them>``."""

    executable: str
    name: str
    namespace: str = ""
    param_files: tuple[Path, ...] = ()
    overrides: dict[str, Override] = field(default_factory=dict)

    def ros_arguments(self, overrides_file: Path | None = None) -> list[str]:
        """The ``--ros-args`` part of the command line launch_ros builds for this node."""
        out = ["--ros-args", "-r", f"__node:={self.name}"]
        if self.namespace:
            out += ["-r", f"__ns:={self.namespace}"]
        for f in self.param_files:
            out += ["--params-file", str(f)]
        if overrides_file is not None:
            out += ["--params-file", str(overrides_file)]
        return out


def _flag(args: Mapping[str, str], name: str) -> bool:
    v = str(args.get(name, LAUNCH_ARGUMENTS[name][0])).strip().lower()
    if v in _TRUE:
        return True
    if v in _FALSE:
        return False
    raise LaunchPlanError(f"launch argument {name}:={args.get(name)!r}: use true or false")


def _namespace(text: str) -> str:
    ns = text.strip().strip("/")
    if not ns:
        return ""
    for part in ns.split("/"):
        if not part or not (part[0].isalpha() or part[0] == "_") or not all(c.isalnum() or c == "_" for c in part):
            raise LaunchPlanError(f"launch argument namespace:={text!r} is not a ROS namespace "
                                  "(letters, digits and _ per part, each part starting with a letter or _)")
    return "/" + ns


def yaml_safe(name: str, value: Override) -> Override:
    """``value`` if it reaches the node as itself through launch_ros (``yaml.safe_load`` of a string
    value, then ``yaml.dump``) and rcl's parser (which also reads a plain y/Y/n/N as a boolean).

    Raises
    ------
    LaunchPlanError
        Naming the parameter, when it would arrive as another value or type.
    """
    if isinstance(value, str) and (value == "" or value in ("y", "Y", "n", "N") or yaml.safe_load(value) != value):
        seen = "a boolean" if value in ("y", "Y", "n", "N") else repr(yaml.safe_load(value))
        raise LaunchPlanError(f"parameter {name}: {value!r} would reach the node as {seen}, not as this string")
    return value


def launch_plan(args: Mapping[str, str], share: Path) -> list[NodeLaunch]:
    """The nodes ``sts_monitor.launch.py`` starts for these argument values (missing ones: defaults).

    ``share`` is ``share/sts_monitor`` (the launch file passes ``FindPackageShare``'s), whose
    ``config/*.yaml`` are every node's first parameter file.

    Raises
    ------
    LaunchPlanError
        For an unknown argument or a value the nodes would not take.
    """
    unknown = sorted(set(args) - set(LAUNCH_ARGUMENTS))
    if unknown:
        raise LaunchPlanError(f"unknown launch argument(s) {', '.join(unknown)}; known: {', '.join(LAUNCH_ARGUMENTS)}")
    a = {k: str(args.get(k, d)) for k, (d, _) in LAUNCH_ARGUMENTS.items()}
    ns = _namespace(a["namespace"])
    cfg = Path(share) / "config"
    profile = str(Path(a["profile"]).expanduser().resolve()) if a["profile"].strip() else ""
    try:
        strategy = strategy_name(a["strategy"])
    except ParamsError as exc:
        raise LaunchPlanError(f"launch argument strategy:={a['strategy']!r}: {exc}") from exc
    with_profile: dict[str, Override] = {"profile": profile} if profile else {}
    monitor: dict[str, Override] = {**with_profile, "strategy": strategy}
    if a["controller"].strip():
        monitor["controller"] = a["controller"].strip()
    if not _flag(a, "autostart"):  # config/balance_monitor.yaml says true
        monitor["autostart"] = False
    nodes: list[NodeLaunch] = []
    if _flag(a, "mocap_adapter"):
        mocap = Path(a["mocap_params"]).expanduser().resolve() if a["mocap_params"].strip() else cfg / "mocap_adapter.yaml"
        nodes.append(NodeLaunch("mocap_adapter", "mocap_adapter", ns, (mocap,)))
    if _flag(a, "use_com_estimator"):
        nodes.append(NodeLaunch("com_estimator", "com_estimator", ns, (cfg / "com_estimator.yaml",), dict(with_profile)))
    nodes.append(NodeLaunch("balance_monitor", "balance_monitor", ns, (cfg / "balance_monitor.yaml",), monitor))
    if _flag(a, "dashboard"):
        try:
            port = int(a["dashboard_port"])
        except ValueError:
            raise LaunchPlanError(f"launch argument dashboard_port:={a['dashboard_port']!r} is not a port number") from None
        if not 0 <= port <= 65535:
            raise LaunchPlanError(f"launch argument dashboard_port:={port} is not a port number (0-65535)")
        nodes.append(NodeLaunch("sts_dashboard", "sts_dashboard", ns, (), {"port": port}))
    if _flag(a, "scene_markers"):
        nodes.append(NodeLaunch("sts_scene_markers", "sts_scene_markers", ns))
    for n in nodes:
        for k, v in n.overrides.items():
            yaml_safe(f"{n.name}.{k}", v)
    return nodes


def launch_ros_params_file(node: NodeLaunch, path: Path) -> Path | None:
    """Write ``node``'s overrides as launch_ros does for a parameter dictionary (``yaml.dump`` of
    ``{'/**': {'ros__parameters': overrides}}``, block style); None when it has none."""
    if not node.overrides:
        return None
    path.write_text(yaml.dump({"/**": {"ros__parameters": dict(node.overrides)}}, default_flow_style=False))
    return path

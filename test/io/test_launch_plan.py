"""The launch file's decisions, without the launch packages (issue 15, 1 and 7)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

from sts_monitor.io.launch_plan import (LAUNCH_ARGUMENTS, LaunchPlanError, launch_plan, launch_ros_params_file,
                                        yaml_safe)
from sts_monitor.io.node_params import ParamsError, strategy_code, strategy_name

ROOT = Path(__file__).resolve().parents[2]
SHARE = ROOT  # the checkout is laid out like share/sts_monitor


def _by_name(nodes):
    return {n.name: n for n in nodes}


def test_defaults_start_the_monitor_pipeline_with_a_strategy_yaml_keeps_a_string(tmp_path: Path) -> None:
    nodes = _by_name(launch_plan({}, SHARE))
    assert list(nodes) == ["com_estimator", "balance_monitor", "sts_dashboard", "sts_scene_markers"]
    mon = nodes["balance_monitor"]
    assert mon.param_files == (SHARE / "config" / "balance_monitor.yaml",)
    assert mon.overrides == {"strategy": "natural"}
    f = launch_ros_params_file(mon, tmp_path / "p.yaml")
    assert f is not None
    assert yaml.safe_load(f.read_text()) == {"/**": {"ros__parameters": {"strategy": "natural"}}}
    assert all(not n.namespace for n in nodes.values())


@pytest.mark.parametrize("given, code", [("N", "N"), ("natural", "N"), ("MT", "MT"), ("momentum-transfer", "MT"),
                                         ("qs", "QS"), ("Quasi_Static", "QS")])
def test_strategy_codes_and_names_are_both_accepted(given: str, code: str) -> None:
    assert strategy_code(given) == code
    assert strategy_code(strategy_name(given)) == code
    nodes = _by_name(launch_plan({"strategy": given}, SHARE))
    assert strategy_code(str(nodes["balance_monitor"].overrides["strategy"])) == code


def test_every_argument_changes_what_it_names(tmp_path: Path) -> None:
    prof = tmp_path / "S07.npz"
    args = {"profile": str(prof), "strategy": "QS", "controller": "naive", "namespace": "/rig2/",
            "use_com_estimator": "false", "mocap_adapter": "true", "mocap_params": str(tmp_path / "lab.yaml"),
            "dashboard": "True", "dashboard_port": "8099", "scene_markers": "0", "autostart": "false"}
    assert set(args) == set(LAUNCH_ARGUMENTS)
    nodes = _by_name(launch_plan(args, SHARE))
    assert list(nodes) == ["mocap_adapter", "balance_monitor", "sts_dashboard"]
    assert {n.namespace for n in nodes.values()} == {"/rig2"}
    assert nodes["balance_monitor"].overrides == {"profile": str(prof.resolve()), "strategy": "quasi_static",
                                                  "controller": "naive", "autostart": False}
    assert nodes["mocap_adapter"].param_files == (tmp_path / "lab.yaml",)
    assert nodes["sts_dashboard"].overrides == {"port": 8099}
    ros = nodes["balance_monitor"].ros_arguments(tmp_path / "o.yaml")
    assert ros[:5] == ["--ros-args", "-r", "__node:=balance_monitor", "-r", "__ns:=/rig2"]


@pytest.mark.parametrize("args, text", [({"strategy": "XX"}, "strategy"), ({"namespace": "2rig"}, "namespace"),
                                        ({"dashboard": "maybe"}, "dashboard"), ({"dashboard_port": "http"}, "port"),
                                        ({"dashboard_port": "70000"}, "port"), ({"profil": "x"}, "unknown")])
def test_bad_arguments_are_refused_by_name(args: dict[str, str], text: str) -> None:
    with pytest.raises(LaunchPlanError, match=text):
        launch_plan(args, SHARE)


@pytest.mark.parametrize("value", ["N", "y", "no", "on", "123", "1.5", "", "null", "true"])
def test_values_yaml_would_turn_into_something_else_are_refused(value: str) -> None:
    with pytest.raises(LaunchPlanError):
        yaml_safe("x", value)
    assert yaml_safe("x", "natural") == "natural"
    assert yaml_safe("x", "/data/S01.npz") == "/data/S01.npz"


def test_unknown_strategy_names_the_spellings() -> None:
    with pytest.raises(ParamsError, match="natural"):
        strategy_code("fast")


def test_the_launch_file_declares_exactly_the_plans_arguments_and_uses_the_plan() -> None:
    """The launch file cannot be run here (no launch wheels): check what it is made of."""
    tree = ast.parse((ROOT / "launch" / "sts_monitor.launch.py").read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "sts_monitor.io.launch_plan"
                for a in n.names}
    assert {"LAUNCH_ARGUMENTS", "launch_plan"} <= imported
    calls = {n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
    assert {"DeclareLaunchArgument", "OpaqueFunction", "Node", "launch_plan"} <= calls
    # no string parameter handed to launch_ros outside the plan (where N would become false)
    assert not [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "ParameterValue"]

"""The launch file's nodes start with exactly the parameter files launch_ros writes (issue 15, 1, 6, 7).

launch_ros hands a node its parameter dictionary as a temporary file written with ``yaml.dump``;
rcl then reads a plain ``N`` as the boolean false, and balance_monitor refused ``strategy`` at
start-up ("Trying to set parameter 'strategy' to 'False' of type 'BOOL'"). Here every node of the
launch plan runs from the command line launch_ros builds (``--ros-args -r __node:= -r __ns:=
--params-file share/config/X.yaml --params-file <the dumped overrides>``), with the defaults and
with every argument changed, and must come up in its namespace with the overrides applied. The
launch packages have no wheels for a pip install, so the launch file itself is not executed here
(test/io/test_launch_plan.py checks what it is made of).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
pytest.importorskip("sts_monitor_msgs.msg", reason="sts_monitor_msgs is not built (run `make setup`)")

from sts_monitor.io.launch_plan import NodeLaunch, launch_plan, launch_ros_params_file  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
MODULES = {"com_estimator": "com_estimator_node", "balance_monitor": "balance_monitor_node",
           "sts_dashboard": "dashboard_node", "sts_scene_markers": "scene_markers_node",
           "mocap_adapter": "mocap_adapter_node"}

PROBE = r"""
import json, sys, time, rclpy
from rcl_interfaces.srv import GetParameters
want_nodes, want_topics, param_node, names = json.loads(sys.argv[1])
rclpy.init(); n = rclpy.create_node('launch_probe')
end = time.monotonic() + 90
def seen():
    nodes = {(ns.rstrip('/') + '/' + nm) for nm, ns in n.get_node_names_and_namespaces()}
    topics = {t for t, _ in n.get_topic_names_and_types()}
    return nodes, topics
while time.monotonic() < end:
    nodes, topics = seen()
    if set(want_nodes) <= nodes and set(want_topics) <= topics:
        break
    rclpy.spin_once(n, timeout_sec=0.2)
nodes, topics = seen()
values = {}
if param_node in nodes:
    cli = n.create_client(GetParameters, param_node + '/get_parameters')
    if cli.wait_for_service(timeout_sec=30):
        fut = cli.call_async(GetParameters.Request(names=names))
        while not fut.done() and time.monotonic() < end + 30:
            rclpy.spin_once(n, timeout_sec=0.1)
        if fut.result() is not None:
            values = {k: (v.string_value, v.type) for k, v in zip(names, fut.result().values)}
print(json.dumps({"nodes": sorted(nodes), "topics": sorted(topics), "params": values}), flush=True)
"""


def _start(node: NodeLaunch, env: dict[str, str], work: Path) -> subprocess.Popen:
    script = Path(sys.executable).parent / node.executable
    cmd = [str(script)] if script.is_file() else [sys.executable, "-m", f"sts_monitor.ros.{MODULES[node.executable]}"]
    overrides = launch_ros_params_file(node, work / f"launch_params_{node.name}.yaml")
    log = open(work / f"{node.name}.log", "w")
    return subprocess.Popen(cmd + node.ros_arguments(overrides), env=env, stdout=log, stderr=subprocess.STDOUT,
                            cwd=str(work))


def _run(args: dict[str, str], env: dict[str, str], work: Path, want_nodes: list[str], want_topics: list[str],
         param_node: str) -> dict:
    plan = launch_plan(args, ROOT)
    procs = {n.name: _start(n, env, work) for n in plan}
    try:
        probe = subprocess.run([sys.executable, "-c", PROBE, json.dumps([want_nodes, want_topics, param_node,
                                                                          ["strategy", "controller", "profile"]])],
                               env=env, capture_output=True, text=True, timeout=200)
        assert probe.returncode == 0, probe.stderr
        time.sleep(1.0)
        dead = {k: (p.poll(), (work / f"{k}.log").read_text()[-800:]) for k, p in procs.items() if p.poll() is not None}
        assert not dead, dead
        return json.loads(probe.stdout.strip().splitlines()[-1])
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.mark.dds
def test_launch_defaults(ros_env, tmp_path: Path) -> None:
    """Every default; the dashboard on port 0 (any free port) so parallel runs cannot collide."""
    seen = _run({"dashboard_port": "0"}, ros_env, tmp_path,
                ["/com_estimator", "/balance_monitor", "/sts_dashboard", "/sts_scene_markers"],
                ["/sts/balance_state", "/sts/com", "/sts/alert"], "/balance_monitor")
    assert seen["params"]["strategy"][0] == "natural", seen


@pytest.mark.dds
def test_launch_with_every_argument(ros_env, tmp_path: Path) -> None:
    """strategy:=N (the code that used to arrive as false), a namespace, the mocap adapter instead of
    nothing, no CoM estimator (an external CoM source), no dashboard, no scene markers."""
    from sts_monitor.io.package_data import demo_profile

    args = {"profile": str(demo_profile()), "strategy": "N", "controller": "inputbounds", "namespace": "rig1",
            "use_com_estimator": "false", "mocap_adapter": "true", "mocap_params": "", "dashboard": "false",
            "dashboard_port": "8080", "scene_markers": "false"}
    seen = _run(args, ros_env, tmp_path, ["/rig1/balance_monitor", "/rig1/mocap_adapter"],
                ["/rig1/sts/balance_state", "/rig1/sts/alert", "/rig1/sts/markers"], "/rig1/balance_monitor")
    assert seen["params"]["strategy"][0] == "natural"
    assert seen["params"]["profile"][0] == str(demo_profile().resolve())
    assert not any(t.startswith("/sts/") for t in seen["topics"]), seen["topics"]  # nothing left the namespace
    assert "/rig1/com_estimator" not in seen["nodes"]


@pytest.mark.dds
@pytest.mark.parametrize("module, name", [("balance_monitor_node", "strategi"), ("com_estimator_node", "rate_hzz"),
                                          ("mocap_adapter_node", "marker_mapp")])
def test_a_misspelt_parameter_stops_the_node_with_its_name(ros_env, tmp_path: Path, module: str, name: str) -> None:
    f = tmp_path / "p.yaml"
    f.write_text(f"/**:\n  ros__parameters:\n    {name}: 1\n")
    run = subprocess.run([sys.executable, "-m", f"sts_monitor.ros.{module}", "--ros-args", "--params-file", str(f)],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, (run.returncode, run.stderr[-2000:])
    assert f"unknown parameter(s) '{name}'" in run.stderr

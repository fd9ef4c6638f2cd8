"""package.xml, setup.py, LICENSE and CHANGELOG agree, and package.xml declares what the code imports (issue 15, 9)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from sts_monitor import __version__

ROOT = Path(__file__).resolve().parents[2]
#: ROS packages (not pip ones) that may appear in import statements
ROS_PACKAGES = {"rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "std_srvs", "geometry_msgs",
                "diagnostic_msgs", "visualization_msgs", "sts_monitor_msgs", "lifecycle_msgs", "launch", "launch_ros",
                "ament_index_python", "sensor_msgs", "nav_msgs", "tf2_ros"}


def _package():
    catkin_pkg = pytest.importorskip("catkin_pkg.package", reason="catkin_pkg is not installed (run `make setup`)")
    return catkin_pkg.parse_package(str(ROOT / "package.xml"))  # validates format 3 as rosdep/colcon do


def _imported_ros_packages() -> set[str]:
    found: set[str] = set()
    for f in [*(ROOT / "sts_monitor").rglob("*.py"), *(ROOT / "launch").glob("*.py")]:
        for node in ast.walk(ast.parse(f.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 else [])
            found |= {n.split(".")[0] for n in names} & ROS_PACKAGES
    return found


def test_versions_and_license_agree() -> None:
    pkg = _package()
    setup = (ROOT / "setup.py").read_text()
    assert pkg.version == __version__ == re.search(r'version="([^"]+)"', setup).group(1)
    assert [str(x) for x in pkg.licenses] == ["Apache-2.0"] and 'license="Apache-2.0"' in setup
    text = (ROOT / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    changelog = (ROOT / "CHANGELOG.rst").read_text()
    assert f"{pkg.version} (" in changelog and "Forthcoming" in changelog  # catkin_generate_changelog's layout


def test_package_xml_declares_exactly_the_ros_packages_the_code_imports() -> None:
    pkg = _package()
    declared = {d.name for d in pkg.exec_depends} & ROS_PACKAGES
    assert declared == _imported_ros_packages()


def test_setup_installs_what_the_commands_look_for() -> None:
    setup = (ROOT / "setup.py").read_text()
    for needed in ('"LICENSE"', '"CHANGELOG.rst"', "config/demo_profile", "bags/demo_session", "launch/*.py",
                   "config/marker_maps"):
        assert needed in setup, needed
    assert '"mocap_adapter": "sts_monitor.ros.mocap_adapter_node:main"' in setup

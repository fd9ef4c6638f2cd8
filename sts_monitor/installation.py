"""What this Python installation provides for sts_monitor: ROS 2, an RMW, our messages, the libraries.

:func:`run_checks` inspects the running interpreter and returns one :class:`Check` per component:
whether it was found, what it is, and what needs it (the offline commands need no ROS at all).
``sts-monitor doctor`` prints them.
"""

from __future__ import annotations

import importlib
import importlib.metadata as md
import os
import platform
import sys
from dataclasses import dataclass
from types import ModuleType


@dataclass
class Check:
    """One line of the report: a component, whether it was found, what it is, what needs it."""

    name: str
    ok: bool
    detail: str
    needed_for: str
    required: bool = True


def _version(dist: str) -> str | None:
    try:
        return md.version(dist)
    except md.PackageNotFoundError:
        return None


def _module(name: str) -> tuple[ModuleType | None, str]:
    try:
        return importlib.import_module(name), ""
    except Exception as exc:  # ImportError, or a broken shared library underneath
        return None, f"{type(exc).__name__}: {exc}"


def ros_distro() -> tuple[str | None, str]:
    """The ROS 2 distro: ``ROS_DISTRO`` of a sourced install, or the pip wheels' meta-package."""
    if os.environ.get("ROS_DISTRO"):
        return os.environ["ROS_DISTRO"], "from ROS_DISTRO (a sourced ROS 2 install)"
    for distro in ("jazzy", "kilted", "humble", "rolling"):
        v = _version(f"ros-{distro}-rclpy")
        if v:
            return distro, f"from the pip wheel ros-{distro}-rclpy {v}"
    return None, "ROS_DISTRO is not set and no ros-<distro>-rclpy wheel is installed"


def run_checks() -> list[Check]:
    """Inspect the running interpreter and return the report lines."""
    checks: list[Check] = []
    py_ok = sys.version_info[:2] == (3, 11)
    checks.append(Check("python", py_ok, f"{platform.python_version()} at {sys.executable}",
                        "the ROS 2 Jazzy pip wheels (cp311 only); a stock ROS 2 install may use its own Python",
                        required=False))
    for mod, dist, needed in (("numpy", "numpy", "everything"), ("scipy", "scipy", "basins, maps, fitting"),
                              ("rosbags", "rosbags", "reading and writing bags (simulate, fit, replay)"),
                              ("yaml", "PyYAML", "config and parameter files"),
                              ("matplotlib", "matplotlib", "figures (report, map --png)")):
        m, err = _module(mod)
        checks.append(Check(mod, m is not None, f"{_version(dist) or getattr(m, '__version__', '?')}" if m else
                            f"missing ({err}); pip install {dist}", needed, required=mod != "matplotlib"))
    distro, how = ros_distro()
    checks.append(Check("ros_distro", distro == "jazzy", f"{distro} ({how})" if distro else how,
                        "the live nodes (com_estimator, balance_monitor, perturbation_manager)", required=False))
    rclpy, err = _module("rclpy")
    if rclpy is not None:
        try:
            from rclpy.utilities import get_rmw_implementation_identifier
            rmw = get_rmw_implementation_identifier()
            checks.append(Check("rclpy", True, f"{_version('ros-rclpy') or '?'} at {os.path.dirname(rclpy.__file__ or '?')}",
                                "the live nodes", required=False))
            checks.append(Check("rmw", True, f"{rmw} (RMW_IMPLEMENTATION={os.environ.get('RMW_IMPLEMENTATION', 'unset')})",
                                "DDS transport of the live nodes", required=False))
        except Exception as exc:
            checks.append(Check("rclpy", False, f"imports but its RMW does not load: {exc}", "the live nodes", required=False))
    else:
        checks.append(Check("rclpy", False, f"missing ({err}); run `make setup` or source a ROS 2 Jazzy install",
                            "the live nodes", required=False))
    msgs, err = _module("sts_monitor_msgs.msg")
    if msgs is not None:
        names = sorted(n for n in dir(msgs) if n[:1].isupper())
        checks.append(Check("sts_monitor_msgs", True, f"{', '.join(names)} at {os.path.dirname(msgs.__file__ or '?')}",
                            "the live nodes", required=False))
    else:
        checks.append(Check("sts_monitor_msgs", False,
                            f"missing ({err}); build msg_defs (`make setup`, or colcon in a ROS workspace)",
                            "the live nodes", required=False))
    try:
        from sts_monitor.io.bags import find_msg_dir
        checks.append(Check("msg_definitions", True, str(find_msg_dir()), "bag types for rosbags (offline commands)"))
    except Exception as exc:
        checks.append(Check("msg_definitions", False, str(exc), "bag types for rosbags (offline commands)"))
    checks.append(Check("ros_environment", True,
                        f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', 'unset (0)')}, "
                        f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'unset (SUBNET)')}, "
                        f"ROS_LOG_DIR={os.environ.get('ROS_LOG_DIR', 'unset (~/.ros/log)')}",
                        "information only", required=False))
    return checks

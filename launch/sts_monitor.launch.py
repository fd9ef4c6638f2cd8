"""Launch the live balance monitor in a stock ROS 2 Jazzy install (``ros2 launch sts_monitor sts_monitor.launch.py``).

Which nodes start, with which parameter files and overrides, is decided by
:func:`sts_monitor.io.launch_plan.launch_plan` (plain code, tested without the launch packages);
this file only declares its arguments and turns the plan into ``launch_ros`` Nodes. Arguments
(``ros2 launch sts_monitor sts_monitor.launch.py --show-args`` lists them with their defaults):
``profile:=/path/S01.npz``, ``strategy:=natural|momentum_transfer|quasi_static`` (or N|MT|QS),
``controller:=``, ``namespace:=rig1`` (every node and topic under /rig1), ``use_com_estimator:=false``
(an external CoM source publishes sts/com), ``mocap_adapter:=true mocap_params:=lab.yaml`` (the
lab's marker stream in), ``dashboard:=``, ``dashboard_port:=``, ``scene_markers:=``,
``autostart:=false`` (balance_monitor is a lifecycle node; by default it configures and activates
itself, with false it waits for ``ros2 lifecycle set /balance_monitor configure`` then ``activate``).
In a pip venv (no ``launch`` package) start the same nodes as plain processes; docs/lab_setup.md
gives the commands.
"""

from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from sts_monitor.io.launch_plan import LAUNCH_ARGUMENTS, launch_plan


def _nodes(context):  # type: ignore[no-untyped-def]
    values = {name: LaunchConfiguration(name).perform(context) for name in LAUNCH_ARGUMENTS}
    share = Path(FindPackageShare("sts_monitor").perform(context))
    return [Node(package="sts_monitor", executable=n.executable, name=n.name, namespace=n.namespace or None,
                 output="screen", parameters=[*(str(f) for f in n.param_files), *([n.overrides] if n.overrides else [])])
            for n in launch_plan(values, share)]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text)
          for name, (default, text) in LAUNCH_ARGUMENTS.items()),
        OpaqueFunction(function=_nodes),
    ])

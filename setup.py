"""ament_python package sts_monitor (also an ordinary pip-installable Python package)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "sts_monitor"

# Every node gets a console script (venv) and, through setup.cfg, an entry under
# lib/sts_monitor for `ros2 run` / launch files in a stock ROS 2 install.
NODES = {
    "com_estimator": "sts_monitor.ros.com_estimator_node:main",
    "balance_monitor": "sts_monitor.ros.balance_monitor_node:main",
    "sts_bag_player": "sts_monitor.ros.bag_player:main",
    "sts_recorder": "sts_monitor.ros.recorder:main",
    "perturbation_manager": "sts_monitor.ros.perturbation_manager_node:main",
    "rig_driver_sim": "sts_monitor.ros.rig_driver_sim_node:main",
    "simulated_subject": "sts_monitor.ros.simulated_subject_node:main",
    "exo_consumer_example": "sts_monitor.ros.exo_consumer_example_node:main",
    "sts_dashboard": "sts_monitor.ros.dashboard_node:main",
    "sts_scene_markers": "sts_monitor.ros.scene_markers_node:main",
    "mocap_adapter": "sts_monitor.ros.mocap_adapter_node:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    # the dashboard page and its vendored assets (served offline by sts_dashboard)
    package_data={f"{PACKAGE}.dashboard": ["static/*", "static/vendor/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", "LICENSE", "CHANGELOG.rst"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
        # the demo subject profile and session: `sts-monitor demo` and `replay` run from an install
        # (found through sts_monitor.io.package_data, not relative to the source tree)
        (f"share/{PACKAGE}/config/demo_profile", sorted(glob("config/demo_profile/*"))),
        (f"share/{PACKAGE}/config/marker_maps", sorted(glob("config/marker_maps/*.yaml"))),
        (f"share/{PACKAGE}/bags/demo_session", sorted(glob("bags/demo_session/*"))),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.py"))),
        (f"share/{PACKAGE}/security", sorted(glob("security/*.xml"))),
    ],
    install_requires=["numpy", "scipy", "rosbags", "PyYAML", "matplotlib"],
    zip_safe=True,
    maintainer="sts_monitor developers",
    maintainer_email="sts-monitor@example.org",
    description="Real-time sit-to-stand balance monitoring: Stability Basins and Pai-Patton maps for ROS 2.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "sts-monitor = sts_monitor.cli:main",
            *(f"{name} = {target}" for name, target in NODES.items()),
        ],
    },
)

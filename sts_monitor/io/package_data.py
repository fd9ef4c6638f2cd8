"""Where sts_monitor finds its own data files: parameter files, the demo session and profile, launch files.

The package's data live in one folder laid out like the source tree (``config/``,
``config/demo_profile/``, ``bags/demo_session/``, ``launch/``): the checkout itself when run from
source (an editable install), else ``share/sts_monitor`` of the install prefix, which ``setup.py``
fills (``data_files``) as colcon and a plain ``pip install`` do. That folder is found, in order:

1. the source checkout this module belongs to (it has ``package.xml`` and ``config/``);
2. the ament index: the first prefix on ``AMENT_PREFIX_PATH`` that registers the package
   (``share/ament_index/resource_index/packages/sts_monitor``), as ``ros2 launch`` finds it;
3. the prefix this package is installed under (``PREFIX/lib/pythonX.Y/site-packages/sts_monitor``
   → ``PREFIX/share/sts_monitor``), which also covers ``pip install --prefix`` without a ROS set-up;
4. ``sys.prefix/share/sts_monitor`` (a venv).

No rclpy and no ament_index_python import: the offline commands run in a plain Python install.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from sts_monitor.errors import StsMonitorError

PACKAGE = "sts_monitor"
#: A file every data folder has; a candidate without it is not the package's data.
MARKER = Path("config") / "balance_monitor.yaml"


class PackageDataError(StsMonitorError):
    """The package's data folder (or a file in it) cannot be found; the message lists where it looked."""


def _checkout() -> Path:
    return Path(__file__).resolve().parents[2]


def _installed_prefix() -> Path | None:
    """PREFIX of a package installed at PREFIX/lib/pythonX.Y/site-packages/sts_monitor (None otherwise)."""
    pkg = Path(__file__).resolve().parents[1]
    site = pkg.parent
    if site.name not in ("site-packages", "dist-packages") or site.parent.parent.name != "lib":
        return None
    return site.parent.parent.parent


def candidate_dirs() -> list[Path]:
    """The folders that may hold the package's data, in search order (see the module docstring)."""
    out: list[Path] = []
    root = _checkout()
    if (root / "package.xml").is_file():
        out.append(root)
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file():
            out.append(Path(prefix) / "share" / PACKAGE)
    installed = _installed_prefix()
    if installed is not None:
        out.append(installed / "share" / PACKAGE)
    out.append(Path(sys.prefix) / "share" / PACKAGE)
    seen: list[Path] = []
    for d in out:
        if d not in seen:
            seen.append(d)
    return seen


def share_dir() -> Path:
    """The package's data folder (the first of :func:`candidate_dirs` holding ``config/balance_monitor.yaml``).

    Raises
    ------
    PackageDataError
        When none does; the message lists the folders searched.
    """
    for d in candidate_dirs():
        if (d / MARKER).is_file():
            return d
    raise PackageDataError(f"The {PACKAGE} data files ({MARKER}) were not found; searched: "
                           + ", ".join(str(d) for d in candidate_dirs())
                           + ". Install the package (pip install . or colcon build) or set AMENT_PREFIX_PATH.")


def data_path(*parts: str) -> Path:
    """A file or folder of the package's data, e.g. ``data_path("config", "com_estimator.yaml")``.

    Raises
    ------
    PackageDataError
        When the data folder or the named path is missing.
    """
    p = share_dir().joinpath(*parts)
    if not p.exists():
        raise PackageDataError(f"{p} is missing from the {PACKAGE} data folder {share_dir()}")
    return p


def config_dir() -> Path:
    """The folder of the nodes' parameter files (``config/``)."""
    return share_dir() / "config"


def demo_bag() -> Path:
    """The demo session bag (``bags/demo_session``)."""
    return data_path("bags", "demo_session")


def demo_profile() -> Path:
    """The shipped demo subject profile (the first ``.npz`` in ``config/demo_profile``)."""
    folder = data_path("config", "demo_profile")
    found = sorted(p for p in folder.glob("*.npz") if not p.name.endswith("_trials.npz"))
    if not found:
        raise PackageDataError(f"{folder} holds no subject profile (.npz)")
    return found[0]

"""The package as colcon/pip install it, not as the source tree runs it (issue 15, 5).

The wheel built from a copy of the tree is installed non-editably into a temporary prefix; from a
folder outside the checkout, with no AMENT_PREFIX_PATH, `sts-monitor --help`, `sts-monitor replay`
of the installed demo bag with no --params (the installed config/ found through the package) and
the balance_monitor entry point with the installed parameter file and demo profile must work.
Before, replay without --params and demo looked for config/ and bags/ beside the source tree.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
IGNORE = shutil.ignore_patterns(".venv", ".git", "build", "install", "log", "*.egg-info", "__pycache__", ".mypy_cache",
                                ".ruff_cache", ".pytest_cache", "test", "docs", "bench")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """(prefix, environment) of a non-editable install of this tree."""
    tmp = tmp_path_factory.mktemp("installed")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=IGNORE)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp / "dist"), str(src)],
                   check=True, capture_output=True, timeout=300)
    wheel = next((tmp / "dist").glob("sts_monitor-*.whl"))
    prefix = tmp / "prefix"
    subprocess.run([*pip, "install", "--no-deps", "--no-index", "--ignore-installed", "--prefix", str(prefix),
                    str(wheel)], check=True, capture_output=True, timeout=300)
    site = Path(sysconfig.get_path("purelib", vars={"base": str(prefix), "platbase": str(prefix)}))
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "PYTHONPATH")}
    env["PYTHONPATH"] = str(site)
    return prefix, env


def _run(cmd: list[str], env: dict[str, str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, env=env, cwd=str(cwd), capture_output=True, text=True, timeout=timeout)


def test_the_installed_copy_is_the_one_imported_and_finds_its_data(installed, tmp_path: Path) -> None:
    prefix, env = installed
    probe = ("import json, sts_monitor, sts_monitor.io.package_data as p; "
             "print(json.dumps([sts_monitor.__file__, str(p.share_dir()), str(p.demo_profile()), str(p.demo_bag())]))")
    out = _run([sys.executable, "-c", probe], env, tmp_path)
    assert out.returncode == 0, out.stderr
    module, share, profile, bag = map(Path, json.loads(out.stdout))
    assert prefix in module.parents and share == prefix / "share" / "sts_monitor"
    assert profile.is_file() and (bag / "metadata.yaml").is_file()
    for f in ("LICENSE", "CHANGELOG.rst", "package.xml", "launch/sts_monitor.launch.py", "config/mocap_adapter.yaml"):
        assert (share / f).is_file(), f


def test_installed_command_line_help_and_replay(installed, tmp_path: Path) -> None:
    prefix, env = installed
    cli = prefix / "bin" / "sts-monitor"
    out = _run([str(cli), "--help"], env, tmp_path)
    assert out.returncode == 0 and "import" in out.stdout and "replay" in out.stdout, out.stderr
    share = prefix / "share" / "sts_monitor"
    profile = next(p for p in (share / "config" / "demo_profile").glob("*.npz") if not p.name.endswith("_trials.npz"))
    out = _run([str(cli), "replay", str(share / "bags" / "demo_session"), "--profile", str(profile),
                "--out", str(tmp_path / "r.mcap"), "--until", "10", "--quiet"], env, tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["balance_states"] > 1000 and summary["com_source"] == "markers"
    assert (tmp_path / "r" / "metadata.yaml").is_file()


@pytest.mark.dds
def test_installed_node_entry_point_starts(installed, ros_env, tmp_path: Path) -> None:
    prefix, env = installed
    env = {**env, "ROS_DOMAIN_ID": ros_env["ROS_DOMAIN_ID"], "PYTHONUNBUFFERED": "1"}
    share = prefix / "share" / "sts_monitor"
    profile = next(p for p in (share / "config" / "demo_profile").glob("*.npz") if not p.name.endswith("_trials.npz"))
    log = tmp_path / "node.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([str(prefix / "bin" / "balance_monitor"), "--ros-args", "--params-file",
                                 str(share / "config" / "balance_monitor.yaml"), "-p", f"profile:={profile}"],
                                env=env, cwd=str(tmp_path), stdout=fh, stderr=subprocess.STDOUT)
    try:
        end = time.monotonic() + 120
        ready = "balance_monitor active: judging"  # the lifecycle node's line once configured and active
        while ready not in log.read_text() and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.2)
        assert proc.poll() is None and ready in log.read_text(), log.read_text()[-2000:]
        assert "balance_monitor configured: loaded" in log.read_text() and "profile" in log.read_text()
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=30)
    assert rc == 0, log.read_text()[-2000:]


@pytest.mark.dds
def test_installed_demo_runs_the_first_seconds(installed, ros_env, tmp_path: Path) -> None:
    """`sts-monitor demo --until 10` from the install: it finds the installed bag and profile, plays them
    through the installed nodes and replays them."""
    prefix, env = installed
    env = {**env, "ROS_DOMAIN_ID": ros_env["ROS_DOMAIN_ID"], "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    out = _run([str(prefix / "bin" / "sts-monitor"), "demo", "--until", "10"], env, tmp_path, timeout=400)
    share = prefix / "share" / "sts_monitor"
    assert f"demo: playing {share / 'bags' / 'demo_session'}" in out.stdout, (out.stdout[-2000:], out.stderr[-2000:])
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["parity"]["/sts/balance_state"]["replay"] > 1000
    # exit 1 means live != replay: dropped samples on a loaded machine (test/ros/test_dds_parity.py's matter)
    assert out.returncode == 0 or (out.returncode == 1 and not summary["parity"]["identical"]), out.stderr[-2000:]

"""Test-wide isolation: every run gets its own ROS domain, localhost-only discovery, a temp log dir.

The README's `make test` runs pytest inside a private network namespace when it is root; these
settings keep a plain `pytest` run from reaching the network or colliding with a parallel run.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

# The basin engine works on tiny matrices; multi-threaded BLAS only adds spin-wait overhead
# (30x slower on a busy 2-core machine). Effective when numpy is first imported after this.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SUPPORT = Path(__file__).resolve().parent / "support"
for _p in (str(ROOT), str(SUPPORT)):
    if _p not in sys.path:
        sys.path.insert(0, _p)

# Domain IDs ROS recommends for Linux are 0-101 and 215-232; pick one from the pid.
_IDS = list(range(1, 102)) + list(range(215, 233))
os.environ["ROS_DOMAIN_ID"] = os.environ.get("STS_TEST_DOMAIN_ID") or str(_IDS[os.getpid() % len(_IDS)])
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ.setdefault("MPLBACKEND", "Agg")
if "ROS_LOG_DIR" not in os.environ:
    import tempfile

    os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="sts_test_ros_log_")


def shared_dir() -> Path:
    """The ../shared folder beside the checkout (CI lays a copy there); may be absent."""
    return ROOT.parent / "shared"


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for a child process that joins this run's isolated ROS domain."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = os.environ["ROS_DOMAIN_ID"]
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


REFERENCE_DIR = ROOT / ".." / "shared" / "reference" / "sts_sb"


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    """The published STS_SB reference data beside the repository (skips when absent)."""
    if not (REFERENCE_DIR / "controllers.npz").is_file():
        pytest.skip(f"shared reference data not found at {REFERENCE_DIR.resolve()}")
    return REFERENCE_DIR


@pytest.fixture(scope="session")
def reference(reference_dir):
    from sts_monitor.core.basin.reference_data import StsSbReference

    return StsSbReference(reference_dir)


@pytest.fixture(scope="session")
def small_session(tmp_path_factory):
    """One subject, natural strategy: 5 nominal, 3 foot-shift, 12 cable pulls (steps and sits among them)."""
    from synth_session import default_trials, write_session

    d = tmp_path_factory.mktemp("session")
    trials = default_trials("S01", ("N",), n_nominal=5, n_pull=12, seed=3)
    return write_session(d / "s01", trials, subject="S01")


@pytest.fixture(scope="module")
def fitted(small_session, tmp_path_factory):
    """``small_session`` fitted with FF+FB and naive basins (no maps), once per test module
    (test/commands: fit/evaluate/report and the leave-one-out reference)."""
    from sts_monitor.cli import main

    out = tmp_path_factory.mktemp("fit")
    rc = main(["fit", str(small_session), "--out", str(out), "--basins", "fffb,naive", "--no-maps",
               "--workers", "1", "--quiet"])
    assert rc == 0
    return out


@pytest.fixture(scope="session")
def bad_session(tmp_path_factory):
    """Bad input: a bag without /sts/markers, a subject without nominal trials, a long occlusion,
    a trial labelled nominal that has a cable pull, one with an unknown strategy label."""
    from synth_session import SynthTrial, default_trials, write_session

    d = tmp_path_factory.mktemp("bad")
    good = default_trials("S02", ("N",), n_nominal=5, n_pull=3, seed=4)
    good[6].occlude = ("knee", 1.2, 1.6)  # 400 ms occlusion of the knee during the rise
    good[8].condition = "nominal"  # a pull trial mislabelled as nominal
    write_session(d / "s02", good, subject="S02")
    no_nominal = default_trials("S03", ("N",), n_nominal=0, n_pull=1, seed=5)
    write_session(d / "s03", no_nominal, subject="S03")
    nomarkers = default_trials("S04", ("N",), n_nominal=2, n_pull=0, seed=6)[:2]
    write_session(d / "s04", nomarkers, subject="S04", drop_topics=("/sts/markers",))
    weird = [SynthTrial("S05_XX_nominal_01", "XX", "nominal", "success", 1.2)]
    write_session(d / "s05", weird, subject="S05")
    return d


#: Test files outside test/ros and test/browser that start real nodes over DDS.
_DDS_FILES = {"test_node_restart.py"}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark every test that starts real nodes (test/ros, test/browser and ``_DDS_FILES``) ``dds``.

    ``tools/run_tests.sh`` runs the rest on two processes and then the ``dds`` tests one at a time:
    real-time DDS runs next to a CPU-bound test drop samples on a 2-core machine.
    """
    for item in items:
        path = Path(str(item.fspath))
        if path.parent.name in ("ros", "browser") and path.parent.parent == ROOT / "test" or path.name in _DDS_FILES:
            item.add_marker(pytest.mark.dds)

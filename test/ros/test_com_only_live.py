"""CoM-only input live (issue 15, 3): no com_estimator, an external CoM source's /sts/com (played from
a bag, SOURCE_DIRECT) straight into balance_monitor over DDS gives exactly what `replay` gives on the
same bag with --com-source com (and what --com-source auto picks for it)."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
pytest.importorskip("sts_monitor_msgs.msg", reason="sts_monitor_msgs is not built (run `make setup`)")

from com_only import write_com_only_bag  # noqa: E402
from live_trials import make_profile  # noqa: E402
from sts_monitor.apps.demo import run_live  # noqa: E402
from sts_monitor.io.node_params import load_params  # noqa: E402
from sts_monitor.io.profile import load_profile, save_profile  # noqa: E402
from sts_monitor.io.replay import parity, run_replay  # noqa: E402


@pytest.mark.dds
def test_live_com_only_equals_replay(ros_env, tmp_path) -> None:
    prof_path = save_profile(make_profile(), tmp_path / "p.npz")
    n = write_com_only_bag(tmp_path / "session", toe=True)
    live = tmp_path / "live"
    info = run_live(tmp_path / "session", prof_path, live, ros_env, rate=1.0, reliable=True, workdir=tmp_path / "work",
                    timeout=180, com_direct=True)
    assert "com_estimator_rc" not in info and info["balance_monitor_rc"] == 0, info
    assert info["played"]["/sts/com"] == n
    params, com_params = load_params()
    res = run_replay(tmp_path / "session", load_profile(prof_path), "N", params, com_params, com_source="auto")
    assert res.com_source == "com" and res.invalid_samples == 0
    par = parity(live, res)
    assert par["/sts/balance_state"]["replay"] == n and {e.kind for e in res.events} >= {0, 1}
    assert par["identical"], (par, info)

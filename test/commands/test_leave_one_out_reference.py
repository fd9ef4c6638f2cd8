"""The fast leave-one-out of `sts-monitor evaluate` against its slow reference path.

Its own file (not test_fit_evaluate_report.py) so that pytest-xdist, which hands out whole files,
can run this, the suite's longest CPU-bound test, beside the fit/evaluate/report tests instead of
after them on the same worker.
"""

from __future__ import annotations




def test_fast_leave_one_out_equals_the_one_lp_per_step_reference(fitted):
    # the whole leave-one-out (fits, folds, checks at every dilation) with the fast gauges and
    # with the reference path (the LP of eq. 2.16 at every checked step) predict the same
    from sts_monitor.io.trial_file import groups_from_fit_dir
    from sts_monitor.core.calibration.leave_one_out import evaluate_group

    groups, _ = groups_from_fit_dir(fitted, None)
    trials, mass = groups[0]
    got = {}
    for method in ("fast", "lp"):
        ge = evaluate_group(trials, mass, basin_types=("fffb", "naive"), max_order=8, gauge_method=method)
        got[method] = {(r.trial_id, r.basin, r.dilation): r.prediction for r in ge.results}
    assert got["fast"] and got["fast"] == got["lp"]
    assert {"success", "fail"} <= set(got["lp"].values())

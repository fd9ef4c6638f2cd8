"""The seat-height study's table (core/synth/seat_study.py), with the optimiser replaced by quick initial motions.

The optimisation itself (minutes) is exercised by the optimiser's own tests; here the study must ask
for one natural rise per seat, tabulate every seat in order and report the best pass of each.
"""

from __future__ import annotations

import pytest

from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import optimizer as so
from sts_monitor.core.synth import seat_study as study


def test_one_rise_per_seat_tabulated_in_seat_order(monkeypatch: pytest.MonkeyPatch) -> None:
    asked: list[tuple[float, str, int]] = []
    degrees: list[int] = []

    def quick(body, seat, strategy, max_degree=7, **kw):
        asked.append((seat, strategy, max_degree))
        history = [so.OptimizationStep((3, 3, 3), 200.0 + seat, 150.0, 1.0, 10),
                   so.OptimizationStep((5, 5, 5), 100.0 + seat, 90.0, 0.5, 12)]
        paths = mot.initial_paths(body, seat, duration=1.6)
        degrees.append(int(max(paths.degrees)))
        return so.OptimalMotion(body, strategy, paths, history, 3.5)

    monkeypatch.setattr(so, "optimize_sts_multistart", quick)
    progress: list[tuple[str, int, int]] = []
    res = study.run_seat_study(max_degree=5, progress=lambda *a: progress.append(a))
    assert asked == [(s, "N", 5) for s in study.SEAT_HEIGHTS]
    assert [p[1:] for p in progress] == [(0, 3), (1, 3), (2, 3), (3, 3)]
    assert [r["seat_m"] for r in res.rows] == list(study.SEAT_HEIGHTS)
    assert [r["cost"] for r in res.rows] == [round(100.0 + s, 1) for s in study.SEAT_HEIGHTS]  # the best pass
    assert [r["degree"] for r in res.rows] == degrees  # the highest degree of the motion found
    assert all(r["initial_duration_s"] == 3.5 for r in res.rows)
    assert all(0.5 < r["duration_s"] < 3.0 for r in res.rows)
    lines = res.markdown()
    table = lines[: lines.index("")]  # then the trends and Norman-Gerum & McPhee's figures
    assert len(table) == 2 + len(study.SEAT_HEIGHTS)
    assert lines[-1].startswith("- Norman-Gerum & McPhee:") and all(x.startswith("- ") for x in lines[len(table) + 1:])
    assert lines[0].startswith("| seat_m | duration_s |") and lines[0].endswith("peak moments ankle/knee/hip N m |")
    assert lines[2].startswith("| 0.42 |")

"""Sit-stand-sit cycles cut from one long recording by the hip height (issue 15, 2: several cycles per file)."""

from __future__ import annotations

import numpy as np
import pytest

from sts_monitor.core.segmentation.cycles import find_cycles


def _height(t: np.ndarray, rises: list[tuple[float, float]], seated: float = 0.5, standing: float = 0.95) -> np.ndarray:
    """Seated, with a step up to standing over each [up, down] interval (0.4 s ramps)."""
    h = np.full_like(t, seated)
    for up, down in rises:
        h += (standing - seated) * (np.clip((t - up) / 0.4, 0, 1) - np.clip((t - down) / 0.4, 0, 1))
    return h


@pytest.mark.parametrize("rate", [100.0, 480.0])
def test_two_rises_give_two_windows_cut_in_the_seated_rest(rate: float) -> None:
    t = np.arange(0.0, 14.0, 1.0 / rate)
    cyc = find_cycles(t, _height(t, [(2.0, 5.0), (8.0, 11.0)]))
    assert len(cyc) == 2
    a, b = cyc
    assert a.start_s == t[0] and b.end_s == t[-1]
    assert a.end_s == pytest.approx(b.start_s) and 5.4 < a.end_s < 8.0  # between sitting down and the next rise
    assert 2.0 < a.rise_s < 2.4 and 8.0 < b.rise_s < 8.4  # crossing 30 % of the way up
    assert a.peak_height == pytest.approx(0.95, abs=1e-6)


def test_a_short_dip_while_standing_does_not_split_a_rise_and_gaps_are_bridged() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    h = _height(t, [(2.0, 6.0)])
    h[(t > 4.0) & (t < 4.15)] = 0.55  # a stumble shorter than min_rest_s
    h[300:320] = np.nan  # the marker lost for 0.2 s
    assert len(find_cycles(t, h)) == 1


def test_no_rise_and_starting_standing() -> None:
    t = np.arange(0.0, 5.0, 0.01)
    assert find_cycles(t, np.full_like(t, 0.5) + 0.01 * np.sin(t)) == []  # less than min_rise_m: no rise
    standing_first = _height(t, [(-1.0, 2.0)])
    assert find_cycles(t, standing_first) == []  # no seated part before the first "rise"
    assert find_cycles(t[:2], standing_first[:2]) == []

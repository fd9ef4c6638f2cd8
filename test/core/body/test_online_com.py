"""The higher-order causal fit of the online CoM estimator (issue 18's low-lag option)."""

from __future__ import annotations

import numpy as np
import pytest

from sts_monitor.core.body.online_com import OnlineComError, OnlineComEstimator, savgol_endpoint_weights
from sts_monitor.io.node_params import COM_PARAMS, com_estimator, defaults

NS = 1_000_000_000


def test_quartic_fit_reproduces_a_quartic_at_the_stated_lag() -> None:
    dt = 1 / 480
    n, lag = 120, 14
    w = savgol_endpoint_weights(n, lag, dt, order=4)
    t = (np.arange(n) - (n - 1)) * dt
    y = 0.3 + 1.5 * t - 4.0 * t ** 2 + 7.0 * t ** 3 - 9.0 * t ** 4
    te = -lag * dt
    pos, vel, acc = w @ y
    assert pos == pytest.approx(0.3 + 1.5 * te - 4.0 * te ** 2 + 7.0 * te ** 3 - 9.0 * te ** 4, abs=1e-10)
    assert vel == pytest.approx(1.5 - 8.0 * te + 21.0 * te ** 2 - 36.0 * te ** 3, abs=1e-7)
    assert acc == pytest.approx(-8.0 + 42.0 * te - 108.0 * te ** 2, abs=1e-4)
    # the quadratic fit evaluated off-centre is biased by the cubic and quartic terms
    q = savgol_endpoint_weights(n, lag, dt, order=2) @ y
    assert abs(q[1] - (1.5 - 8.0 * te + 21.0 * te ** 2 - 36.0 * te ** 3)) > 1e-3


def test_order_and_window_are_validated() -> None:
    with pytest.raises(OnlineComError, match="order"):
        savgol_endpoint_weights(20, 2, 0.01, order=7)
    with pytest.raises(OnlineComError, match="exceed the order"):
        savgol_endpoint_weights(4, 1, 0.01, order=4)
    # a window shorter than order + 1 samples is widened to order + 1
    est = OnlineComEstimator(None, rate_hz=100.0, window_s=0.01, lag_s=0.0, order=4)
    assert est.window == 5


LOW_LAG = {"order": 4, "window_s": 0.25, "lag_s": 0.03}


def test_default_estimator_is_the_low_lag_one_and_the_quadratic_stays_an_option() -> None:
    # issue 18: the default became the low-lag estimator (order 4, 0.25 s, 30 ms back); it was the
    # centred quadratic (order 2, 0.24 s, 0.12 s back), which a lab still gets with those values
    est = com_estimator(defaults(COM_PARAMS))
    assert est.order == 4 and est.lag == pytest.approx(14 / 480) and est.window == round(0.25 * 480)
    est = com_estimator(dict(defaults(COM_PARAMS), order=2, window_s=0.24, lag_s=0.12))
    assert est.order == 2 and est.lag == pytest.approx(58 / 480) and est.window == round(0.24 * 480)


def test_low_lag_estimator_states_a_lag_of_30_ms_at_480_and_120_hz() -> None:
    p = defaults(COM_PARAMS)
    for rate, lag in ((480.0, 14 / 480), (120.0, 4 / 120)):
        est = com_estimator(dict(p, rate_hz=rate, **LOW_LAG))
        assert est.order == 4 and est.lag == pytest.approx(lag)
        # a ramp-and-parabola CoM comes out exact at stamp - lag once the window is full
        for i in range(int(0.3 * rate)):
            s = i / rate
            e = est.update_com(int(round(s * NS)), np.array([0.1 + 0.2 * s, 0.5 - 0.3 * s * s]))
        assert e.valid
        te = s - est.lag
        assert e.position == pytest.approx([0.1 + 0.2 * te, 0.5 - 0.3 * te * te], abs=1e-9)
        assert e.velocity == pytest.approx([0.2, -0.6 * te], abs=1e-7)

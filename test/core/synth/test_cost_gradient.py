"""The chain-rule gradient of the cost and constraints agrees with a forward difference in every parameter."""

import numpy as np
import pytest

from sts_monitor.core.synth import cost_gradient as cg
from sts_monitor.core.synth import motion_cost as mc
from sts_monitor.core.synth import optimizer as so
from sts_monitor.core.synth import three_link_model as tlm


def _case(strategy: str, elevations: int) -> tuple[tlm.ThreeLinkBody, mc.PathLayout, np.ndarray, mc.CostWeights]:
    body = tlm.make_body("F", 1.62, 58.0)
    paths = so._prepare(body, 0.44, 0.0, None, 2.0)
    for _ in range(elevations):
        paths = paths.elevated()
    layout = mc.PathLayout(paths.degrees, paths.postures, 0.44)
    rng = np.random.default_rng(3)
    return body, layout, layout.pack(paths) + rng.normal(scale=0.01, size=layout.size), mc.strategy_weights(strategy)


@pytest.mark.parametrize("strategy,elevations", [("N", 0), ("MT", 1), ("QS", 2)])
def test_chain_rule_gradient_matches_the_batched_forward_difference(strategy: str, elevations: int) -> None:
    body, layout, p, w = _case(strategy, elevations)
    n_grid = 41
    g = cg.cost_gradient(body, layout, p, w, n_grid)
    assert g is not None
    base, pert = cg.batched_forward_difference(body, layout, p, w, n_grid)
    np.testing.assert_allclose(g.terms.objective, base.objective, rtol=1e-12)
    np.testing.assert_allclose(g.terms.constraints, base.constraints, rtol=1e-9, atol=1e-12)
    d_obj = (pert.objective - base.objective[0]) / cg.H
    d_cons = ((pert.constraints - base.constraints[0]) / cg.H).T
    assert g.d_constraints.shape == d_cons.shape == (base.constraints.shape[1], p.size)
    np.testing.assert_allclose(g.d_objective, d_obj, rtol=0, atol=1e-3 * np.abs(d_obj).max())
    np.testing.assert_allclose(g.d_constraints, d_cons, rtol=0, atol=1e-3 * np.abs(d_cons).max())
    # the violation's gradient is the chain rule on the same constraint derivatives
    viol = 2.0 * d_cons.T @ np.minimum(base.constraints[0], 0.0)
    np.testing.assert_allclose(g.d_violation, viol, rtol=0, atol=1e-3 * (np.abs(viol).max() + 1e-12))


def test_chain_rule_refuses_a_non_finite_point() -> None:
    body, layout, p, w = _case("N", 0)
    p = p.copy()
    p[1] = np.nan  # a log-gap: every time of the hip-X path becomes NaN
    assert cg.cost_gradient(body, layout, p, w, 41) is None

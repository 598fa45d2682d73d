"""Mode labels by assignment and continuation (issue 20, point 1), against independent methods."""
import dataclasses

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from dispersion.sampling import nominal_parameters
from dispersion.sampling.plan import draw_chunk, sample_plan
from dispersion.scenario import read_scenario
from dispersion.stability import stability_analysis
from dispersion.stability.analysis import homotopy_roots
from dispersion.stability.assignment import batched_assignment
from dispersion.stability.roots import Roots, closed_loop_modes, damping_ratio
from dispersion.vehicle import open_loop
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def dispersed(n, seed=11, scenario="atlas_centaur_ascent.toml", condition="maxq"):
    sc = read_scenario(ROOT / "scenarios" / scenario)
    condition = condition or sc.condition().name
    camp = dataclasses.replace(sc.campaign, flythrough=False, conditions=(condition,), seed=seed)
    plan = sample_plan(sc, camp, n, n, 0)
    d = draw_chunk(plan, 0, sc.conditions)
    c = sc.condition(condition)
    return c, d.params[condition], nominal_parameters(c, plan.conditions[condition], plan.sweeps[0])


def test_batched_assignment_is_scipys_optimum():
    """Same total cost as scipy.optimize.linear_sum_assignment on 3,000 matrices of each size,
    a seventh of them with ties (integer costs); a permutation every time. Costs are summed in
    the same few terms, so the optimum agrees to rounding (1e-12)."""
    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 14, 20):
        cost = rng.random((3000, n, n))
        cost[::7] = np.round(cost[::7] * 3)
        col = batched_assignment(cost)
        assert np.all(np.sort(col, axis=1) == np.arange(n))
        ours = np.take_along_axis(cost, col[:, :, None], axis=2)[:, :, 0].sum(axis=1)
        best = np.array([c[linear_sum_assignment(c)].sum() for c in cost])
        np.testing.assert_allclose(ours, best, rtol=0, atol=1e-12)


def test_batched_assignment_refuses_bad_costs():
    with pytest.raises(ValueError, match="finite"):
        batched_assignment(np.array([[[np.nan, 1.0], [1.0, 0.0]]]))
    with pytest.raises(ValueError, match=r"\(N, n, n\)"):
        batched_assignment(np.zeros((2, 3, 4)))


def test_every_mode_gets_one_root_per_state_at_max_q():
    """The issue's case: max-q of the Atlas/Centaur ascent, 512 samples, seed 11. Before, the
    integrator had no root in 510 samples, the actuator none in 294, the rigid body 4 or 5 roots
    and slosh one none in 37, its damping p99.865 being 1.0 (a real root's)."""
    c, p, nominal = dispersed(512)
    res = stability_analysis(c.structure, p, nominal=nominal)
    layout = open_loop(c.structure, nominal).layout
    for k, (name, states) in enumerate(layout.blocks):
        assert np.all(np.sum(res.roots.labels == k, axis=1) == len(states)), name
    table = res.mode_table(drop_missing=False)
    for name in res.roots.names:
        assert np.mean(np.isfinite(table[f"{name}.frequency"])) >= 0.99, name
    # the integrator's root is a real one, -0.5580 rad/s on the nominal of the tuned vehicle (with
    # its load relief; the drift is the slower -0.0266); its dispersed median is the nominal's to
    # 2 % (measured 0.2 %). On the untuned vehicle of the issue it was -0.04956 and the old label 0.574.
    nominal_integrator = abs(stability_analysis(c.structure, nominal).roots.mode("integrator")[0])
    assert nominal_integrator == pytest.approx(0.55801, rel=1e-4)
    assert np.median(table["integrator.frequency"]) == pytest.approx(nominal_integrator, rel=0.02)
    # slosh one's tail is a slosh damping: 1 % structural plus what the loop adds, well below
    # the filter's 0.54 or a real root's 1.0
    assert np.percentile(table["slosh:one.damping"], 99.865) < 0.05
    assert np.all(np.abs(table["slosh:one.frequency"] - 4.45) < 0.5)     # never slosh two's 5.8
    assert not np.any(table["integrator.label_ambiguous"])


def reference_labels(c, p, nominal, steps):
    """Labels followed from the nominal over ``steps`` equal steps, each matched to the step
    before by scipy's linear_sum_assignment on distance (a loop over samples: the reference)."""
    loop = open_loop(c.structure, nominal)
    start = closed_loop_modes(loop.closed_loop(), loop.layout)[0]
    roots_at = homotopy_roots(c.structure, nominal, p)
    n = next(iter(p.values())).size
    rows = np.arange(n)
    values = np.repeat(start.values, n, axis=0)
    labels = np.repeat(start.labels, n, axis=0)
    margin = np.full(n, np.inf)
    for t in np.linspace(0, 1, steps + 1)[1:]:
        new = roots_at(t, rows)
        for i in range(n):
            d = np.abs(new[i][:, None] - values[i][None, :])
            r, col = linear_sum_assignment(d)
            moved = d[r, col]
            other = np.where(labels[i][None, :] != labels[i][col][:, None], d, np.inf).min(axis=1)
            margin[i] = min(margin[i], np.min(other / np.maximum(moved, 1e-300)))
            labels[i] = labels[i][col]
        values = new
    return values, labels, margin


CASES = [("atlas_centaur_ascent.toml", "maxq"), ("maxq_full.toml", None)]


@pytest.mark.parametrize("scenario, condition", CASES)
def test_labels_follow_the_nominal_roots(scenario, condition, n=1000, steps=32):
    """Every mode's reported root in 1,000 dispersed samples is the one a fine continuation
    (32 equal steps from the nominal, scipy's assignment at each) gives that mode. The project
    takes the assignment where it agrees with the nominal's nearest roots and bisects the
    homotopy only where needed, so this checks both shortcuts. Samples where the reference
    itself met a near tie (a root moved more than half its distance to another mode's root in
    one step) are left out, and there must be few of them."""
    c, p, nominal = dispersed(n, seed=3, scenario=scenario, condition=condition)
    res = stability_analysis(c.structure, p, nominal=nominal)
    values, labels, margin = reference_labels(c, p, nominal, steps)
    ref = Roots(values, labels, res.roots.names)
    clear = margin > 2.0
    assert clear.mean() > 0.98
    for name in res.roots.names:
        ours, theirs = res.roots.mode(name), ref.mode(name)
        # the same eigenvalue of the same matrix, from two eig calls: equal to rounding
        np.testing.assert_allclose(ours[clear], theirs[clear], rtol=1e-9, atol=1e-12, err_msg=name)


@pytest.mark.slow
@pytest.mark.parametrize("scenario, condition", CASES)
def test_labels_follow_the_nominal_roots_5000(scenario, condition):
    """The same on 5,000 more samples (seed 3's next draws are not these: a new plan of 5,000)."""
    test_labels_follow_the_nominal_roots(scenario, condition, 5_000, 32)


def test_a_mode_without_a_root_is_nan():
    """No root labelled 'b': frequency and damping NaN, never 1.0 or another mode's value."""
    roots = Roots(np.array([[-1.0 + 2j, -1.0 - 2j]]), np.array([[0, 0]]), ("a", "b"))
    assert np.isnan(roots.mode("b")[0])
    assert np.isnan(damping_ratio(roots.mode("b")))[0]
    assert roots.mode("a")[0] == -1.0 + 2j
    # a conjugate pair split between two modes gives each its root with Im >= 0
    split = Roots(np.array([[-1.0 + 2j, -1.0 - 2j]]), np.array([[0, 1]]), ("a", "b"))
    assert split.mode("b")[0] == split.mode("a")[0] == -1.0 + 2j

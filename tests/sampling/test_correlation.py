"""Correlated tolerances: Latin hypercubes keep their strata (Iman-Conover), and every design
gives the same draws bit for bit whatever the chunking, one- and two-sample chunks included."""
import numpy as np
import pytest
from scipy import stats

from dispersion.sampling.correlation import cholesky_correlate, iman_conover
from dispersion.sampling.design import design_uniforms
from dispersion.sampling.plan import draw_chunk, sample_plan
from dispersion.scenario import parse_scenario

from test_plan import BASE

MATRIX = [[1.0, 0.6, -0.3], [0.6, 1.0, 0.2], [-0.3, 0.2, 1.0]]
TOLERANCES = {"autopilot.K_A": {"distribution": "normal", "tolerance_percent": 15},
              "rigid_body.mu_alpha": {"distribution": "normal", "tolerance_percent": 10},
              "actuator.tau_c": {"distribution": "normal", "tolerance_percent": 30},
              "rigid_body.mu_c": {"distribution": "uniform", "tolerance_percent": 6}}
CORRELATED = list(TOLERANCES)[:3]


def correlated_draws(design, samples, chunk=None, seed=5):
    sc = parse_scenario({**BASE, "tolerances": TOLERANCES, "campaign": {"design": design, "seed": seed},
                         "correlation": [{"parameters": CORRELATED, "matrix": MATRIX}]})
    plan = sample_plan(sc, sc.campaign, samples, chunk or samples, 0)
    draws = [draw_chunk(plan, c, sc.conditions) for c in range(plan.chunks_per_sweep)]
    x = np.column_stack([np.concatenate([d.inputs[f"a.{p}"] for d in draws]) for p in TOLERANCES])
    var = {v.path: v for v in plan.conditions["a"]}
    # each variable's own uniform: its CDF at the draw (normal: Phi of the standardised value)
    u = np.column_stack([stats.norm.cdf((x[:, i] - var[p].nominal) / var[p].sigma) for i, p in enumerate(CORRELATED)])
    return x, u


def empty_strata(u):
    m = len(u)
    return [m - np.unique(np.floor(u[:, j] * m)).size for j in range(u.shape[1])]


def test_latin_hypercube_keeps_its_strata_under_correlation():
    """1,024 samples, three correlated normals: one draw in each of the 1,024 strata of every
    variable. A Cholesky product after the design (what plain Monte Carlo and Sobol do) leaves
    about 1/e of them empty (about 377 of 1,024), which this count would show."""
    x, u = correlated_draws("lhs", 1024)
    assert empty_strata(u) == [0, 0, 0]
    _, u_mc = correlated_draws("mc", 1024)
    assert min(empty_strata(u_mc)) > 300
    # the scenario's correlation is the normal scores' (Pearson for normal variates): Iman-Conover
    # reaches it to 0.002 here (at most 0.005 over 20 seeds), so 0.01 leaves room, while an
    # uncorrelated pairing misses it by 0.6. The Spearman rank correlation is not what it fixes: it
    # scatters about a Gaussian pair's (6/pi) asin(rho/2), by 0.010 on average and 0.023 at most
    # over 20 seeds, hence 0.04
    np.testing.assert_allclose(np.corrcoef(x[:, :3].T), MATRIX, atol=0.01)
    np.testing.assert_allclose(stats.spearmanr(x[:, :3]).statistic, 6 / np.pi * np.arcsin(np.array(MATRIX) / 2),
                               atol=0.04)
    # the uncorrelated variable keeps its own strata and law, and stays uncorrelated (sd 1/sqrt(1024) = 0.03)
    mu_c = (x[:, 3] - 3.901) / (0.06 * 3.901)
    assert empty_strata(((mu_c + 1) / 2)[:, None]) == [0]
    assert np.abs(np.corrcoef(x.T)[3, :3]).max() < 0.1


def test_the_last_partial_block_is_a_hypercube_of_its_own():
    """1,500 samples: a block of 1,024 and one of the 476 left, each stratified in every variable
    and each with the scenario's correlation (to 0.02 for 476 points)."""
    x, u = correlated_draws("lhs", 1500, chunk=333)
    assert empty_strata(u[:1024]) == [0, 0, 0] and empty_strata(u[1024:]) == [0, 0, 0]
    np.testing.assert_allclose(np.corrcoef(x[1024:, :3].T), MATRIX, atol=0.02)


def test_a_short_remainder_joins_the_block_before():
    """1,100 samples: 76 left over are too few for ranks (the induced correlation falls short by
    about 0.5 / n), so the last block is one hypercube of 1,100, stratified in every variable."""
    x, u = correlated_draws("lhs", 1100, chunk=300)
    assert empty_strata(u) == [0, 0, 0]
    np.testing.assert_allclose(np.corrcoef(x[:, :3].T), MATRIX, atol=0.01)


@pytest.mark.parametrize("samples", [100, 2])
def test_a_small_hypercube_keeps_the_correlation(samples):
    """Below 256 samples ranks would lose the correlation (pooled over blocks of 8, 0.75 for
    0.8): such a design correlates the normal scores as Monte Carlo does. 100 samples: within
    4 sd of a correlation estimate, 4 (1 - rho^2) / sqrt(n)."""
    x, _ = correlated_draws("lhs", samples)
    assert np.isfinite(x).all()
    if samples > 2:
        bound = 4 * (1 - np.array(MATRIX) ** 2) / np.sqrt(samples)
        np.testing.assert_array_less(np.abs(np.corrcoef(x[:, :3].T) - MATRIX), bound + 1e-12)


def test_exhaustive_latin_hypercube_vehicles_keep_the_correlation():
    """An exhaustive wind draw with a few vehicles per profile draws each profile's vehicles as a
    design of their own: too small for ranks, so correlated as Monte Carlo. 400 profiles x 5."""
    import dataclasses
    sc = parse_scenario({**BASE, "tolerances": TOLERANCES, "campaign": {"design": "lhs", "flythrough": False},
                         "correlation": [{"parameters": CORRELATED, "matrix": MATRIX}]})
    plan = dataclasses.replace(sample_plan(sc, sc.campaign, 2000, 2000, 0), profiles=400, profile_draw="exhaustive",
                               per_profile=5, profile_keys=tuple(range(1000, 1400)))
    d = draw_chunk(plan, 0, sc.conditions)
    x = np.column_stack([d.inputs[f"a.{p}"] for p in CORRELATED])
    bound = 4 * (1 - np.array(MATRIX) ** 2) / np.sqrt(2000)
    np.testing.assert_array_less(np.abs(np.corrcoef(x.T) - MATRIX), bound + 1e-12)


def test_iman_conover_permutes_each_column_and_keeps_the_first():
    u = design_uniforms("lhs", 3, (1,), 0, 300, 3, 300)
    v = iman_conover(u, MATRIX)
    assert np.array_equal(v[:, 0], u[:, 0])
    assert all(np.array_equal(np.sort(v[:, j]), np.sort(u[:, j])) for j in range(3))
    assert np.array_equal(iman_conover(u[:3], MATRIX), u[:3])          # too few points: left as they are


@pytest.mark.parametrize("design", ["mc", "lhs", "sobol"])
def test_correlated_draws_do_not_depend_on_the_chunking(design):
    """The issue's case, N = 985 with Sobol and seed 11: chunks of 984 leave a one-sample chunk,
    whose one-row matrix product took another BLAS path (1 ulp). Chunks of 983 leave two."""
    whole, _ = correlated_draws(design, 985, seed=11)
    for chunk in (984, 983, 1, 2, 512):
        parts, _ = correlated_draws(design, 985, chunk=chunk, seed=11)
        assert np.array_equal(whole, parts), chunk


def test_the_correlating_product_does_not_depend_on_the_rows():
    z = np.random.default_rng(4).standard_normal((985, 3))
    whole = cholesky_correlate(z, MATRIX)
    assert all(np.array_equal(whole[i:i + 1], cholesky_correlate(z[i:i + 1], MATRIX)) for i in range(0, 985, 97))
    np.testing.assert_allclose(whole, z @ np.linalg.cholesky(MATRIX).T, rtol=0, atol=1e-14)

"""Tolerances as variates: sigmas of section 4.2.3.4, Figure 16 products, eq 99, truncation."""
import numpy as np
import pytest
from scipy import stats

from dispersion.sampling import covariance, draw, variates, variates_to_parameters
from dispersion.scenario import parse_scenario

BASE = {"scenario": {"name": "t", "units": "SI"},
        "condition": [{"name": "c",
                       "rigid_body": {"mu_alpha": 3.407, "mu_c": 3.901, "infinite_velocity": True},
                       "actuator": {"model": "first_order", "tau_c": 0.054},
                       "autopilot": {"K_A": 1.75, "K_R": 0.31, "K_I": 0.185}}]}


def scenario(tolerances, correlation=()):
    return parse_scenario({**BASE, "tolerances": tolerances, "correlation": list(correlation)})


def test_sigma_rules():
    sc = scenario({
        "autopilot.K_A": {"distribution": "normal", "tolerance_percent": 15},
        "actuator.tau_c": {"distribution": "uniform", "tolerance": 0.03},
        "rigid_body.mu_c": {"distribution": "truncated_normal", "tolerance_percent": 6, "truncate_at": 2.0},
    })
    v = {x.path: x for x in variates(sc.tolerances, sc.condition(), sc.units)}
    assert v["autopilot.K_A"].sigma == pytest.approx(1.75 * 0.15 / 3)           # tolerance = 3 sigma
    assert v["actuator.tau_c"].sigma == pytest.approx(0.03 / np.sqrt(3))        # step 1 of section 4.2.3.4
    s0 = 3.901 * 0.06 / 3
    assert v["rigid_body.mu_c"].sigma == pytest.approx(s0 * stats.truncnorm.std(-2, 2))


def test_figure16_end_to_end_gains_and_eq99():
    sc = scenario({
        "autopilot.K_A": {"distribution": "normal", "tolerance_percent": 15},
        "autopilot.K_R": {"distribution": "normal", "tolerance_percent": 12, "end_to_end_with": "autopilot.K_A"},
        "autopilot.K_I": {"distribution": "normal", "end_to_end_tolerance_percent": 25,
                          "end_to_end_with": "autopilot.K_A"},
    })
    c = sc.condition()
    var = variates(sc.tolerances, c, sc.units)
    by = {x.name: x for x in var}
    # Table 3 / Table 4: K_R' = 0.543 +-12 % (sigma 0.0217), K_I +-20 % by eq 99 (sigma 0.01234)
    assert by["autopilot.K_A*autopilot.K_R"].nominal == pytest.approx(0.5425)
    assert by["autopilot.K_A*autopilot.K_R"].sigma == pytest.approx(0.0217, rel=1e-3)
    assert by["autopilot.K_I"].half_width == pytest.approx(0.185 * 0.20)
    n = 200_000
    u = np.random.default_rng(11).random((n, len(var)))
    p = variates_to_parameters(c, var, draw(var, u))
    ka, kr, ki = p["autopilot.K_A"], p["autopilot.K_R"], p["autopilot.K_I"]
    # the product is the independent variate: uncorrelated with K_A (|r| < 4/sqrt(n)), its sd 4 %
    assert abs(np.corrcoef(ka, ka * kr)[0, 1]) < 4 / np.sqrt(n)
    assert np.std(ka * kr) / 0.5425 == pytest.approx(0.04, rel=0.01)
    assert np.corrcoef(ka, kr)[0, 1] < -0.5                            # K_R itself follows K_A down
    # eq 99: the product K_A K_I then has about 25 % / 3 relative sd
    assert np.std(ka * ki) / np.mean(ka * ki) == pytest.approx(np.hypot(0.05, 0.2 / 3), rel=0.02)


def test_truncated_normal_never_clamps():
    sc = scenario({"actuator.tau_c": {"distribution": "truncated_normal", "tolerance_percent": 60, "truncate_at": 1.5}})
    var = variates(sc.tolerances, sc.condition(), sc.units)
    x = draw(var, np.random.default_rng(2).random((100_000, 1)))[:, 0]
    s0 = 0.054 * 0.6 / 3
    assert np.all(np.abs(x - 0.054) <= 1.5 * s0 + 1e-15)
    # no pile-up at the bounds (clamping would put ~13 % of draws there)
    assert np.mean(np.abs(x - 0.054) > 1.49 * s0) < 0.005
    assert np.std(x) == pytest.approx(s0 * stats.truncnorm.std(-1.5, 1.5), rel=0.01)


def test_correlated_normals():
    sc = scenario({
        "rigid_body.mu_c": {"distribution": "normal", "tolerance_percent": 6},
        "rigid_body.mu_alpha": {"distribution": "normal", "tolerance_percent": 10},
    }, [{"parameters": ["rigid_body.mu_c", "rigid_body.mu_alpha"], "matrix": [[1, 0.6], [0.6, 1]]}])
    var = variates(sc.tolerances, sc.condition(), sc.units)
    cov = covariance(var, sc.correlations)
    assert cov[0, 1] == pytest.approx(0.6 * var[0].sigma * var[1].sigma)
    x = draw(var, np.random.default_rng(5).random((100_000, 2)), sc.correlations)
    assert np.corrcoef(x.T)[0, 1] == pytest.approx(0.6, abs=0.01)
    np.testing.assert_allclose(np.std(x, axis=0), [v.sigma for v in var], rtol=0.01)


def test_sweeps_are_not_sampled():
    sc = scenario({"actuator.tau_c": {"distribution": "sweep", "range": [0.04, 0.07], "count": 4}})
    assert variates(sc.tolerances, sc.condition(), sc.units) == []
    assert sc.tolerance("actuator.tau_c").values == pytest.approx((0.04, 0.05, 0.06, 0.07))

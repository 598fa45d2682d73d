"""Table 4's zone of exclusion (eqs 87-97), analytic against Monte Carlo from 100,000 samples."""
import dataclasses

import numpy as np
import pytest

from dispersion.campaign.levels import monte_carlo_zone
from dispersion.sampling import variates
from dispersion.sampling.plan import draw_chunk, sample_plan
from dispersion.stability import statistical_zone


def test_table4_zone_analytic_against_monte_carlo(maxq):
    """Eq 89 linearises ln GH(s_bar); the Monte Carlo cloud of the exact ln GH(s_bar) over the
    Table 3 tolerances gives the same zone to within the linearisation error.

    Measured with seed 4: sigma of the gain 0.4472 dB analytic against 0.4481 Monte Carlo, of
    the phase 2.589 deg against 2.595, correlation -0.6257 against -0.6258, semi-axes 8.96 and
    1.193 against 8.98 and 1.195, 99.70 % of the samples inside the analytic 99.73 % ellipse, and
    a Monte Carlo mean offset of -0.006 dB, +0.064 deg: the second-order terms eq 89 drops. The
    sampling error of a standard deviation from 100,000 samples is 0.22 % (1/sqrt(2N)); ln GH is
    nearly linear over these bands (ln K_A at 5 % sigma; the lag ln(1 + tau_c s_bar) with
    |tau_c s_bar| = 0.08), so the tolerances below (2 % on the sigmas, 0.03 on the correlation,
    0.3 % of coverage) hold the linearisation's second-order terms with room, while a 20 % error
    in the largest sensitivity (K_A's g) moves the analytic gain sigma by 13 % and fails.
    """
    c = maxq.condition("maxq")
    var = variates(maxq.tolerances, c, maxq.units)
    zone = statistical_zone(c, var, "rigid_body")
    plan = dataclasses.replace(sample_plan(maxq, maxq.campaign, 100_000, 100_000, 0), seed=4)
    values = np.stack([draw_chunk(plan, 0, maxq.conditions).inputs[f"maxq.{v.name}"] for v in var], axis=1)
    z = monte_carlo_zone(c, var, values, zone)
    assert z["n"] == 100_000
    assert z["mc_sigma_db"] == pytest.approx(z["analytic_sigma_db"], rel=0.02)
    assert z["mc_sigma_deg"] == pytest.approx(z["analytic_sigma_deg"], rel=0.02)
    assert z["mc_correlation"] == pytest.approx(z["analytic_correlation"], abs=0.03)
    assert z["analytic_coverage"] == pytest.approx(0.9973, abs=0.003)

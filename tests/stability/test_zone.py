"""Zones of exclusion: eq 79 ellipse, eq 80 approximation, the complex gain margin test (section 4.2.3.3.3)."""
import numpy as np
import pytest

from dispersion.sampling import variates
from dispersion.stability import Ellipse, complex_gain_margin, stability_analysis, statistical_zone
from dispersion.stability.zone import ELLIPSE_99_73, eq80_distance, margin_coordinates
from dispersion.vehicle import batch_parameters


def test_ellipse_constant():
    # eq 96: 3.44 = sqrt(-2 ln 0.0027) = sqrt(chi2.ppf(0.9973, 2))
    assert ELLIPSE_99_73 == pytest.approx(np.sqrt(-2 * np.log(0.0027)), rel=1e-12)
    assert ELLIPSE_99_73 == pytest.approx(3.44, abs=0.005)


def test_eq79_and_eq80_boundaries():
    """Both zones pass through -1/2 and -2 (+-6 dB at zero phase) and -e^{+-j30deg} (+-30 deg at unit gain).

    Eq 79 is exact in dB (a factor 10^(6/20) = 1.995); eq 80 rounds it to 2.
    """
    e = Ellipse.from_margins(6.0, 30.0)
    g = 10 ** (6 / 20)
    for gh in (-1 / g + 0j, -g + 0j, -np.exp(1j * np.radians(30)), -np.exp(-1j * np.radians(30))):
        assert e.distance(*margin_coordinates(np.array([gh])))[0] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(eq80_distance(np.array([-0.5, -2.0])), 1.0, atol=1e-12)
    # eq 80's semi-axis 0.5815 makes the +-30 deg points lie on it to 0.1 %
    np.testing.assert_allclose(eq80_distance(-np.exp(1j * np.radians([30, -30]))), 1.0, atol=2e-3)
    assert e.max_gain_db == pytest.approx(6.0) and e.max_phase_deg == pytest.approx(30.0)


def test_complex_gain_margin_of_the_maxq_vehicle(maxq):
    """The page: the vehicle has substantial margin against its own statistical zone (eq 103), while
    its 22.5 deg phase margin falls short of a +-30 deg specification (eq 79)."""
    c = maxq.condition("maxq")
    zone = statistical_zone(c, variates(maxq.tolerances, c, maxq.units), "rigid_body").ellipse
    p = batch_parameters(c, 1)
    spec = stability_analysis(c.structure, p).complex_gain_margin[0]
    stat = stability_analysis(c.structure, p, zone=zone)
    assert spec < 1.0
    assert stat.complex_gain_margin[0] > 2.0
    r = stability_analysis(c.structure, p, zone="eq80", keep_response=True)
    rho, w = complex_gain_margin(r.omega, r.response, "eq80")
    # the kept grid's minimum is an upper bound of the refined closest approach, and close to it
    assert r.complex_gain_margin[0] <= rho[0] <= 1.001 * r.complex_gain_margin[0] and rho[0] < 1.0

"""U.S. Standard Atmosphere 1976 against its printed table (geometric altitudes)."""
import numpy as np
import pytest

from dispersion.loads.atmosphere import dynamic_pressure, standard_atmosphere

# U.S. Standard Atmosphere 1976, Table I (geometric altitude): T [K], p [Pa], rho [kg/m^3]
TABLE = [
    (0.0, 288.150, 1.01325e5, 1.2250),
    (10000.0, 223.252, 2.6500e4, 4.1351e-1),
    (20000.0, 216.650, 5.5293e3, 8.8910e-2),
    (30000.0, 226.509, 1.1970e3, 1.8410e-2),
    (50000.0, 270.650, 7.9779e1, 1.0269e-3),
    (80000.0, 198.639, 1.0524e0, 1.8458e-5),
]


@pytest.mark.parametrize("z, t, p, rho", TABLE)
def test_table_values(z, t, p, rho):
    """The table prints 5 significant figures: 1e-4 relative."""
    tt, pp, rr, _ = standard_atmosphere(z)
    assert tt == pytest.approx(t, rel=1e-5)
    assert pp == pytest.approx(p, rel=1e-4)
    assert rr == pytest.approx(rho, rel=1e-4)


def test_vectorised_continuous_and_dynamic_pressure():
    z = np.linspace(0, 86000, 8601)
    t, p, rho, a = standard_atmosphere(z)
    assert np.all(np.diff(p) < 0) and np.max(np.abs(np.diff(t))) < 0.1     # continuous across layer bases
    # with the table's density at 10 km (0.41351 kg/m^3): q = 0.5 x 0.41351 x 300^2 = 18,608 Pa
    assert dynamic_pressure(10000.0, 300.0) == pytest.approx(0.5 * 0.41351 * 300.0**2, rel=1e-4)
    with pytest.raises(ValueError):
        standard_atmosphere(90000.0)

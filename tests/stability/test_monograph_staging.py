"""Propellant slosh before staging against the monograph (Table 7, eqs 157-163)."""
import tomllib

import numpy as np
import numpy.polynomial.polynomial as P
import pytest

from dispersion.scenario import parse_scenario
from dispersion.stability import stability_analysis
from dispersion.vehicle import batch_parameters, vehicle_transfer

# Table 7, with l_2 = -20.937 (see the scenario file) and I_0 = 1,875,000 (printed 1,857,000)
M0, I0, L_C, MU_C, T_C = 1998.0, 1875000.0, 47.61, 9.539, 375300.0
PEND = [  # omega, M, L, l
    (6.6297, 190.92, 3.986, -39.985),
    (7.4325, 331.5, 3.155, -20.937),
    (11.814, 98.16, 1.249, 19.416),
]
R2 = I0 / M0


def eq158_polynomials(l_c):
    """Numerator and denominator of psi/xi in z = s^2 from eq 158 with mu_beta = 0 (eq 161)."""
    a = [w * w for w, *_ in PEND]
    prod = lambda skip: P.polyfromroots([-a[k] for k in range(len(a)) if k not in skip])
    den = prod(())
    num = prod(())
    for i, (w, m, L, l) in enumerate(PEND):
        den = P.polyadd(den, m / M0 * (1 + l * (l - L) / R2) * w * w * prod((i,)))
        num = P.polyadd(num, m / M0 * (1 + l / l_c) * w * w * prod((i,)))
        for j, (wj, mj, Lj, lj) in enumerate(PEND):
            if j != i:
                cross = m / M0 * l / R2 * w * w * mj / M0 * (l - L - lj + Lj) * wj * wj
                den = P.polyadd(den, cross * prod((i, j)))
    return num, den


def three_pendulums(staging):
    doc = tomllib.loads(open(staging.path).read())
    doc["condition"][0]["slosh"] = doc["condition"][0]["slosh"][:3]
    doc["condition"] = doc["condition"][:2]
    doc["tolerances"] = {}
    return parse_scenario(doc).condition("staging_eq161")


def test_eq162_coefficients():
    """Eq 162's printed coefficients from Table 7 (each rounded to 3-4 figures on the page)."""
    a = [w * w for w, *_ in PEND]
    lhs = [m / M0 * (1 + l * (l - L) / 938.5) * w * w for w, m, L, l in PEND]
    rhs = [m / M0 * (1 + l / L_C) * w * w for w, m, L, l in PEND]
    np.testing.assert_allclose(a, [43.95, 55.25, 139.8], rtol=2e-3)   # 11.814^2 = 139.57
    np.testing.assert_allclose(lhs, [12.065, 14.1, 9.46], rtol=4e-3)
    np.testing.assert_allclose(rhs, [0.6745, 5.15, 9.67], rtol=4e-3)   # 5.15 needs l_2 < 0
    cross = {}
    for i, j in ((0, 1), (0, 2), (1, 2)):
        (wi, mi, Li, li), (wj, mj, Lj, lj) = PEND[i], PEND[j]
        cross[i, j] = mi * mj / M0**2 * wi**2 * wj**2 * (li - lj) * (li - Li - lj + Lj) / 938.5
    np.testing.assert_allclose([cross[0, 1], cross[0, 2], cross[1, 2]], [15.54, 113.69, 114.7], rtol=5e-3)


def test_eq163_transfer_function(staging):
    """The assembled vehicle reproduces eq 158 exactly and eq 163's printed factors to the page's accuracy.

    Eq 163 was factored by hand with the root-locus technique of Figures 22-23; its squared frequencies
    agree with the exact factorisation of eq 161 to about 1 %.
    """
    c = three_pendulums(staging)
    tf = vehicle_transfer(c.structure, batch_parameters(c, 1))
    poles2 = np.sort(-(tf.poles[0] ** 2).real)
    zeros2 = np.sort(-(tf.zeros[0] ** 2).real)
    poles2 = np.unique(np.round(poles2, 9))
    zeros2 = np.unique(np.round(zeros2, 9))
    # the model's moment uses mu_xi and I, the forces T_c/M; eq 158's l_c stands for mu_xi I / T_c
    num, den = eq158_polynomials(MU_C * I0 / T_C)
    np.testing.assert_allclose(zeros2, np.sort(-P.polyroots(num).real), rtol=1e-8)
    np.testing.assert_allclose(poles2[1:], np.sort(-P.polyroots(den).real), rtol=1e-8)
    assert poles2[0] == pytest.approx(0, abs=1e-9)                  # the double pole at the origin
    assert tf.gain[0] == pytest.approx(MU_C)
    # eq 163: 9.539 (s^2 + 44.08)(s^2 + 60.51)(s^2 + 149.9) / [s^2 (s^2 + 48.50)(s^2 + 76.89)(s^2 + 149.2)]
    np.testing.assert_allclose(zeros2, [44.08, 60.51, 149.9], rtol=1.5e-2)
    np.testing.assert_allclose(poles2[1:], [48.50, 76.89, 149.2], rtol=1.5e-2)
    # "the highest-frequency dipole has an unstable configuration (zero above the pole)"
    assert zeros2[-1] > poles2[-1]
    assert np.sqrt(zeros2[-1]) - np.sqrt(poles2[-1]) < 0.15


def test_fourth_pendulum_is_a_negligible_dipole(staging):
    c = staging.condition("staging_eq161")
    tf = vehicle_transfer(c.structure, batch_parameters(c, 1))
    near = lambda r: r[np.argmin(np.abs(np.abs(r) - 9.735))]
    pole, zero = near(tf.poles[0]), near(tf.zeros[0])
    assert abs(abs(pole) - abs(zero)) < 0.01                          # M_4/M_0 = 0.003
    assert abs(pole) == pytest.approx(9.735, abs=0.05)


def test_staging_nyquist_consistent(staging):
    for name in staging.conditions:
        c = staging.condition(name)
        r = stability_analysis(c.structure, batch_parameters(c, 1))
        assert r.nyquist_consistent[0]
        labels = {r.roots.names[k] for k in r.roots.labels[0]}
        assert {"slosh:two", "slosh:three"} <= labels

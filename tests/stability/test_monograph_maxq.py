"""The rigid vehicle at max-q against the monograph (Tables 1-4, eqs 2, 5, 27-28, 98-103, 120-124).

Tolerances: the monograph prints 3-4 significant figures, so values it
computed are compared to 0.5 % unless stated; values it read off graphs
(Figure 15 margins) get the reading accuracy of such a plot. Closed forms
re-derived here from the equations are compared to 1e-9 relative.
"""
import control
import numpy as np
import pytest

from dispersion.sampling import variates
from dispersion.stability import stability_analysis, statistical_zone
from dispersion.stability.locus import d_decomposition, root_locus
from dispersion.stability.zone import zone_from_sensitivities
from dispersion.vehicle import batch_parameters, open_loop, vehicle_transfer

# Tables 1 and 2
MU_A, MU_C, TAU, K_A, K_R, K_I = 3.407, 3.901, 0.054, 1.75, 0.310, 0.185
F_A, L_A, L_C, M, T_C, V, A_X = 298000.0, 36.3, 34.1, 5720.0, 362000.0, 1709.0, 69.3
# F/M (1 + l_a/l_c) of eqs 2, 106, 111 assumes mu_a/mu_xi = F l_a/(T_c l_c). Table 1 meets that to
# 0.3 % only (I = T_c l_c/mu_xi = 3.164e6, I = F l_a/mu_a = 3.175e6); the model keeps mu_a, mu_xi for
# the moments and F/M, T_c/M for the forces, so the exact form of the term is F/M + (mu_a/mu_xi) T_c/M.
F_TERM = F_A / M + MU_A / MU_C * T_C / M


def char_poly(condition, overrides=None):
    p = batch_parameters(condition, 1, overrides)
    return np.real(np.poly(np.linalg.eigvals(open_loop(condition.structure, p).closed_loop()[0])))


def test_eq5_characteristic_equation_and_eq27(maxq):
    coeffs = char_poly(maxq.condition("maxq"))
    # eq 5 denominator, divided by tau_c
    k = K_A * MU_C
    eq5 = np.array([TAU, 1, k * K_R - MU_A * TAU, k * (1 + K_R * K_I) - MU_A, k * K_I]) / TAU
    np.testing.assert_allclose(coeffs, eq5, rtol=1e-9)
    # eq 27 as printed: s^4 + 18.52 s^3 + 35.80 s^2 + 70.7 s + 23.4
    np.testing.assert_allclose(coeffs, [1, 18.52, 35.80, 70.7, 23.4], rtol=5e-3)


def test_eq28_factors(maxq):
    r = stability_analysis(maxq.condition("maxq").structure, batch_parameters(maxq.condition("maxq"), 1))
    roots = r.roots.values[0]
    rigid = r.roots.mode("rigid_body")[0]
    # eq 28: (s + 0.394)(s + 16.616)(s^2 + 1.510 s + 3.575)
    assert 2 * -rigid.real == pytest.approx(1.510, rel=5e-3)
    assert abs(rigid) ** 2 == pytest.approx(3.575, rel=5e-3)
    real = np.sort(roots[np.abs(roots.imag) < 1e-9].real)
    np.testing.assert_allclose(real, [-16.616, -0.394], rtol=2e-3)
    # omega_RB = 1.89 rad/s, zeta = 0.40 (section 4.2.1.3.3)
    assert abs(rigid) == pytest.approx(1.89, abs=0.005)
    assert -rigid.real / abs(rigid) == pytest.approx(0.40, abs=0.005)
    names = {r.roots.names[k] for k in r.roots.labels[0]}
    assert names == {"rigid_body", "actuator", "integrator"}


def test_eq4_and_eq2_vehicle_transfer(maxq):
    tf = vehicle_transfer(maxq.condition("maxq").structure, batch_parameters(maxq.condition("maxq"), 1))
    np.testing.assert_allclose(np.sort(tf.poles[0].real), [-np.sqrt(MU_A), np.sqrt(MU_A)], rtol=1e-9)
    assert tf.zeros[0].size == 0 and tf.gain[0] == pytest.approx(MU_C)
    # eq 2, the drift terms kept: mu_xi [s + F/(MV)(1 + l_a/l_c)] / [s^3 + F/(MV) s^2 - mu_a s + mu_a A_x/V]
    c = maxq.condition("maxq_drift")
    tf = vehicle_transfer(c.structure, batch_parameters(c, 1))
    a = F_A / (M * V)
    np.testing.assert_allclose(np.sort(tf.poles[0].real), np.sort(np.roots([1, a, -MU_A, MU_A * A_X / V]).real), rtol=1e-8)
    np.testing.assert_allclose(tf.zeros[0].real, [-F_TERM / V], rtol=1e-8)
    assert tf.zeros[0].real[0] == pytest.approx(-a * (1 + L_A / L_C), rel=3e-3)
    assert tf.gain[0] == pytest.approx(MU_C)


def test_section_4235_margins_and_nyquist(maxq):
    c = maxq.condition("maxq")
    r = stability_analysis(c.structure, batch_parameters(c, 1))
    m = r.margins
    # against python-control on eq 98 built independently
    s = control.tf("s")
    gh = K_A * MU_C * (s + K_I) * (K_R * s + 1) / (s * (s**2 - MU_A) * (TAU * s + 1))
    gm, pm, _, w_pc, w_gc, _ = control.stability_margins(gh)
    assert m.phase_margin_deg[0] == pytest.approx(pm, rel=1e-7)
    assert m.phase_margin_omega[0] == pytest.approx(w_gc, rel=1e-7)
    assert m.gain_margin_low_db[0] == pytest.approx(-20 * np.log10(gm), rel=1e-7)
    assert m.gain_margin_low_omega[0] == pytest.approx(w_pc, rel=1e-7)
    assert np.isnan(m.gain_margin_high_db[0])      # lag tends to -180 deg: no high-side margin
    # the page reads Figure 15: phase margin 22.5 deg, low-side 0.58 (4.7 dB), crossing near 0.9 rad/s
    assert m.phase_margin_deg[0] == pytest.approx(22.5, abs=0.5)
    assert m.gain_margin_low_db[0] == pytest.approx(4.7, abs=0.2)
    assert m.gain_margin_low_omega[0] == pytest.approx(0.9, abs=0.1)
    # "the number of clockwise encirclements is -1; one pole in the right half-plane: stable"
    assert r.open_loop_rhp_poles[0] == 1 and r.encirclements[0] == -1 and r.closed_loop_rhp_roots[0] == 0
    assert r.stable[0] and r.nyquist_consistent[0]


def test_figure6_root_locus_crosses_at_the_low_side_margin(maxq):
    c = maxq.condition("maxq")
    gm = stability_analysis(c.structure, batch_parameters(c, 1)).margins
    k_cross = K_A * 10 ** (-gm.gain_margin_low_db[0] / 20)
    locus = root_locus(c, "autopilot.K_A", k_cross * np.array([0.999, 1.001]))
    rigid = [locus.values[i][np.argmax(locus.values[i].real)] for i in range(2)]
    assert rigid[0].real > 0 > rigid[1].real                  # unstable just below, stable just above
    assert abs(rigid[0].imag) == pytest.approx(gm.gain_margin_low_omega[0], rel=1e-2)


def eq100_derivatives(s):
    """g_i + j h_i of Table 4 from eq 100 differentiated by hand (x = K_A, K_R', K_I, tau, mu_xi, mu_beta)."""
    kr = K_A * K_R
    return np.array([
        1 / (kr * s + K_A),                # K_A with K_R' fixed
        s / (kr * s + K_A),                # K_R'
        1 / (s + K_I),                     # K_I
        -s / (TAU * s + 1),                # tau_c
        1 / MU_C,                          # mu_xi
        1 / (s * s - MU_A),                # mu_beta
    ])


def test_table4_sensitivities(maxq):
    c = maxq.condition("maxq")
    var = variates(maxq.tolerances, c, maxq.units)
    assert [v.name for v in var] == ["autopilot.K_A", "autopilot.K_A*autopilot.K_R", "autopilot.K_I",
                                     "actuator.tau_c", "rigid_body.mu_c", "rigid_body.mu_alpha"]
    z = statistical_zone(c, var, "rigid_body")
    # s_bar = -0.754 + j 1.732, the rigid-body root
    assert z.root.real == pytest.approx(-0.754, abs=5e-4) and z.root.imag == pytest.approx(1.732, abs=5e-4)
    exact = eq100_derivatives(z.root)
    np.testing.assert_allclose(z.g + 1j * z.h, exact, rtol=1e-9, atol=1e-12)
    # Table 4 as printed (g_i, h_i)
    g_page = [0.4995, 0.2302, -0.1710, 0.605, 0.2562, -0.1429]
    h_page = [-0.3505, 1.130, -0.521, -1.866, 0.0, 0.02447]
    np.testing.assert_allclose(z.g, g_page, rtol=6e-3)
    np.testing.assert_allclose(z.h[:5], h_page[:5], rtol=4e-3, atol=1e-12)
    # Table 4 prints h(mu_beta) = 0.02447: that is 1/((s^2 - w^2 - mu)^2 + 4 s^2 w^2), the printed
    # formula, which lost the factor -2 sigma omega of d/dmu [-atan(2 sigma omega/(sigma^2 - omega^2 - mu))].
    # The exact derivative is 0.0639.
    sig, om = z.root.real, z.root.imag
    assert z.h[5] == pytest.approx(-2 * sig * om / ((sig**2 - om**2 - MU_A) ** 2 + 4 * sig**2 * om**2), rel=1e-9)
    assert z.h[5] == pytest.approx(0.0639, abs=1e-4)
    # sigma_i: a third of the tolerance. Table 4 prints 0.1080 for tau_c: a slipped decimal point (0.054 x 0.6 / 3 = 0.0108)
    np.testing.assert_allclose(z.sigma, [0.0875, 0.0217, 0.01234, 0.0108, 0.07805, 0.1136], rtol=2e-3)


def test_eqs_101_to_103_from_the_printed_table_reproduce_the_page():
    """Fed Table 4's own numbers, eqs 91-97 give the page's zone: the arithmetic chain is right."""
    z = zone_from_sensitivities("rigid_body", -0.754 + 1.732j, list("abcdef"),
                                [0.4995, 0.2302, -0.1710, 0.605, 0.2562, -0.1429],
                                [-0.3505, 1.130, -0.521, -1.866, 0.0, 0.02447],
                                [0.0875, 0.0217, 0.01234, 0.0108, 0.07805, 0.1136])
    assert z.sigma_u2 == pytest.approx(0.002648, rel=2e-3)
    assert z.sigma_v2 == pytest.approx(0.001997, rel=2e-3)
    assert z.mu_uv == pytest.approx(-0.001382, rel=2e-3)
    assert z.gamma_deg == pytest.approx(-38.38, abs=0.05)
    w2, z2 = z.principal_variances
    assert w2 == pytest.approx(0.00375, rel=3e-3) and z2 == pytest.approx(0.000901, rel=3e-3)
    e = z.ellipse
    # eq 103: 0.6645 d^2 + 0.1394 d phi + 0.0202 phi^2 = 1, +-1.54 dB, +-8.83 deg; the page rounded
    # sigma_w, sigma_z (0.0612, 0.03005) before forming a, b, so 0.5 %
    np.testing.assert_allclose([e.a, e.b, e.c], [0.6645, 0.1394, 0.0202], rtol=5e-3)
    assert e.max_gain_db == pytest.approx(1.54, abs=0.01)
    assert e.max_phase_deg == pytest.approx(8.83, abs=0.05)


def test_zone_of_exclusion_with_exact_sensitivities(maxq):
    """With the exact h(mu_beta) the zone moves slightly: sigma_v^2 0.002042, gamma -39.10 deg."""
    c = maxq.condition("maxq")
    z = statistical_zone(c, variates(maxq.tolerances, c, maxq.units), "rigid_body")
    d = eq100_derivatives(z.root)
    var = z.sigma**2
    assert z.sigma_u2 == pytest.approx(np.sum(d.real**2 * var), rel=1e-9)
    assert z.sigma_v2 == pytest.approx(np.sum(d.imag**2 * var), rel=1e-9)
    assert z.mu_uv == pytest.approx(np.sum(d.real * d.imag * var), rel=1e-9)
    assert z.sigma_u2 == pytest.approx(0.002648, rel=2e-3)         # g unaffected by the misprint
    assert z.sigma_v2 == pytest.approx(0.002042, rel=1e-3)
    assert z.gamma_deg == pytest.approx(-39.10, abs=0.02)
    e = z.ellipse
    # eq 96: a = 3.44 sigma_w (the page's "3.44 sigma_w^2" is a typo), 3.44 = sqrt(-2 ln 0.0027)
    assert e.max_gain_db == pytest.approx(np.sqrt(-2 * np.log(0.0027)) * 20 / np.log(10) * np.sqrt(z.sigma_u2), rel=1e-9)
    assert e.max_gain_db == pytest.approx(1.538, abs=1e-3)
    assert e.max_phase_deg == pytest.approx(8.90, abs=0.01)
    # "the position gain tolerance contributes most heavily ... integrator and aero almost nothing"
    order = [r["parameter"] for r in z.contributors()]
    assert order[0] == "autopilot.K_A"
    assert set(order[-2:]) == {"autopilot.K_I", "rigid_body.mu_alpha"}


def test_eq108_angle_of_attack_feedback(maxq):
    """Eq 108: the characteristic equation with K_beta; eq 5 with K_A(1 + K_beta), K_R/(1 + K_beta)."""
    import tomllib
    from dispersion.scenario import parse_scenario
    doc = tomllib.loads(open(maxq.path).read())
    doc["condition"] = [doc["condition"][0]]
    doc["condition"][0]["autopilot"]["load_relief"] = {"kind": "angle_of_attack", "K_beta": 0.6}
    c = parse_scenario(doc).condition()
    coeffs = char_poly(c)
    k, kb = K_A * MU_C, 0.6
    eq108 = np.array([TAU, 1, k * K_R - MU_A * TAU, k * (1 + kb + K_R * K_I) - MU_A, k * (1 + kb) * K_I]) / TAU
    np.testing.assert_allclose(coeffs, eq108, rtol=1e-9)


def test_eq111_accelerometer_characteristic_equation(maxq):
    c = maxq.condition("maxq_accelerometer")
    k_y = 0.002                                            # rad/(ft/s^2)
    coeffs = char_poly(c, {"autopilot.load_relief.K_y": k_y / 0.3048})
    k, kr = K_A * MU_C, 0.45
    l_cp = T_C / (MU_C * M)                                # I/(M l_c) with I = T_c l_c / mu_xi
    dl = 54.443 - l_cp
    f = F_TERM
    eq111 = np.array([TAU, 1 + k * k_y * dl, k * (kr + K_I * k_y * dl) - MU_A * TAU,
                      k * (1 + k_y * f + kr * K_I) - MU_A, k * (1 + k_y * f) * K_I]) / TAU
    np.testing.assert_allclose(coeffs, eq111, rtol=1e-9)
    assert dl == pytest.approx(38.22, abs=0.005)          # eq 124's l_a - l_cp


def test_eq124_d_decomposition(maxq):
    """Boundaries K_psi = a + b K_y of eqs 122-124 (K_R = 0.45, as the printed numbers need).

    Here: K_psi = 0.4444 - 99.92 K_y and 7.718 + 1797.8 K_y (K_y per rad/(ft/s^2); -100.10 with the
    page's F/M (1 + l_b/l_c) = 107.56 in place of the model's F/M + (mu_b/mu_xi) T_c/M = 107.37).

    Eq 122 with Tables 1-2 and K_R = 0.45 is 0.054 w^4 - 2.7031 w^2 + 0.5252 = 0, whose roots are
    w^2 = 0.1950 and 49.862. The page prints 0.2046 and 49.852: the small root of this ill-conditioned
    quadratic was computed short (its sum, 50.057, matches; its product does not). With the page's
    0.2046 its first line 0.4487 follows, and its slope 94.74 is then a misprint of 99.74
    (F/M (1 + l_b/l_c) - 38.22 x 0.2046 = 99.74). The second line, 7.718 + 1798 K_y, is right.
    """
    c = maxq.condition("maxq_accelerometer")
    dd = d_decomposition(c, "autopilot.K_psi", "autopilot.load_relief.K_y", np.geomspace(0.05, 50, 4000))
    lines = [ln for ln in dd.lines if ln["omega"] > 0]
    assert len(lines) == 2
    kr, k = 0.45, K_A * MU_C
    w2 = np.sort(np.roots([TAU, K_I + MU_A * TAU - k * kr, MU_A * K_I - k * kr * K_I**2]).real)
    f = F_TERM
    for ln, x in zip(lines, w2):
        intercept = -x * (x + MU_A) * (TAU * K_I - 1) / (k * (K_I**2 + x))       # eq 123 at K_y = 0
        slope_per_ft = -(f - 38.22 * x)                                           # per rad/(ft/s^2)
        assert ln["omega"] ** 2 == pytest.approx(x, rel=1e-7)
        assert ln["intercept"] == pytest.approx(intercept, rel=1e-7)
        # the SI slope is per rad/(m/s^2); per rad/(ft/s^2) it is 1/0.3048 times larger
        assert ln["slope"] / 0.3048 == pytest.approx(slope_per_ft, rel=1e-5)      # l_a - l_cp = 38.2201
    np.testing.assert_allclose([ln["omega"] ** 2 for ln in lines], [0.1950, 49.862], rtol=5e-4)
    np.testing.assert_allclose([ln["intercept"] for ln in lines], [0.4444, 7.718], rtol=1e-3)
    np.testing.assert_allclose([ln["slope"] / 0.3048 for ln in lines], [-100.10, 1797.8], rtol=2e-3)
    # the s = 0 boundary of eq 121: K_psi = -K_y F/M (1 + l_b/l_c)
    zero = [ln for ln in dd.lines if ln["omega"] == 0][0]
    assert zero["intercept"] == pytest.approx(0, abs=1e-9)
    assert zero["slope"] / 0.3048 == pytest.approx(-f, rel=1e-7)

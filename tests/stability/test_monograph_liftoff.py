"""First bending mode at liftoff against the monograph (Tables 5-6, eqs 129-131, 145-156, section 4.2.5.4)."""
import tomllib

import numpy as np
import pytest

from dispersion.scenario import parse_scenario
from dispersion.stability import stability_analysis
from dispersion.stability.approximate import bending_root_expansion
from dispersion.vehicle import autopilot_controller, batch_parameters, plant_descriptor, vehicle_transfer

# Table 5
T_C, M_R, L_R, I_R, L_C, MU_C, W1, M1 = 326000.0, 30.80, 2.52, 377.0, 35.40, 2.916, 14.07, 2769.5
SIGMA_RG, SIGMA_PG, K_R = 0.03932, 0.0732, 0.45


def variant(liftoff, modes=1, **rigid):
    """The liftoff condition with its first ``modes`` bending modes and rigid-body overrides."""
    doc = tomllib.loads(open(liftoff.path).read())
    cond = doc["condition"][0]
    cond["bending"] = cond["bending"][:modes]
    doc["tolerances"] = {}
    for key, value in rigid.items():
        section = "actuator" if key == "I_R" else "rigid_body"
        cond[section][key] = value
    return parse_scenario(doc).condition()


def test_eq131_tail_wags_dog_frequency(liftoff):
    """Eq 131 neglects I_R: sqrt(T_c/(M_R l_R)) = 64.8 rad/s. With I_R the psi/xi zero is lower."""
    assert np.sqrt(T_C / (M_R * L_R)) == pytest.approx(64.8, abs=0.05)
    c = variant(liftoff, modes=0)
    zeros = vehicle_transfer(c.structure, batch_parameters(c, 1)).zeros[0]
    # eq 125: psi/xi = (mu_xi + (M_R l_R l_c + I_R)/I s^2)/s^2 (Table 5: mu_xi I = 11.55e6 ~ T_c l_c)
    exact = np.sqrt(MU_C * 3960000.0 / (M_R * L_R * L_C + I_R))
    np.testing.assert_allclose(np.sort(zeros.imag), [-exact, exact], rtol=1e-9)
    assert exact == pytest.approx(60.79, abs=0.01)
    c0 = variant(liftoff, modes=0, I_R=1e-12)
    zeros0 = vehicle_transfer(c0.structure, batch_parameters(c0, 1)).zeros[0]
    assert np.max(zeros0.imag) == pytest.approx(64.8, abs=0.05)


def test_lags_at_first_mode_frequency(liftoff, maxq):
    """Section 4.2.5.4: actuator 37.22 deg, integrator 0.75 deg, filter 110 deg at 14.07 rad/s."""
    s = 1j * W1
    # first-order actuator (tau_c = 0.054) of the max-q scenario: xi/xi_c = 1/(tau s + 1)
    c = maxq.condition("maxq")
    d = plant_descriptor(c.structure, batch_parameters(c, 1))
    i = d.layout.index("xi")
    lag_act = -np.degrees(np.angle(d.B_u[0, i] / (s - d.A[0, i, i])))
    assert lag_act == pytest.approx(37.22, abs=0.01)
    # autopilot K_A (1 + K_I/s) F(s): integrator plus eq 146 filter, from the controller state-space
    c = liftoff.condition()
    k = autopilot_controller(c.structure, batch_parameters(c, 1))
    resp = k.C[0] @ np.linalg.solve(s * np.eye(k.A.shape[-1]) - k.A[0], k.B[0]) + k.D[0]
    lag = -np.degrees(np.angle(resp / 1.75))
    lag_int = np.degrees(np.arctan(0.185 / W1))
    assert lag_int == pytest.approx(0.75, abs=0.005)
    assert lag - lag_int == pytest.approx(110.0, abs=0.1)
    assert abs(resp / 1.75) == pytest.approx(abs(1 + 0.185 / s) * abs(7840 / ((s + 40) * (s * s + 14 * s + 196))), rel=1e-12)


def test_eq148_servo(liftoff):
    """Eq 127 with K_c, K_0, omega_c, zeta_c is (s + 30.7)(s^2 + 36.8 s + 3770); lag 32.5 deg read off.

    Eq 127 with these parameters gives 32.90 deg at 14.07 rad/s (the rounded factors of eq 148, 32.87);
    the page's 32.5 is a reading.
    """
    p = batch_parameters(liftoff.condition(), 1)
    K_c, w_c, z_c = (p[f"actuator.{k}"][0] for k in ("K_c", "omega_c", "zeta_c"))
    a2, a1, a0 = 2 * z_c * w_c, w_c**2, K_c * w_c**2
    np.testing.assert_allclose(np.sort_complex(np.roots([1, a2, a1, a0])),
                               np.sort_complex(np.roots(np.polymul([1, 30.7], [1, 36.8, 3770]))), rtol=5e-3)
    lag = np.degrees(np.angle(np.polyval([1, a2, a1, a0], 1j * W1)))
    assert lag == pytest.approx(32.90, abs=0.01)
    assert lag == pytest.approx(32.5, abs=0.5)


def test_eq145_sensed_transfer_function(liftoff):
    """psi_f/xi for the first mode (eqs 129, 130, 145), K_R = 0.45, I_R neglected as eq 130 does.

    Eq 130 evaluated from Table 5 gives the bending zeros -21.47 and +16.23; the model, which keeps
    eq 125's thrust coupling of the mode into the rotation (that eq 129 drops), gives -21.3 and +16.1.
    Eq 145 prints (s + 24.02)(s - 13.46): these do not follow from Table 5 by eq 129 or 130 (no choice
    of sigma_RG, sigma_PG with K_R = 0.45 gives that cubic); its other factors, -2.147 and s^2 + 64.8^2,
    and its gain -0.0001846 agree. The 24.67 deg departure angle of the text follows the printed zeros.
    """
    c = variant(liftoff, modes=1, I_R=1e-12, T_f=0.0)
    tf = vehicle_transfer(c.structure, batch_parameters(c, 1), output="feedback")
    z = tf.zeros[0]
    real = np.sort(z[np.abs(z.imag) < 1e-6].real)
    a = T_C * SIGMA_RG / (M1 * MU_C)
    cubic = np.polysub(np.polymul([1, 1 / K_R], [1, 0, W1**2]), a * np.polymul([1, SIGMA_PG / (K_R * SIGMA_RG)], [1, 0, 0]))
    eq130 = np.sort(np.roots(cubic).real)
    np.testing.assert_allclose(real, eq130, rtol=1.5e-2)
    np.testing.assert_allclose(eq130, [-21.47, -2.150, 16.23], atol=0.01)
    assert real[1] == pytest.approx(-2.147, abs=0.005)
    assert np.max(z.imag) == pytest.approx(64.8, abs=0.05)
    assert tf.gain[0] == pytest.approx(-0.0001846, rel=1e-2)
    np.testing.assert_allclose(np.sort(np.abs(tf.poles[0])), [0, 0, W1, W1], atol=1e-6)


def test_first_bending_root_approximate_and_exact(liftoff):
    """Eqs 149-156: the expansion about the natural frequency against the exact eigenvalue.

    The monograph's eq 153 gives G/m = 42.2 at -81.44 deg and the root -1.48 + j13.85 (eq 156). On this
    model the same expansion gives 45.9 at -82.8 deg and -1.62 + j13.87; the 8 % in |G| traces to the
    page's own matrix (eq 151 uses |dxi/dxi_c| = 0.903 where eq 148 gives 0.950 at 14.07 rad/s). The
    exact first-mode eigenvalue is -2.21 + j14.70: eq 154 drops G', which here is not small because the
    eq 146 filter puts a pole pair at 14 rad/s next to the mode; eq 143, which keeps G', is closer.
    """
    c = liftoff.condition()
    p = batch_parameters(c, 1)
    est = bending_root_expansion(c, p, "first")
    assert abs(est.G) == pytest.approx(42.2, rel=0.10)
    assert np.degrees(np.angle(est.G)) == pytest.approx(-81.44, abs=2.0)
    assert est.root_eq154.real == pytest.approx(-1.48, rel=0.12)
    assert est.root_eq154.imag == pytest.approx(13.85, rel=0.005)
    exact = stability_analysis(c.structure, p).roots.mode("bending:first")[0]
    assert exact.real == pytest.approx(-2.2103, abs=1e-3) and exact.imag == pytest.approx(14.6961, abs=1e-3)
    assert abs(est.root_eq143 - exact) < abs(est.root_eq154 - exact)
    # "damping of slightly more than ten percent of critical has been achieved"
    assert -exact.real / abs(exact) > 0.10


def test_liftoff_nyquist_with_open_loop_unstable_poles(liftoff):
    """Load-torque feedback can put open-loop poles in the right half-plane (section 4.3.2.1.2);
    the count stays consistent with the closed-loop roots (eq 76)."""
    c = liftoff.condition()
    r = stability_analysis(c.structure, batch_parameters(c, 1))
    assert r.open_loop_rhp_poles[0] > 0
    assert r.nyquist_consistent[0]
    assert r.encirclements[0] == r.closed_loop_rhp_roots[0] - r.open_loop_rhp_poles[0]

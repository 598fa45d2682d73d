"""Vehicle-model checks that do not need the monograph's printed numbers."""
import tomllib

import numpy as np
import pytest

from dispersion.scenario import parse_scenario
from dispersion.stability import stability_analysis
from dispersion.vehicle import batch_parameters, open_loop, plant_descriptor, vehicle_transfer


def wind_dc_gain(condition, output="alpha"):
    """Steady-state closed-loop response of ``output`` to a unit step of alpha_w."""
    p = batch_parameters(condition, 1)
    loop = open_loop(condition.structure, p)
    desc = plant_descriptor(condition.structure, p)
    A, B, Bw = desc.standard()
    c, _, dw = desc.output(output, A, B, Bw)
    x = -np.linalg.solve(loop.closed_loop()[0], loop.closed_loop_wind()[0])
    return c[0] @ x[:loop.n_plant] + dw[0]


def with_relief(maxq, relief, **autopilot):
    doc = tomllib.loads(open(maxq.path).read())
    doc["condition"] = [doc["condition"][0]]
    doc["condition"][0]["autopilot"].update(autopilot)
    if relief:
        doc["condition"][0]["autopilot"]["load_relief"] = relief
    return parse_scenario(doc).condition()


def test_eq108_steady_state_reduced_by_one_plus_k_beta(maxq):
    """Eq 108: angle-of-attack feedback cuts the steady alpha of a step wind by (1 + K_beta)^-1."""
    base = wind_dc_gain(with_relief(maxq, None))
    assert base == pytest.approx(1.0, rel=1e-9)          # the integrator trims attitude, not alpha
    for k_beta in (0.5, 2.0):
        c = with_relief(maxq, {"kind": "angle_of_attack", "K_beta": k_beta})
        assert wind_dc_gain(c) == pytest.approx(1 / (1 + k_beta), rel=1e-9)


def test_accelerometer_steady_state(maxq):
    """Section 4.2.4.2 item 3: alpha reduced by [1 + K_y F/M (1 + l_b/l_c)]^-1 (in the model's exact form)."""
    k_y = 0.01 / 0.3048                                    # 0.01 rad/(ft/s^2), in SI
    c = with_relief(maxq, {"kind": "accelerometer", "K_y": 0.01, "l_a": 54.443})
    f = (298000.0 / 5720.0 + 3.407 / 3.901 * 362000.0 / 5720.0) * 0.3048     # m/s^2 per rad
    assert wind_dc_gain(c) == pytest.approx(1 / (1 + k_y * f), rel=1e-9)


def test_spring_mass_equals_pendulum(staging):
    """Table 8: a pendulum is the spring-mass with m'_z = (l - l_s) K and m'_q = (l - l_s - L) M, any l_s."""
    doc = tomllib.loads(open(staging.path).read())
    doc["tolerances"] = {}
    for mode in doc["condition"][0]["slosh"]:
        l, L, M, w = mode.pop("l"), mode.pop("L"), mode["M"], mode["omega"]
        l_s = l - 0.37 * L                                  # arbitrary station
        mode.update(model="spring_mass", l_s=l_s, m_z=(l - l_s) * M * w * w, m_q=(l - l_s - L) * M)
    spring = parse_scenario(doc).condition("staging")
    (ref_zeros, ref_roots), (zeros, roots) = (
        (vehicle_transfer(cond.structure, batch_parameters(cond, 1)).zeros[0],
         stability_analysis(cond.structure, batch_parameters(cond, 1)).roots.values[0])
        for cond in (staging.condition("staging"), spring))
    np.testing.assert_allclose(np.sort_complex(zeros), np.sort_complex(ref_zeros), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.sort_complex(roots), np.sort_complex(ref_roots), rtol=1e-9)


def test_eq18_steady_angle_of_attack_without_integrator(maxq):
    """Eq 18 at t -> infinity: beta/beta_W = 1 + mu_beta / omega_RB^2 with omega_RB^2 = K_A mu_xi - mu_beta.

    The attitude moves so as to increase the angle of attack (section 4.2.1.3.3): an aerodynamically
    unstable vehicle with a conventional autopilot turns away from the relative wind.
    """
    c = with_relief(maxq, None, K_I=0.0)
    w2 = 1.75 * 3.901 - 3.407
    assert wind_dc_gain(c) == pytest.approx(1 + 3.407 / w2, rel=1e-9)
    assert wind_dc_gain(c, "psi") == pytest.approx(3.407 / w2, rel=1e-9)


def test_rate_gyro_dynamics_add_lag(liftoff):
    doc = tomllib.loads(open(liftoff.path).read())
    doc["condition"][0]["sensors"].update(rate_gyro_omega=157.0, rate_gyro_zeta=0.5)   # section 4.2.5.4.1
    c = parse_scenario(doc).condition()
    r = stability_analysis(c.structure, batch_parameters(c, 1))
    assert "rate_gyro" in r.roots.names
    ideal = stability_analysis(liftoff.condition().structure, batch_parameters(liftoff.condition(), 1))
    # a 25-cps gyro barely moves the rigid-body root
    assert abs(r.roots.mode("rigid_body")[0] - ideal.roots.mode("rigid_body")[0]) < 0.05



def variant(maxq, actuator, **autopilot):
    """Table 1-2's max-q condition with another ``actuator`` table and ``autopilot`` changed."""
    doc = tomllib.loads(open(maxq.path).read())
    doc["condition"] = [doc["condition"][0]]
    doc["condition"][0]["actuator"] = actuator
    doc["condition"][0]["autopilot"].update(autopilot)
    doc.pop("tolerances", None)
    return parse_scenario(doc).condition()


def closed_loop_roots(c):
    return np.linalg.eigvals(open_loop(c.structure, batch_parameters(c, 1)).closed_loop()[0])


def test_ideal_actuator_closes_eq_17s_loop(maxq):
    """Eq 17 (rate and position gains, actuation lag and integrator neglected): with the ideal actuator
    the closed loop of Table 1-2's vehicle has exactly the roots of s^2 + K_A mu_xi K_R s + K_A mu_xi -
    mu_beta, eq 17's denominator (numpy's roots of it, 1e-12 relative), and the actuator has no state."""
    c = variant(maxq, {"model": "ideal"}, K_I=0.0)
    loop = open_loop(c.structure, batch_parameters(c, 1))
    assert "actuator" not in loop.layout.labels and loop.A.shape[-1] == 2
    eq17 = np.roots([1.0, 1.75 * 3.901 * 0.310, 1.75 * 3.901 - 3.407])
    np.testing.assert_allclose(np.sort_complex(closed_loop_roots(c)), np.sort_complex(eq17), rtol=1e-12)


def test_ideal_actuator_is_the_limit_of_a_vanishing_lag(maxq):
    """tau_c -> 0 (eq 5's lag) with the accelerometer loop of eqs 109-111: the first-order actuator's
    closed-loop roots, less its own near -1/tau_c, approach the ideal actuator's as O(tau_c) (1e-3 of
    the largest at 0.1 ms, ten times closer at 0.01 ms). The lateral force -T_c/M xi becomes a
    feedthrough of the deflection, y_b = (F/M) alpha - (T_c/M) xi (eq 1), and with the control moment
    at the accelerometer's station, y_b + l_a psi'' (eq 109), the loop's D = K_A K_y (l_a mu_xi - T_c/M)."""
    relief = {"kind": "accelerometer", "K_y": 0.01, "l_a": 54.443}
    ideal = variant(maxq, {"model": "ideal"}, load_relief=relief)
    ref = closed_loop_roots(ideal)
    gaps = []
    for tau in (1e-4, 1e-5):
        r = closed_loop_roots(variant(maxq, {"model": "first_order", "tau_c": tau}, load_relief=relief))
        r = np.delete(r, np.argmin(r.real))
        gaps.append(max(np.abs(r - x).min() for x in ref) / np.abs(ref).max())
    assert gaps[0] < 1e-3 and gaps[1] < 0.2 * gaps[0]
    p = batch_parameters(ideal, 1)
    desc = plant_descriptor(ideal.structure, p)
    _, d_u, _ = desc.output("lateral_acceleration", *desc.standard())
    assert d_u[0] == pytest.approx(-362000.0 / 5720.0 * 0.3048, rel=1e-12)       # T_c/M in m/s^2 per rad
    assert open_loop(ideal.structure, p).D[0] == pytest.approx(1.75 * 0.01 * (54.443 * 3.901 - 362000.0 / 5720.0),
                                                                rel=1e-12)      # US units: K_y in rad/(ft/s^2)

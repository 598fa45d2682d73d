"""Ultimate state response (section 4.2.1.3.2, eqs 11-16) of the scenario's closed loop.

The coefficients come from the closed-loop state space (``T(0) = D - C A^-1 B``,
``T'(0) = -C A^-2 B``). They are held here to eq 15 applied to transfer functions written down
from the monograph (eqs 5, 17, 107-111 and Figure 2) or built by hand from eq 1 with scipy:
independent of the assembly and of the expansion. The V -> infinity vehicle of Tables 1-2 meets
eq 4 exactly, so those closed forms hold to rounding (1e-9 relative); the hand-built eq 1
vehicle goes through scipy's ss2tf polynomial coefficients, whose rounding (about 1e-12 of
the largest coefficient, amplified by the differences of eq 15) gets 1e-7.
"""
import tomllib

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from dispersion.scenario import parse_scenario
from dispersion.stability.ultimate import closed_loop_io, ultimate_state_response
from dispersion.vehicle import batch_parameters

# Tables 1 and 2
MU_A, MU_C, TAU, K_A, K_R, K_I = 3.407, 3.901, 0.054, 1.75, 0.310, 0.185
F_A, M, T_C, V, A_X = 298000.0, 5720.0, 362000.0, 1709.0, 69.3
FT = 0.3048
# F/M (1 + l_a/l_c) of eqs 106-112 in the model's exact form (see test_monograph_maxq.py)
F_TERM = F_A / M + MU_A / MU_C * T_C / M
K = K_A * MU_C


def eq15(num, den):
    """A_1, A_2 of eq 15 from the coefficients (highest power first) of T(s) = num/den."""
    a0, a1 = num[-1], num[-2] if len(num) > 1 else 0.0
    b0, b1 = den[-1], den[-2]
    return a0 / b0, (a1 * b0 - a0 * b1) / b0**2


def coefficients(condition, output, input_, overrides=None):
    u = ultimate_state_response(condition.structure, batch_parameters(condition, 1, overrides))
    assert u.reason[0] == ""
    return u.coefficient(output, input_, "A1")[0], u.coefficient(output, input_, "A2")[0]


def variant(maxq, autopilot=None, rigid=None, base=0):
    """A condition of the max-q scenario with its autopilot or rigid-body tables changed."""
    doc = tomllib.loads(open(maxq.path).read())
    cond = doc["condition"][base]
    cond["autopilot"] = {k: v for k, v in {**cond["autopilot"], **(autopilot or {})}.items() if v is not None}
    cond["rigid_body"] = {**cond["rigid_body"], **(rigid or {})}
    cond.pop("based_on", None)
    doc["condition"], doc["tolerances"] = [cond], {}
    return parse_scenario(doc).condition()


def test_eq16_ramp_command(maxq):
    """Eq 16: psi follows a ramp command with A_1 = 1 and A_2 = -(K_R - mu_beta/(K_A mu_xi K_I)).

    With Table 2's gains A_2 = +2.388 s: the vehicle leads the command, as the text after eq 16
    says it will during the ascent through the atmosphere (A_2 > 0). Eq 15 on eq 5 gives the same.
    """
    c = maxq.condition("maxq")
    a1, a2 = coefficients(c, "psi", "command")
    assert a1 == pytest.approx(1.0, rel=1e-12)
    assert a2 == pytest.approx(-(K_R - MU_A / (K * K_I)), rel=1e-9)
    assert a2 == pytest.approx(2.388, abs=5e-4)
    eq5 = eq15([K, K * K_I], [TAU, 1, K * K_R - MU_A * TAU, K * (1 + K_R * K_I) - MU_A, K * K_I])
    np.testing.assert_allclose((a1, a2), eq5, rtol=1e-9)
    # eq 16 in the model's own wider sense: the lag depends on K_R, not on tau_c
    _, a2_tau = coefficients(c, "psi", "command", {"actuator.tau_c": 0.2})
    assert a2_tau == pytest.approx(a2, rel=1e-9)


def test_constant_wind_with_the_integrator(maxq):
    """A constant wind on the eq 4 vehicle with Figure 2's autopilot (Tables 1-2).

    From eq 1 with V -> infinity, psi'' = mu_b (psi + alpha_w) + mu_xi xi, and Figure 2's
    xi = -K_A (s + K_I)(K_R s + 1) psi / (s (tau s + 1)):
    psi/alpha_w = mu_b s (tau s + 1) / Delta(s) and xi/alpha_w = -K_A mu_b (s + K_I)(K_R s + 1) / Delta(s),
    Delta the denominator of eq 5. The integrator leaves no attitude error (A_1 = 0), the whole
    wind stays as angle of attack (alpha = psi + alpha_w -> alpha_w), and the engine trims the
    aerodynamic moment (xi -> -mu_b/mu_xi alpha_w = -0.8734).
    """
    c = maxq.condition("maxq")
    delta = [TAU, 1, K * K_R - MU_A * TAU, K * (1 + K_R * K_I) - MU_A, K * K_I]
    psi = eq15(np.polymul([MU_A, 0], [TAU, 1]), delta)
    xi = eq15(-K_A * MU_A * np.polymul([1, K_I], [K_R, 1]), delta)
    np.testing.assert_allclose(coefficients(c, "psi", "wind"), psi, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(coefficients(c, "alpha", "wind"), (1.0 + psi[0], psi[1]), rtol=1e-9)
    np.testing.assert_allclose(coefficients(c, "xi", "wind"), xi, rtol=1e-9)
    assert psi[0] == 0 and coefficients(c, "psi", "wind")[0] == 0.0     # exactly: cancelled to rounding
    assert xi[0] == pytest.approx(-MU_A / MU_C, rel=1e-12)


def test_eq17_final_value_without_the_integrator(maxq):
    """Without K_I, eq 17's final value beta/beta_W(0) = K_A mu_xi/(K_A mu_xi - mu_b) = 1.996: the
    limit of eq 18, 1 + mu_b/omega_RB^2. Eq 17 drops the actuator lag, which has no effect on a
    final value (it does on the ramp offset, eq 15 on eq 5 with K_I = 0). The command is now
    followed with a velocity error: A_1 = K_A mu_xi/(K_A mu_xi - mu_b) too.
    """
    c = variant(maxq, autopilot={"K_I": None})
    assert not c.structure.integrator
    w2 = K - MU_A
    assert coefficients(c, "alpha", "wind")[0] == pytest.approx(K / w2, rel=1e-9)
    assert coefficients(c, "alpha", "wind")[0] == pytest.approx(1 + MU_A / w2, rel=1e-9)
    assert K / w2 == pytest.approx(1.996, abs=5e-4)
    ramp = eq15([K], [TAU, 1, K * K_R - MU_A * TAU, w2])
    np.testing.assert_allclose(coefficients(c, "psi", "command"), ramp, rtol=1e-9)


def test_eq17_ramp_wind_with_the_ideal_actuator(maxq):
    """Eq 17 itself (rate and position feedback, tau_c -> 0, no integrator) is the ideal actuator's
    beta/beta_W: eq 15 on it gives the final value and the offset of the response to a wind ramp,
    A_2 = -K_A mu_xi K_R mu_b / omega_RB^4 (= -0.6226 s), and xi = xi_c is an output again.
    """
    doc = tomllib.loads(open(maxq.path).read())
    cond = doc["condition"][0]
    cond["actuator"] = {"model": "ideal"}
    cond["autopilot"] = {"K_A": K_A, "K_R": K_R}
    doc["condition"], doc["tolerances"] = [cond], {}
    c = parse_scenario(doc).condition()
    eq17 = eq15([1, K * K_R, K], [1, K * K_R, K - MU_A])
    np.testing.assert_allclose(coefficients(c, "alpha", "wind"), eq17, rtol=1e-9)
    assert eq17[1] == pytest.approx(-K * K_R * MU_A / (K - MU_A) ** 2, rel=1e-12)
    # xi = -K_A (K_R s + 1) psi with psi/alpha_w = mu_b / (s^2 + K_A mu_xi K_R s + K_A mu_xi - mu_b)
    xi = eq15(-K_A * MU_A * np.array([K_R, 1]), [1, K * K_R, K - MU_A])
    np.testing.assert_allclose(coefficients(c, "xi", "wind"), xi, rtol=1e-9)


def test_eq108_and_eq111_load_relief_steady_state(maxq):
    """Eq 108: angle-of-attack feedback reduces the steady angle of attack by (1 + K_beta)^-1, and
    leaves a steady attitude error ("the response to guidance commands will be characterized by
    steady-state position error"): psi/psi_c(0) = 1/(1 + K_beta) with alpha = psi at V -> infinity.

    Eq 111, item 3: accelerometer feedback reduces it by [1 + K_y F/M (1 + l_b/l_c)]^-1; with the
    minimum-drift gain K_y = 1/A_x (eq 112) that is section 4.2.4.3's [1 + F/(T_c + T_f - D)
    (1 + l_b/l_c)]^-1, A_x = (T_c + T_f - D)/M: 1/(1 + 107.37/69.3) = 0.392.
    """
    kb = 0.6
    c = variant(maxq, autopilot={"load_relief": {"kind": "angle_of_attack", "K_beta": kb}})
    assert coefficients(c, "alpha", "wind")[0] == pytest.approx(1 / (1 + kb), rel=1e-9)
    assert coefficients(c, "psi", "command")[0] == pytest.approx(1 / (1 + kb), rel=1e-9)
    acc = maxq.condition("maxq_accelerometer")
    k_y = 0.002                                             # rad/(ft/s^2)
    a1 = coefficients(acc, "alpha", "wind", {"autopilot.load_relief.K_y": k_y / FT})[0]
    assert a1 == pytest.approx(1 / (1 + k_y * F_TERM), rel=1e-9)
    md = variant(maxq, autopilot={"K_R": 0.45, "load_relief": {"kind": "accelerometer", "K_y": "minimum_drift",
                                                               "l_a": 54.443}})
    assert md.structure.minimum_drift
    a1 = coefficients(md, "alpha", "wind")[0]
    assert a1 == pytest.approx(1 / (1 + F_TERM / A_X), rel=1e-9)
    assert a1 == pytest.approx(0.392, abs=5e-4)


def hand_built_eq1(psi_c=True):
    """Eq 1 (V finite) with Figure 2's autopilot, by hand, US units: states psi, psi', v, xi, z.

    psi'' = mu_b alpha + mu_xi xi, v' = A_x psi + (F/M) alpha - (T_c/M) xi, alpha = psi - v/V + alpha_w,
    tau xi' = xi_c - xi, xi_c = K_A (e + K_I z), z' = e, e = psi_c - psi - K_R psi'.
    Inputs psi_c, alpha_w; outputs psi, alpha, xi, v [ft/s].
    """
    A = np.zeros((5, 5))
    B = np.zeros((5, 2))
    alpha = np.array([1, 0, -1 / V, 0, 0])                  # alpha's row in the states (alpha_w apart)
    e = np.array([-1, -K_R, 0, 0, 0])                       # e's row (psi_c apart)
    A[0, 1] = 1
    A[1] = MU_A * alpha + MU_C * np.eye(5)[3]
    B[1, 1] = MU_A
    A[2] = A_X * np.eye(5)[0] + F_A / M * alpha - T_C / M * np.eye(5)[3]
    B[2, 1] = F_A / M
    A[3] = (K_A * (e + K_I * np.eye(5)[4]) - np.eye(5)[3]) / TAU
    B[3, 0] = K_A / TAU
    A[4] = e
    B[4, 0] = 1
    C = np.stack([np.eye(5)[0], alpha, np.eye(5)[3], np.eye(5)[2]])
    D = np.zeros((4, 2))
    D[1, 1] = 1
    return A, B, C, D


def test_drift_and_attitude_against_a_hand_built_eq1(maxq):
    """With the drift terms of eq 1 (finite V), every coefficient against eq 15 on scipy's transfer
    functions of the hand-built system; and the steady state under a constant wind in closed form.

    With the integrator the error settles to zero, so psi -> 0; the rotation balance mu_b alpha +
    mu_xi xi = 0 and the lateral balance A_x psi + F/M alpha - T_c/M xi = 0 then force alpha = xi = 0,
    so alpha_w = v/V: the vehicle drifts with the wind at v = V alpha_w (1709 ft/s per rad) and
    weathervanes to no angle of attack.
    """
    c = maxq.condition("maxq_drift")
    u = ultimate_state_response(c.structure, batch_parameters(c, 1))
    assert u.outputs == ("psi", "alpha", "xi", "drift_rate")
    A, B, C, D = hand_built_eq1()
    unit = {"psi": 1.0, "alpha": 1.0, "xi": 1.0, "drift_rate": FT}
    for j, input_ in enumerate(u.inputs):
        num, den = scipy.signal.ss2tf(A, B, C, D, input=j)
        for i, output in enumerate(u.outputs):
            want = np.array(eq15(num[i], den)) * unit[output]
            got = [u.coefficient(output, input_, a)[0] for a in ("A1", "A2")]
            # a zero comes out of ss2tf as 1e-14: an absolute floor of 1e-9 of the output's scale
            np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-9 * (V * FT if output == "drift_rate" else 1.0),
                                       err_msg=f"{output}/{input_}")
    assert u.coefficient("drift_rate", "wind")[0] == pytest.approx(V * FT, rel=1e-9)
    for output in ("psi", "alpha", "xi"):
        assert u.coefficient(output, "wind")[0] == 0.0
    assert u.coefficient("psi", "command")[0] == pytest.approx(1.0, rel=1e-9)


def settled(A, B, C, D, t, ramp=False):
    """y(t) from rest of x' = A x + B u, y = C x + D u, for u = 1 (or u = t), by one matrix exponential."""
    n, m = A.shape[0], B.shape[1]
    k = 2 if ramp else 1
    big = np.zeros((n + k * m, n + k * m))
    big[:n, :n], big[:n, n:n + m] = A, B
    if ramp:
        big[n:n + m, n + m:] = np.eye(m)
    z0 = np.zeros(n + k * m)
    out = []
    for col in range(m):
        z0[:] = 0
        z0[n + col + (m if ramp else 0)] = 1.0             # u = 1, or u = t with u(0) = 0, u' = 1
        z = scipy.linalg.expm(big * t) @ z0
        out.append(C @ z[:n] + D[:, col] * z[n + col])
    return np.stack(out, axis=1)


def test_minimum_drift_root_at_the_origin(maxq):
    """A minimum-drift vehicle (K_y = 1/A_x, eq 112) with its drift kept has a closed-loop root at
    the origin (section 4.2.4.3: its drift is neutral). The wind does not excite it: the wind's
    coefficients are those of a response that settles, here against the closed loop's own
    response at t = 200 s and 400 s (slowest other root -0.24/s: e^-48 is gone). A command does
    excite it (the vehicle accelerates sideways: v' = A_x psi_c), so those are NaN.
    """
    c = variant(maxq, autopilot={"K_R": 0.45, "load_relief": {"kind": "accelerometer", "K_y": "minimum_drift",
                                                              "l_a": 54.443}}, rigid={"infinite_velocity": False})
    p = batch_parameters(c, 1)
    u = ultimate_state_response(c.structure, p)
    assert u.reason[0].startswith("a closed-loop root at the origin")
    io = closed_loop_io(c.structure, p)
    A, B, C, D = io.A[0], io.B[0], io.C[0], io.D[0]
    lam = np.linalg.eigvals(A)
    assert np.min(np.abs(lam)) < 1e-12 and np.sort(lam.real)[-2] < -0.2
    wind = u.inputs.index("wind")
    y200, y400 = settled(A, B, C, D, 200.0), settled(A, B, C, D, 400.0)
    np.testing.assert_allclose(u.A1[0][:, wind], y400[:, wind], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(y200[:, wind], y400[:, wind], rtol=1e-9, atol=1e-9)
    r200, r400 = settled(A, B, C, D, 200.0, ramp=True), settled(A, B, C, D, 400.0, ramp=True)
    np.testing.assert_allclose(u.A2[0][:, wind], r400[:, wind] - u.A1[0][:, wind] * 400.0, rtol=1e-6, atol=1e-7)
    assert np.all(np.isnan(u.A1[0][:, u.inputs.index("command")]))
    cmd = u.inputs.index("command")
    assert abs(y400[3, cmd] - y200[3, cmd]) > 1.0          # the drift rate under a command keeps growing


def test_unstable_loop_has_no_final_value(liftoff):
    """Eq 11 holds for stable systems: the liftoff condition (second mode unstable) gets NaN and why."""
    c = liftoff.condition()
    u = ultimate_state_response(c.structure, batch_parameters(c, 1))
    assert u.reason[0] == "closed loop unstable: no final value (eq 11)"
    assert np.all(np.isnan(u.A1)) and np.all(np.isnan(u.A2))


def test_batched_equals_one_at_a_time(maxq):
    """The batch runs along the leading axis: three dispersed vehicles, each alone and together."""
    c = maxq.condition("maxq_drift")
    over = {"autopilot.K_A": np.array([1.5, 1.75, 2.0]), "rigid_body.mu_alpha": np.array([3.0, 3.407, 3.8])}
    together = ultimate_state_response(c.structure, batch_parameters(c, 3, over))
    for k in range(3):
        alone = ultimate_state_response(c.structure, batch_parameters(c, 1, {x: v[k:k + 1] for x, v in over.items()}))
        np.testing.assert_allclose(together.A1[k], alone.A1[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(together.A2[k], alone.A2[0], rtol=1e-12, atol=1e-12)

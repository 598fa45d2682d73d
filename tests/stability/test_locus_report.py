"""Root-locus departure angles (eq 41), axis crossings and stable ranges (eqs 113-122).

Departure angles are held to eq 41 evaluated on poles and zeros computed elsewhere (the
monograph's eq 145, eq 130 from Table 5, the model's psi_f/xi, python-control's zeros of the
loop) and to a numerical root locus: the closed-loop eigenvalues at a gain 1e-6 of the nominal,
whose direction of motion from the pole differs from the departure angle by O(gain) (measured:
below 1e-3 deg at 1e-6, 2e-3 deg at 1e-4), so 0.01 deg. Axis crossings and stable ranges are
held to the Routh-Hurwitz conditions (eqs 6-9) solved in closed form and to python-control's
gain margins on the same state space.
"""
import tomllib

import control
import numpy as np
import pytest

from dispersion.scenario import parse_scenario
from dispersion.stability import stability_analysis
from dispersion.stability.locus import (
    axis_crossings, departure_angle, departure_angles, stable_range,
)
from dispersion.vehicle import batch_parameters, open_loop, vehicle_transfer

# Tables 1, 2 and 5
MU_A, MU_C, TAU, K_A, K_R, K_I = 3.407, 3.901, 0.054, 1.75, 0.310, 0.185
T_C5, MU_C5, W1, M1, SIGMA_RG, SIGMA_PG, K_R5 = 326000.0, 2.916, 14.07, 2769.5, 0.03932, 0.0732, 0.45


def numerical_departure(condition, pole, factor=1e-6):
    """Direction [deg] in which the closed-loop root nearest ``pole`` moves at K_A x factor."""
    p = batch_parameters(condition, 1, {"autopilot.K_A": factor * condition.params["autopilot.K_A"]})
    cl = np.linalg.eigvals(open_loop(condition.structure, p).closed_loop()[0])
    return np.degrees(np.angle(cl[np.argmin(np.abs(cl - pole))] - pole))


def angle_diff(a, b):
    return abs((a - b + 180.0) % 360.0 - 180.0)


def test_eq145_departure_angle_as_printed():
    """Eq 41 on eq 145's printed factors: -24.59 deg from the upper first-mode pole.

    The page says "24.67 degrees above the horizontal into the right-half plane". The size agrees
    to the page's rounding (0.1 deg), the direction does not: with the negative gain -0.0001846 the
    locus leaves j14.07 below the horizontal (-24.59 deg) and j(-14.07) above it (+24.59), as the
    closed-loop roots of eq 145 at small gain confirm here. The page's 76.7 deg of filter lag
    (90 + 24.67 - 37.22 - 0.75) follows its +24.67; from -24.59 a straight-down departure needs
    90 - 24.59 - 37.22 - 0.75 = 27.4 deg.
    """
    poles = np.array([0, 0, 1j * W1, -1j * W1])
    zeros = np.array([64.8j, -64.8j, -2.147, -24.02, 13.46])
    gain = -0.0001846
    theta = departure_angle(1j * W1, poles, zeros, gain)
    assert theta == pytest.approx(-24.585, abs=1e-3)
    assert abs(theta) == pytest.approx(24.67, abs=0.1)
    assert departure_angle(-1j * W1, poles, zeros, gain) == pytest.approx(-theta, abs=1e-9)
    # the numerical root locus of eq 145 itself: den + K num at K = 1e-7
    num, den = gain * np.poly(zeros), np.poly(poles)
    roots = np.roots(np.polyadd(den, 1e-7 * num))
    s = roots[np.argmin(np.abs(roots - 1j * W1))]
    assert np.degrees(np.angle(s - 1j * W1)) == pytest.approx(theta, abs=0.01)


def flat_liftoff(liftoff, tau_c=1e-6, K_I=0.0):
    """Eq 130's setting: the first mode alone, no T_f coupling or engine inertia, a 'flat'
    autopilot (K_A, K_R = 0.45, no filter) and a first-order actuator of lag ``tau_c``."""
    doc = tomllib.loads(open(liftoff.path).read())
    cond = doc["condition"][0]
    cond["bending"] = cond["bending"][:1]
    cond["rigid_body"]["T_f"] = 0.0
    cond["actuator"] = {"model": "first_order", "tau_c": tau_c, "tail_wags_dog": False}
    cond["autopilot"] = {"K_A": 1.75, "K_R": K_R5, "K_I": K_I}
    doc["tolerances"] = {}
    return parse_scenario(doc).condition()


def test_first_mode_departure_on_the_model(liftoff):
    """Section 4.2.5.4 on the model: the first-mode departure angle with a flat autopilot, then
    rotated clockwise by the actuator (37.22 deg) and integrator (0.75 deg) lags of the text.

    Eq 130 from Table 5 has zeros -21.47, -2.150, +16.23 and gives -16.38 deg (not eq 145's -24.59:
    its printed zeros do not follow from Table 5, test_monograph_liftoff.py); the model, which keeps
    eq 125's thrust coupling of the mode into the rotation, has -21.33, -2.149, +16.08 and -16.46.
    Against eq 41 on the model's own psi_f/xi and the actuator pole the agreement is to rounding.
    """
    c = flat_liftoff(liftoff)
    p = batch_parameters(c, 1)
    (d,) = departure_angles(open_loop(c.structure, p))[0]
    assert d["mode"] == "bending:first" and d["pole"] == pytest.approx(1j * W1, abs=1e-9)
    tf = vehicle_transfer(c.structure, p, output="feedback")
    eq41 = departure_angle(d["pole"], np.append(tf.poles[0], -1e6), tf.zeros[0], tf.gain[0])
    assert d["angle_deg"] == pytest.approx(eq41, abs=1e-6)
    assert d["angle_deg"] == pytest.approx(numerical_departure(c, d["pole"]), abs=0.01)
    a = T_C5 * SIGMA_RG / (M1 * MU_C5)
    cubic = np.polysub(np.polymul([1, 1 / K_R5], [1, 0, W1**2]), a * np.polymul([1, SIGMA_PG / (K_R5 * SIGMA_RG)], [1, 0, 0]))
    eq130 = departure_angle(1j * W1, [0, 0, 1j * W1, -1j * W1], np.roots(cubic), cubic[0])
    assert eq130 == pytest.approx(-16.385, abs=1e-3)
    assert d["angle_deg"] == pytest.approx(eq130, abs=0.1)             # the thrust coupling: 0.08 deg
    # the lags of the text at 14.07 rad/s rotate the departure clockwise by exactly their sum
    c2 = flat_liftoff(liftoff, tau_c=0.054, K_I=0.185)
    (d2,) = departure_angles(open_loop(c2.structure, batch_parameters(c2, 1)))[0]
    s = 1j * W1
    lag_actuator, lag_integrator = np.degrees(np.angle(0.054 * s + 1)), np.degrees(np.angle(s / (s + 0.185)))
    assert lag_actuator == pytest.approx(37.22, abs=0.01) and lag_integrator == pytest.approx(0.75, abs=0.005)
    lag = lag_actuator + lag_integrator
    vehicle = departure_angle(d["pole"], tf.poles[0], tf.zeros[0], tf.gain[0])     # psi_f/xi alone
    assert d2["angle_deg"] == pytest.approx(vehicle - lag, abs=1e-6)
    assert d2["angle_deg"] == pytest.approx(numerical_departure(c2, d2["pole"]), abs=0.01)


@pytest.mark.parametrize("scenario, name", [("liftoff", "liftoff"), ("staging", "staging"), ("maxq_full", "maxq")])
def test_departure_angles_against_a_numerical_locus_and_eq41(scenario, name, request, liftoff, staging):
    """Every lightly damped pole of the full loops (servo, filter, load torque, slosh, bending)."""
    if scenario == "maxq_full":
        from dispersion.scenario import read_scenario
        sc = read_scenario(request.config.rootpath / "scenarios" / "maxq_full.toml")
    else:
        sc = {"liftoff": liftoff, "staging": staging}[scenario]
    c = sc.condition(name)
    loop = open_loop(c.structure, batch_parameters(c, 1))
    deps = departure_angles(loop)[0]
    assert len(deps) >= 2 and all(d["damping"] < 0.1 for d in deps)
    sys = control.ss(loop.A[0], loop.B[0][:, None], loop.C[0][None, :], [[loop.D[0]]])
    poles, zeros = sys.poles(), sys.zeros()
    s0 = 0.37 + 2.1j                                        # the leading gain from GH at any point
    gain = (sys(s0) * np.prod(s0 - poles) / np.prod(s0 - zeros)).real
    for d in deps:
        assert angle_diff(d["angle_deg"], numerical_departure(c, d["pole"])) < 0.01, d["mode"]
        assert angle_diff(d["angle_deg"], departure_angle(d["pole"], poles, zeros, gain)) < 0.01, d["mode"]


def hurwitz(coeffs):
    """Routh-Hurwitz (eqs 6-8) for a quartic a4 s^4 + ... + a0: every a_i, b_1 and c_1 positive."""
    a4, a3, a2, a1, a0 = coeffs
    b1 = (a3 * a2 - a4 * a1) / a3
    c1 = a1 - a3 * a0 / b1
    return min(a4, a3, a2, a1, a0, b1, c1)


def quartic(k_a=K_A, k_psi=1.0, k_r=K_R):
    """Eq 5's denominator with the position gain K_psi: K_A mu_xi (s + K_I)(K_R s + K_psi)."""
    k = k_a * MU_C
    return [TAU, 1, k * k_r - MU_A * TAU, k * (k_psi + k_r * K_I) - MU_A, k * k_psi * K_I]


@pytest.mark.parametrize("path, nominal, poly", [
    ("autopilot.K_A", K_A, lambda x: quartic(k_a=x)),
    ("autopilot.K_psi", 1.0, lambda x: quartic(k_psi=x)),
    ("autopilot.K_R", K_R, lambda x: quartic(k_r=x)),
])
def test_stable_ranges_against_routh_hurwitz(maxq, path, nominal, poly):
    """The stable interval of each gain through the nominal, against eqs 8-9 solved here.

    a_3 b_1 c_1 = (a_3 a_2 - a_4 a_1) a_1 - a_3^2 a_0 is a quadratic in each gain (a_2, a_1, a_0
    are affine in each): its real roots bound the interval, and just inside them every condition
    holds while just outside one fails. Eq 10's simplified criteria (no
    integrator) do not apply here. Measured: K_A from 1.0033 (-4.83 dB) up, K_psi 0.4890 to 5.134,
    K_R from 0.1071 s up.
    """
    c = maxq.condition("maxq")
    cross = axis_crossings(c, path)
    rng = stable_range(cross, nominal, True)
    # a_3 b_1 c_1 at three points gives the quadratic exactly
    xs = nominal * np.array([0.3, 1.0, 3.1])
    f = lambda x: (lambda a4, a3, a2, a1, a0: (a3 * a2 - a4 * a1) * a1 - a3 * a3 * a0)(*poly(x))
    r = np.roots(np.polyfit(xs, [f(x) for x in xs], 2))
    r = np.sort(r[np.abs(r.imag) < 1e-12].real)
    lo = r[r < nominal].max() if np.any(r < nominal) else -np.inf
    hi = r[r > nominal].min() if np.any(r > nominal) else np.inf
    assert hurwitz(poly(nominal)) > 0
    assert rng[0] == pytest.approx(lo, rel=1e-9) and (rng[1] == hi or rng[1] == pytest.approx(hi, rel=1e-9))
    for x in rng:                                            # just inside is stable, just outside not
        if np.isfinite(x):
            inside = x + 1e-6 * np.sign(nominal - x) * nominal
            assert hurwitz(poly(inside)) > 0 and hurwitz(poly(2 * x - inside)) < 0


@pytest.mark.parametrize("file, name", [("maxq_full.toml", "maxq"), ("atlas_centaur_ascent.toml", "maxq")])
def test_root_locus_crossings_are_the_gain_margins(request, file, name):
    """The K_A locus meets the axis where GH(j omega) = -1/factor: python-control's gain margins
    on the same state space (every one, returnall), to 1e-6 relative.

    Atlas/Centaur at max-q: stable from -2.70 to +5.60 dB, unstable between, then stable again in
    a window 0.06 dB wide from +6.54 dB (3.716 to 3.721 x K_A) that a grid of gains would miss.
    """
    from dispersion.scenario import read_scenario
    c = read_scenario(request.config.rootpath / "scenarios" / file).condition(name)
    k0 = c.params["autopilot.K_A"]
    cross = [x for x in axis_crossings(c, "autopilot.K_A") if 0 < x["value"] < 1e4 * k0 and x["omega"] > 0]
    loop = open_loop(c.structure, batch_parameters(c, 1))
    sys = control.ss(loop.A[0], loop.B[0][:, None], loop.C[0][None, :], [[loop.D[0]]])
    gm, _, _, wpc, _, _ = control.stability_margins(sys, returnall=True)
    margins = sorted((g * k0, w) for g, w in zip(gm, wpc) if g > 0 and w > 0 and g * k0 < 1e4 * k0)
    assert len(cross) == len(margins)
    for x, (value, w) in zip(cross, margins):
        assert x["value"] == pytest.approx(value, rel=1e-6) and x["omega"] == pytest.approx(w, rel=1e-6)
    m = stability_analysis(c.structure, batch_parameters(c, 1)).margins
    lo, hi = stable_range(axis_crossings(c, "autopilot.K_A"), k0, True)
    assert 20 * np.log10(k0 / lo) == pytest.approx(m.gain_margin_low_db[0], abs=1e-6)
    assert 20 * np.log10(hi / k0) == pytest.approx(m.gain_margin_high_db[0], abs=1e-6)

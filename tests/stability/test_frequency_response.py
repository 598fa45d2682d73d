"""The batched frequency response, margins and Nyquist count against independent computations."""
import tomllib

import control
import numpy as np
import pytest

from dispersion.sampling import draw, variates, variates_to_parameters
from dispersion.scenario import parse_scenario
from dispersion.stability import stability_analysis
from dispersion.stability.frequency import loop_gain, modal_residues
from dispersion.stability.roots import closed_loop_modes
from dispersion.vehicle import batch_parameters, open_loop


def damped_liftoff(liftoff, zeta):
    doc = tomllib.loads(open(liftoff.path).read())
    for mode in doc["condition"][0]["bending"]:
        mode["zeta"] = zeta
    return parse_scenario(doc).condition()


def direct_response(loop, omega):
    """GH(j omega) = C (j omega I - A)^-1 B + D by a linear solve per frequency (sample 0)."""
    A, B, C, D = loop.A[0], loop.B[0], loop.C[0], loop.D[0]
    eye = np.eye(A.shape[0])
    return np.array([C @ np.linalg.solve(1j * w * eye - A, B) + D for w in omega])


def test_response_from_roots_equals_direct_solve(liftoff):
    c = damped_liftoff(liftoff, 0.005)
    p = batch_parameters(c, 1)
    r = stability_analysis(c.structure, p, keep_response=True)
    loop = open_loop(c.structure, p)
    w = r.omega[0]
    keep = w > 1e-2                      # below, the indentation of the origin poles shows
    exact = direct_response(loop, w[keep])
    # GH = (1 + D) det(sI - A_cl)/det(sI - A_ol) - 1 carries an absolute error of order 1e-12
    # (rounding of 1 + GH), so at -120 dB the relative error grows; margins live near |GH| = 1
    np.testing.assert_allclose(r.response[0][keep], exact, rtol=1e-7, atol=1e-10)


def test_half_percent_damped_bending_pole_is_resolved(liftoff):
    """A 0.5 %-damped mode: the grid finds the resonance peak a plain log grid of the same size misses."""
    c = damped_liftoff(liftoff, 0.005)
    p = batch_parameters(c, 1)
    r = stability_analysis(c.structure, p, keep_response=True)
    loop = open_loop(c.structure, p)
    poles = np.linalg.eigvals(loop.A[0])
    pole = poles[np.argmin(np.abs(poles - 33.95j))]             # second mode, open loop
    fine = np.linspace(pole.imag - 0.5, pole.imag + 0.5, 20001)
    peak = np.max(np.abs(direct_response(loop, fine)))
    w = r.omega[0]
    near = np.abs(w - pole.imag) < 0.5
    assert np.max(np.abs(r.response[0][near])) > 0.95 * peak
    plain = np.geomspace(w[1], w[-1], w.size)
    close = plain[np.abs(plain - pole.imag) < 0.5]
    assert close.size == 0 or np.max(np.abs(direct_response(loop, close))) < 0.5 * peak


def test_margins_of_lightly_damped_loop_match_python_control(liftoff):
    c = damped_liftoff(liftoff, 0.005)
    p = batch_parameters(c, 1)
    r = stability_analysis(c.structure, p)
    loop = open_loop(c.structure, p)
    sys = control.ss(loop.A[0], loop.B[0][:, None], loop.C[0][None, :], [[loop.D[0]]])
    # every crossing we report is a true crossing of the exact response
    for w, kind in ((r.margins.phase_margin_omega[0], "gain"), (r.margins.gain_margin_high_omega[0], "phase"),
                    (r.margins.gain_margin_low_omega[0], "phase")):
        g = direct_response(loop, [w])[0]
        if kind == "gain":
            assert abs(g) == pytest.approx(1.0, abs=1e-8)
        else:
            assert g.imag == pytest.approx(0.0, abs=1e-8 * abs(g)) and g.real < 0
    # python-control's own margins (it returns the smallest gain and phase margins)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(sys)
    assert abs(r.margins.phase_margin_deg[0]) == pytest.approx(abs(pm), rel=1e-5)
    candidates = [10 ** (r.margins.gain_margin_high_db[0] / 20), 10 ** (-r.margins.gain_margin_low_db[0] / 20)]
    assert min(candidates, key=lambda g: abs(np.log(g))) == pytest.approx(gm, rel=1e-5)


def test_nyquist_count_consistent_over_a_dispersed_batch(maxq, liftoff):
    rng = np.random.default_rng(7)
    for sc, name in ((maxq, "maxq"), (maxq, "maxq_drift"), (liftoff, None)):
        c = sc.condition(name)
        var = variates(sc.tolerances, c, sc.units)
        p = variates_to_parameters(c, var, draw(var, rng.random((400, len(var)))))
        r = stability_analysis(c.structure, p)
        assert np.all(r.nyquist_consistent)
        assert np.all(r.encirclements == r.closed_loop_rhp_roots - r.open_loop_rhp_poles)


def test_batch_equals_single_runs(maxq):
    c = maxq.condition("maxq_drift")
    var = variates(maxq.tolerances, c, maxq.units)
    p = variates_to_parameters(c, var, draw(var, np.random.default_rng(3).random((6, len(var)))))
    batch = stability_analysis(c.structure, p)
    for i in range(6):
        one = stability_analysis(c.structure, {k: v[i:i + 1] for k, v in p.items()})
        np.testing.assert_allclose(one.roots.values[0], batch.roots.values[i], rtol=1e-12)
        for f in ("phase_margin_deg", "gain_margin_low_db"):
            np.testing.assert_allclose(getattr(one.margins, f)[0], getattr(batch.margins, f)[i], rtol=1e-10)


def test_unstable_sample_is_flagged_with_finite_numbers(maxq):
    """A rate gain below the Routh limit of eq 9 (K_R/(1 + K_R K_I) < tau_c) is reported unstable, not NaN."""
    c = maxq.condition("maxq")
    p = batch_parameters(c, 2, {"autopilot.K_R": [0.31, 0.02]})
    r = stability_analysis(c.structure, p)
    assert r.stable.tolist() == [True, False]
    assert np.all(np.isfinite(r.roots.values))
    assert r.nyquist_consistent.all()


def test_loop_gain_from_modes_matches_state_space_off_the_axis(maxq):
    """At arbitrary s (not only j omega) the modal form equals C (sI - A)^-1 B + D."""
    c = maxq.condition("maxq_drift")
    p = batch_parameters(c, 1)
    loop = open_loop(c.structure, p)
    roots, _, wb, cv = closed_loop_modes(loop.closed_loop(), loop.layout, loop.B, loop.C)
    rho = modal_residues(wb, cv, loop.D)
    s = np.array([[0.3 + 2.0j, -0.5 + 0.7j, 5.0 - 1.0j]])
    poles = np.linalg.eigvals(loop.A)
    gh = loop_gain(s, roots.values, rho, loop.D, poles)
    A, B, C, D = loop.A[0], loop.B[0], loop.C[0], loop.D[0]
    exact = [C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D for z in s[0]]
    np.testing.assert_allclose(gh[0], exact, rtol=1e-10)

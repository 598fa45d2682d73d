"""The settled grid (dispersion.stability.bounds): no crossing, and on request no closer approach
to the zone, can hide between its frequencies (issue 20, point 2).

The independent reference is tests/stability/independent_margins.py (crossings from eigenvalue
problems of the state-space loop, refined on GH solved exactly). To show that the guarantee comes
from the bounds and not from a fine starting grid, the analysis here starts from a deliberately
coarse grid, 80 log-spaced frequencies from 1e-3 to 3,000 rad/s that know nothing of the
vehicle's roots; the same grid without the added frequencies misses margins by far more than
the tolerance, so the comparison can fail.
"""
import numpy as np
import pytest

from dispersion.stability import analysis, bounds
from dispersion.stability.frequency import _product_fallback
from dispersion.vehicle.assembly import open_loop

import independent_margins as im  # tests/stability, on the path pytest gives this file


N = 300
#: the issue's tolerances (see test_margins_independent.py)
TOL = {"gain_margin_low_db": 0.01, "gain_margin_high_db": 0.01, "phase_margin_deg": 0.01}


def coarse_grid(roots_cl, poles_ol, pairs=None):
    w = np.concatenate([[0.0], np.geomspace(1e-3, 3e3, 80)])
    return np.broadcast_to(w, (roots_cl.shape[0], w.size)).copy()


def unsettled_response(omega, roots, residues, d, poles, zone="eq79", zone_tolerance=None):
    """The coarse grid's response without the added frequencies."""
    sens = bounds.settled_grid(omega, roots, residues, d, zone)[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        gh = 1.0 / sens - 1.0
    return omega, _product_fallback(1j * omega, gh, roots, d, poles), None, None, np.zeros(len(omega), int)


@pytest.fixture(scope="module")
def samples():
    structure, p = im.dispersed_maxq_full(N, 5)
    return structure, p, im.reference_margins(open_loop(structure, p))


def _worst(res, ref):
    out = {}
    for name in TOL:
        a, b = getattr(res.margins, name), getattr(ref, name)
        assert np.array_equal(np.isfinite(a), np.isfinite(b)), name
        out[name] = float(np.nanmax(np.abs(a - b)))
    return out


def test_coarse_grid_settled_gives_every_margin(samples, monkeypatch):
    """300 dispersed maxq_full samples (seed 5) from the coarse grid: every gain and phase margin
    within the issue's 0.01 dB / 0.01 deg of the reference (measured: 2e-9), every interval
    settled, the Nyquist count consistent with the roots; unsettled, the same grid is off by
    more than 1 dB or 1 deg somewhere."""
    structure, p, ref = samples
    monkeypatch.setattr(analysis, "frequency_grid", coarse_grid)
    res = analysis.stability_analysis(structure, p)
    worst = _worst(res, ref)
    assert all(worst[k] <= TOL[k] for k in TOL), worst
    assert res.margins_settled.all()
    assert res.nyquist_consistent.all()
    monkeypatch.setattr(analysis, "settled_response", unsettled_response)
    bare = analysis.stability_analysis(structure, p)
    off = [np.nanmax(np.abs(getattr(bare.margins, k) - getattr(ref, k))) for k in TOL]
    assert max(off) > 1.0 or not all(np.array_equal(np.isfinite(getattr(bare.margins, k)), np.isfinite(getattr(ref, k)))
                                     for k in TOL), off


def test_closest_approach_settled_on_request(samples, monkeypatch):
    """From the coarse grid with ``zone_tolerance=1e-3``: the complex gain margin is never below
    the reference's minimum (it is the distance of a point on the curve; 1e-9 for rounding) and
    never more than the tolerance above it (measured: 5e-8, after the golden-section
    refinement). Without it, the coarse grid's closest approach is off by more than 1e-3."""
    structure, p, ref = samples
    monkeypatch.setattr(analysis, "frequency_grid", coarse_grid)
    res = analysis.stability_analysis(structure, p, zone_tolerance=1e-3)
    diff = res.complex_gain_margin - ref.complex_gain_margin
    assert diff.min() >= -1e-9 and diff.max() <= 1e-3, (diff.min(), diff.max())
    plain = analysis.stability_analysis(structure, p)
    assert np.max(plain.complex_gain_margin - ref.complex_gain_margin) > 1e-3


def test_interval_boxes_hold_the_sensitivity(samples):
    """Each grid interval's box (per-mode circle ranges summed) holds S = 1/(1 + GH) at 200
    points inside it, for 50 samples on the coarse grid; S from the plain modal sum in numpy."""
    structure, p, _ = samples
    sub = {k: v[:50] for k, v in p.items()}
    loop = open_loop(structure, sub)
    res = analysis.stability_analysis(structure, sub, keep_response=True)
    # the analysis's own (indented) roots and residues, through its public pieces
    from dispersion.stability.frequency import indent, modal_residues
    from dispersion.stability.roots import closed_loop_modes
    roots, _, wb, cv = closed_loop_modes(loop.closed_loop(), loop.layout, loop.B, loop.C)
    roots_i, _ = indent(roots.values, res.open_loop_poles)
    residues = modal_residues(wb, cv, loop.D)
    omega = coarse_grid(roots_i, None)
    t = np.linspace(0.0, 1.0, 202)[1:-1]
    for i in range(50):
        lr, li = roots_i[i].real.copy(), roots_i[i].imag.copy()
        rr, ri = residues[i].real.copy(), residues[i].imag.copy()
        ext = np.empty((lr.size, 7))
        bounds._circle_extremes(lr, li, rr, ri, ext)
        s0 = 1.0 / (1.0 + loop.D[i])
        boxes = bounds._grid_boxes(omega[i], lr, li, rr, ri, s0, ext, np.empty(omega.shape[1], complex))
        w = omega[i, :-1, None] + t * np.diff(omega[i])[:, None]
        s = s0 - np.sum(residues[i] / (1j * w[..., None] - roots_i[i]), axis=-1)
        assert np.all(s.real >= boxes[:, :1]) and np.all(s.real <= boxes[:, 1:2]), i
        assert np.all(s.imag >= boxes[:, 2:3]) and np.all(s.imag <= boxes[:, 3:4]), i


def test_zone_verdict_settled_by_default(samples, monkeypatch):
    """A zone scaled so that about half of the samples clear it (eq 79's form at +-2.7 dB /
    +-13.5 deg; the reference's distances come within 1.2e-4 of 1): from the coarse grid and
    without ``zone_tolerance``, every sample is on the reference's side of the zone's edge
    (distance >= 1 or < 1); the same grid unsettled puts 5 samples on the wrong side."""
    from dispersion.stability.zone import Ellipse

    structure, p, _ = samples
    zone = Ellipse.from_margins(2.7, 13.5)
    ref = im.reference_margins(open_loop(structure, p), ellipse=(zone.a, zone.b, zone.c))
    assert 0.2 < np.mean(ref.complex_gain_margin >= 1.0) < 0.8
    monkeypatch.setattr(analysis, "frequency_grid", coarse_grid)
    res = analysis.stability_analysis(structure, p, zone=zone)
    np.testing.assert_array_equal(res.complex_gain_margin >= 1.0, ref.complex_gain_margin >= 1.0)
    assert np.all(res.complex_gain_margin >= ref.complex_gain_margin - 1e-9)
    monkeypatch.setattr(analysis, "settled_response", unsettled_response)
    bare = analysis.stability_analysis(structure, p, zone=zone)
    assert np.sum((bare.complex_gain_margin >= 1.0) != (ref.complex_gain_margin >= 1.0)) > 0


def test_nyquist_count_sees_a_pair_of_crossings_either_side_of_the_origin_of_s():
    """A loop given by its modal form (four lightly damped closed-loop pairs and two real roots,
    three open-loop poles in the right half-plane), on the coarse grid: one grid interval holds
    a crossing of (-inf, -1) (S = -1.55 at 10.08 rad/s) and one of the positive real axis
    (S = +0.002 at 9.86), with no sign change of Im S at its ends. The count must still be
    N = Z - P (eq 76), with P from the roots of the numerator of S (the open-loop poles),
    computed apart from the project. (Found by an independent review; before the fix the
    interval was left unsplit and N came out -1 for Z - P = -3.)"""
    from dispersion.stability.margins import find_crossings, nyquist_encirclements

    s0 = 0.14477919387629667
    lam = np.array([-6.2791122930678997e-02 + 9.850339292457665j, -5.1615511471462547e-03 + 1.8719520904765337j,
                    -1.9766372254234291e-02 + 1.2961877634467551j])
    rho = np.array([-1.0864944820965422e-01 + 0.00891816141642091j, -4.8884298451180039e-03 + 0.00147542349215514j,
                    1.1161680830856039e-02 + 0.02899381981148259j])
    lam = np.concatenate([lam, lam.conj(), [-8.1426017272036063e+01, -1.2971483951471786e+01]])
    rho = np.concatenate([rho, rho.conj(), [1.1649291266656012e+02, 7.7191216033892331e+00]])
    num = s0 * np.poly(lam)                          # S = num / prod(s - lambda)
    for k in range(lam.size):
        num = np.polysub(num, rho[k] * np.poly(np.delete(lam, k)))
    poles = np.roots(num)
    Z, P = int(np.sum(lam.real > 0)), int(np.sum(poles.real > 0))
    assert (Z, P) == (0, 3)
    roots, res, pl, d = lam[None], rho[None], poles[None], np.array([1.0 / s0 - 1.0])
    grid = coarse_grid(roots, pl)
    w, gh, _, _, unsettled = bounds.settled_response(grid, roots, res, d, pl)
    count = nyquist_encirclements(find_crossings(w, gh, roots, res, d, pl, "phase"), gh[:, 0], gh[:, 1], 1)
    assert unsettled[0] == 0
    assert count[0] == Z - P


def test_campaigns_settle_the_closest_approach_on_request(tmp_path, monkeypatch):
    """``[campaign] zone_tolerance`` reaches every sample's analysis in a chunk: on the coarse
    grid, the 200 complex gain margins of a maxq_full campaign (seed 3) lie within [reference,
    reference + 1e-5] of the independent reference; the same campaign without the key is off by
    more than that (measured: 1.3e-4), so the key, not the grid, settles them. The definition
    records the key."""
    from dispersion.campaign import prepare_campaign
    from dispersion.campaign.chunk import chunk_table
    from dispersion.sampling.plan import draw_chunk

    monkeypatch.setattr(analysis, "frequency_grid", coarse_grid)
    base = (im.ROOT / "scenarios" / "maxq_full.toml").read_text()
    off = {}
    for key, tol in (("settled", "zone_tolerance = 1e-5\n"), ("plain", "")):
        path = tmp_path / f"{key}.toml"
        path.write_text(base + f'\n[campaign]\nsamples = 200\nseed = 3\nconditions = ["maxq"]\n{tol}')
        job, manifest = prepare_campaign(path, results=tmp_path / "results")
        assert manifest["definition"].get("zone_tolerance") == (1e-5 if tol else None)
        cgm = chunk_table(job, 0)[0].column("maxq.complex_gain_margin").to_numpy()
        d = draw_chunk(job.plan, 0, job.scenario.conditions)
        ref = im.reference_margins(open_loop(job.scenario.condition("maxq").structure, d.params["maxq"]))
        off[key] = cgm - ref.complex_gain_margin
    assert off["settled"].min() >= -1e-9 and off["settled"].max() <= 1e-5, off["settled"]
    assert off["plain"].max() > 1e-5


def test_the_scenario_states_the_zone_and_its_minimum(tmp_path):
    """``[criteria]`` shapes the zone every sample is judged by and the limit the summary uses:
    a +-3 dB, +-15 deg eq 79 ellipse and a minimum of 1.2; 100 maxq_full samples (seed 4) against
    the independent reference's distance to the same ellipse to 1e-5 (measured: 3.6e-6; the
    default refinement was within 4e-6 of it over 10,000 samples)."""
    from dispersion.campaign import prepare_campaign
    from dispersion.campaign.chunk import chunk_table
    from dispersion.sampling.plan import draw_chunk

    path = tmp_path / "zone.toml"
    path.write_text((im.ROOT / "scenarios" / "maxq_full.toml").read_text()
                    + '\n[criteria]\nphase_margin_deg = 20.0\n'
                      '[criteria.complex_gain_margin]\ngain_margin_db = 3.0\nphase_margin_deg = 15.0\nmin = 1.2\n'
                      '[campaign]\nsamples = 100\nseed = 4\nconditions = ["maxq"]\n')
    job, manifest = prepare_campaign(path, results=tmp_path / "results")
    assert manifest["limits"]["maxq.complex_gain_margin"] == {"min": 1.2}
    assert manifest["limits"]["maxq.phase_margin_deg"] == {"min": 20.0}
    cgm = chunk_table(job, 0)[0].column("maxq.complex_gain_margin").to_numpy()
    d = draw_chunk(job.plan, 0, job.scenario.conditions)
    ref = im.reference_margins(open_loop(job.scenario.condition("maxq").structure, d.params["maxq"]),
                               ellipse=(1.0 / 9.0, 0.0, 1.0 / 225.0))
    assert np.max(np.abs(cgm - ref.complex_gain_margin)) < 1e-5
    default = im.reference_margins(open_loop(job.scenario.condition("maxq").structure, d.params["maxq"]))
    assert np.min(np.abs(cgm - default.complex_gain_margin)) > 0.1       # not eq 79's +-6 dB, +-30 deg

"""Every margin of dispersed ``maxq_full`` samples against an independent reference (issue 20, point 2).

The reference is tests/stability/independent_margins.py: phase crossovers as the imaginary-axis
zeros of ``G(s) - G(-s)`` (Rosenbrock pencil), gain crossovers as the imaginary eigenvalues of the
Hamiltonian of ``|G(jw)| = 1``, each refined on GH solved exactly from the state-space; the
complex gain margin by a dense adaptive sweep zoomed on its minima. It shares nothing with the
project's frequency grid or crossing search, only the loop matrices of
:func:`dispersion.vehicle.assembly.open_loop` and the definitions of
dispersion/stability/margins.py.

Tolerances, the issue's: 0.01 dB on both gain margins, 0.01 deg on the phase margin. The
reference is good to about 1e-9 dB / 1e-9 deg (checked below; measured on 300 samples against
python-control's polynomial ``stability_margins`` to 1e-7 dB and 1.5e-10 deg, and against the
frequency-free Kronecker-sum gain sweep to 2e-12 dB), and where the project finds a crossing
it agrees with the reference to 1e-9 dB / 7e-9 deg (its regula falsi stops at 1e-10
relative), so the whole budget is for a crossing that is missed or mislocated: one missed
next to the slosh-three dipole moves the high-side margin by 0.1 to 0.27 dB, ten to
twenty-seven times the tolerance. For the complex gain margin (eq 79 zone, a distance that is
1 on the ellipse) the same budget carried into the zone's plane is the ellipse norm of a
(0.01 dB, 0.01 deg) offset, ``0.01 sqrt(a + |b| + c)`` = 0.0017: by the triangle inequality
of that norm, a closest approach located to within 0.01 dB and 0.01 deg changes the distance
by no more than that. A margin that does not exist is NaN in both.

Seed 1, with the code of d2b646b: of the first 1,000 samples (the default tests), sample
200's high-side margin is 0.112 dB too high, and 318 complex gain margins are more than
0.0017 above the closest approach (the minimum over the project's grid, not refined: up to
0.0073 too high); of 10,000 (``slow``), samples 200, 2243, 9617 and 9732 are 0.11 to 0.21 dB
too high, and 3,116 complex gain margins (up to 0.0096). The low-side and phase margins agree.
Since the closest approach is refined (golden section about each near-smallest grid minimum,
:func:`dispersion.stability.zone.complex_gain_margin`) and every grid interval that could hide a
crossing is split (:mod:`dispersion.stability.bounds`), all four margins of all 10,000 agree:
low side to 3.1e-10 dB, high side to 2.4e-9 dB, phase to 6.6e-9 deg, complex gain margin to
4e-6 (measured with the final code).
"""
import numpy as np
import pytest

from dispersion.stability.analysis import stability_analysis
from dispersion.vehicle.assembly import open_loop

import independent_margins as im  # tests/stability, on the path pytest gives this file


SEED = 1
TOL_DB = 0.01
TOL_DEG = 0.01
#: the ellipse norm of a (0.01 dB, 0.01 deg) offset in eq 79's zone
TOL_ZONE = TOL_DB * np.sqrt(im.EQ79[0] + abs(im.EQ79[1]) + im.EQ79[2])

MARGINS = {
    "gain_margin_low_db": (TOL_DB, "gain_margin_low_omega"),
    "gain_margin_high_db": (TOL_DB, "gain_margin_high_omega"),
    "phase_margin_deg": (TOL_DEG, "phase_margin_omega"),
}


def _project_and_reference(n, seed=SEED):
    structure, p = im.dispersed_maxq_full(n, seed)
    res = stability_analysis(structure, p)
    ref = im.reference_margins(open_loop(structure, p))
    return res, ref


def _disagreements(project, reference, tol):
    """Indices where the two differ by more than tol, or where exactly one is NaN/inf."""
    project, reference = np.asarray(project, float), np.asarray(reference, float)
    fin_p, fin_r = np.isfinite(project), np.isfinite(reference)
    with np.errstate(invalid="ignore"):
        off = fin_p & fin_r & ~(np.abs(project - reference) <= tol)
    return np.nonzero(off | (fin_p != fin_r))[0]


def _report(name, idx, project, reference, p_omega=None, r_omega=None, limit=40):
    lines = [f"{name}: {idx.size} of {np.size(project)} samples disagree with the reference (seed {SEED}):"]
    for i in idx[:limit]:
        line = (f"  sample {i}: project {project[i]!r}, reference {reference[i]!r}, "
                f"diff {project[i] - reference[i]:+.4g}")
        if p_omega is not None:
            line += f" (omega {p_omega[i]:.5f} vs {r_omega[i]:.5f} rad/s)"
        lines.append(line)
    return "\n".join(lines)


def _check_margin(res, ref, name):
    if name == "complex_gain_margin":
        proj, r = res.complex_gain_margin, ref.complex_gain_margin
        bad = _disagreements(proj, r, TOL_ZONE)
        assert bad.size == 0, _report(name, bad, proj, r, res.complex_gain_margin_omega, ref.complex_gain_margin_omega)
        return
    tol, omega = MARGINS[name]
    proj, r = getattr(res.margins, name), getattr(ref, name)
    bad = _disagreements(proj, r, tol)
    assert bad.size == 0, _report(name, bad, proj, r, getattr(res.margins, omega), getattr(ref, omega))


CASES = ["gain_margin_low_db", "gain_margin_high_db", "phase_margin_deg", "complex_gain_margin"]


@pytest.fixture(scope="module")
def thousand():
    return _project_and_reference(1_000)


@pytest.fixture(scope="module")
def ten_thousand():
    return _project_and_reference(10_000)


@pytest.mark.parametrize("name", CASES)
def test_every_margin_of_1000_samples_agrees_with_the_independent_reference(thousand, name):
    """1,000 dispersed maxq_full samples (seed 1): each margin within 0.01 dB / 0.01 deg (zone:
    0.0017) of the reference, NaN where the reference has none."""
    _check_margin(*thousand, name)


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_every_margin_of_10000_samples_agrees_with_the_independent_reference(ten_thousand, name):
    """The issue's test: 10,000 dispersed maxq_full samples (seed 1), same tolerances."""
    _check_margin(*ten_thousand, name)


# -- the reference itself ---------------------------------------------------------------------


def test_reference_is_self_consistent(thousand):
    """Every crossing is one, checked on an LU solve of (jw I - A) x = B for the first 50
    samples: ||GH| - 1| < 1e-10 at the gain crossovers, |Im GH|/|GH| < 1e-10 at the phase
    crossovers within 20 dB of |GH| = 1 (the ones a margin can come from) and < 1e-8 at all
    (at -40 to -90 dB, GH is a small difference of larger terms and both solves carry
    ~1e-9 relative rounding there). Every sign change of Im GH (Re GH < 0) and of ln|GH| on
    the reference's dense grid holds a refined crossing; every sample has the margins this
    vehicle has (low, high and phase); and the reference's distance from the zone is never
    above the project's by more than rounding (the project's value is the distance of a point
    on the same curve, so it cannot be below the minimum)."""
    res, ref = thousand
    batch = ref.batch
    ps, pw, pv = ref.phase_crossings
    gs, gw, gv = ref.gain_crossings
    sel = ps < 50
    lu = np.array([batch.gh_lu(s, w)[0] for s, w in zip(ps[sel], pw[sel])])
    sin = np.abs(lu.imag) / np.abs(lu)
    near = (np.abs(lu) > 0.1) & (np.abs(lu) < 10.0)
    assert np.max(sin[near]) < 1e-10
    assert np.max(sin) < 1e-8
    sel = gs < 50
    lu = np.array([batch.gh_lu(s, w)[0] for s, w in zip(gs[sel], gw[sel])])
    assert np.max(np.abs(np.abs(lu) - 1.0)) < 1e-10
    assert ref.unmatched_grid_crossings.sum() == 0
    for name in MARGINS:
        assert np.all(np.isfinite(getattr(ref, name))), name
    assert np.all(ref.complex_gain_margin <= res.complex_gain_margin + 1e-9)


def test_reference_agrees_with_python_control_and_the_gain_sweep():
    """python-control's ``stability_margins`` (polynomial method) on the first 60 samples and
    sample 200 (whose nearest phase crossing the project misses), and the frequency-free
    closed-loop gain sweep (Kronecker-sum pencil) on samples 0 and 200: the same margins to
    1e-6 dB / deg, and the sweep the same negative-real crossings one for one.
    (Measured on 300 samples: python-control within 9.5e-8 dB and 1.5e-10 deg; the sweep on
    153 within 2.3e-12 dB, and on 44 the same 198 crossings to 2.7e-11 relative in k; |1 + GH|
    minimised the reference's way within 1e-9 of python-control's stability margin; the
    complex gain margin on 30 within 3e-14 of a brute-force 300,000-point sweep refined by
    bounded Brent.)"""
    structure, p = im.dispersed_maxq_full(201, SEED)
    keep = np.r_[0:60, 200]
    p = {k: v[keep] for k, v in p.items()}
    loop = open_loop(structure, p)
    ref = im.reference_margins(loop, complex_margin=False)
    for i in range(keep.size):
        low, _, high, _, pm, _ = im.python_control_margins(loop.A[i], loop.B[i], loop.C[i], loop.D[i])
        for name, got in zip(MARGINS, (low, high, pm)):
            assert got == pytest.approx(getattr(ref, name)[i], abs=1e-6), (keep[i], name)
    for i in (0, keep.size - 1):
        low, _, high, _, found = im.gain_sweep_margins(loop.A[i], loop.B[i], loop.C[i], loop.D[i])
        assert low == pytest.approx(ref.gain_margin_low_db[i], abs=1e-6), keep[i]
        assert high == pytest.approx(ref.gain_margin_high_db[i], abs=1e-6), keep[i]
        # every negative-real crossing inside the gain window, one for one
        ps, pw, pv = ref.phase_crossings
        a = -pv.real[(ps == i) & (pv.real < 0)]
        a = a[(a > 1 / im.HUGE) & (a < im.HUGE)]
        k = np.array([g for g, _ in found if 1 / im.HUGE < g < im.HUGE])
        np.testing.assert_allclose(np.sort(1 / a), np.sort(k), rtol=1e-8)


def test_complex_gain_margin_reference_against_brute_force():
    """Two samples: the reference's closest approach against 300,000 points refined by Brent."""
    import scipy.optimize

    structure, p = im.dispersed_maxq_full(2, SEED)
    loop = open_loop(structure, p)
    batch = im.LoopBatch.from_loop(loop)
    ref = im.reference_margins(batch)
    w = np.unique(np.concatenate([np.geomspace(1e-3, 3e3, 100_000), np.linspace(0.01, 100, 200_000)]))
    for i in range(2):
        r = im.ellipse_distance(batch.gh(np.full(w.size, i), w))
        k = np.argmin(r)
        o = scipy.optimize.minimize_scalar(lambda x: float(im.ellipse_distance(batch.gh_lu(i, x)[0])),
                                           bounds=(w[k - 1], w[k + 1]), method="bounded", options={"xatol": 1e-12})
        assert ref.complex_gain_margin[i] == pytest.approx(min(o.fun, r[k]), abs=1e-9)


def test_reference_handles_feedthrough_and_poles_at_the_origin():
    """40 random 6-state loops (two lightly damped pairs, an integrator in every other one, a
    feedthrough D in most): the reference, python-control and the gain sweep give the same low,
    high and phase margins to 1e-6 (measured: 1.2e-9), NaN alike, crossings at omega = 0
    (GH(0) finite and negative) included."""
    rng = np.random.default_rng(3)
    N, n = 40, 6
    A = np.empty((N, n, n))
    B, C = rng.normal(size=(N, n)), rng.normal(size=(N, n))
    D = rng.normal(scale=0.5, size=N)
    D[::5] = 0.0
    for i in range(N):
        M = np.zeros((n, n))
        for j in (0, 2):
            s, w = -rng.uniform(0.01, 0.5), rng.uniform(0.5, 20)
            M[j:j + 2, j:j + 2] = [[s, w], [-w, s]]
        M[4, 4] = 0.0 if i % 2 else -rng.uniform(0.1, 3)
        M[5, 5] = -rng.uniform(0.1, 30)
        Q = rng.normal(size=(n, n))
        A[i] = Q @ M @ np.linalg.inv(Q)
    ref = im.reference_margins(im.LoopBatch(A, B, C, D), complex_margin=False)
    assert np.any(ref.gain_margin_low_omega == 0) and np.any(ref.gain_margin_high_omega == 0)
    for i in range(N):
        low, _, high, _, pm, _ = im.python_control_margins(A[i], B[i], C[i], D[i])
        s_low, _, s_high, _, _ = im.gain_sweep_margins(A[i], B[i], C[i], D[i])
        r = [ref.gain_margin_low_db[i], ref.gain_margin_high_db[i], ref.phase_margin_deg[i]]
        np.testing.assert_allclose([low, high, pm], r, atol=1e-6, err_msg=f"python-control, loop {i}")
        np.testing.assert_allclose([s_low, s_high], r[:2], atol=1e-6, err_msg=f"gain sweep, loop {i}")

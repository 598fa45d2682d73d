"""An independent reference for the gain, phase and complex gain margins of a batch of loops.

Nothing here uses the project's frequency grid, its closed-loop modal residues or its crossing
search. The loop is the plain state-space ``GH(s) = C (sI - A)^-1 B + D`` that
:func:`dispersion.vehicle.assembly.open_loop` assembles (loop broken at the error signal,
eq 195); each sample's matrices are balanced (a diagonal similarity from
``scipy.linalg.matrix_balance``, then B and C scaled to the same norm, GH unchanged). Every
crossing comes from an eigenvalue problem of the sample and is then refined on GH evaluated
exactly:

* Phase crossovers (GH real, omega > 0): the zeros on the imaginary axis of the odd function
  ``H(s) = G(s) - G(-s)`` (``H(jw) = 2j Im G(jw)``), realised as ``A_H = diag(A, -A)``,
  ``B_H = [B; B]``, ``C_H = [C, C]``, ``D_H = 0``: the finite generalised eigenvalues of the
  Rosenbrock pencil ``([[A_H, B_H], [C_H, 0]], diag(I, 0))`` (``scipy.linalg.eigvals(a, b)``).
* Gain crossovers (|GH| = 1): the zeros on the imaginary axis of ``G(s) G(-s) - 1``
  (Boyd-Balakrishnan): the eigenvalues of ``[[A, 0], [BC, -A]] - [B; BD] [DC, -C] / (D^2 - 1)``.
* Every eigenvalue ``lambda`` with Im > 0 and |Re| < 1e-3 |lambda| (a zero on the axis comes
  out with |Re| ~ 1e-13 |lambda|; a near-double one splits by ~1e-8) opens a window
  ``Im lambda +- max(8 |Re lambda|, 1e-8 |lambda|)``; every sign change of ``Im GH / |GH|``
  (resp. ``ln |GH|``) on 17 points of it is refined by Illinois regula falsi to 1e-15 relative
  frequency. An off-axis pair (a near tangency, or a decoupling zero of the non-minimal
  realisations: the integrator's pole at the origin, shared by A and -A) has no sign change
  and drops out by itself.
* "Exactly": ``(jw I - A) x = B`` solved through the complex Schur form ``A = U T U^H``
  (``scipy.linalg.schur``), ``GH = (C U) (jw I - T)^-1 (U^H B) + D`` by back substitution:
  unitary, hence as backward stable as an LU solve (they agree to ~1e-12 relative here), and
  cheap to vectorise over samples and frequencies.
* Complex gain margin: the distance from the zone ellipse ``a d^2 + b d phi + c phi^2`` (d, phi
  the gain [dB] and phase [deg] that take GH to -1, as dispersion.stability.zone defines them)
  minimised over omega > 0: a dense grid (600 log-spaced points from 1e-3 x the slowest to
  1e2 x the fastest pole, zero or closed-loop root, plus 21 points across +-10 half-bandwidths of
  every one of them, so that a lightly damped pole or dipole is resolved however narrow),
  evaluated by the open-loop partial fractions ``D + sum r_i/(s - p_i)``; every interval
  where the curve moves more than 0.02 in ellipse units and the distance could still beat the
  best is subdivided (to depth 8, 8 points a level); every local minimum within 0.05 of the
  best is then zoomed (8 rounds of 21 points) and GH evaluated exactly at the minimum.

Definitions follow dispersion/stability/margins.py: a negative-real-axis crossing at ``-a``
(omega > 0; omega = 0 too when GH(0) is finite and negative) is the loop-gain factor
``k = 1/a``; crossings with ``a`` outside ``(1e-6, 1e6)`` are the k -> 0 / inf limits of poles at
the origin and are excluded; the high-side margin is the smallest ``-20 log10 a`` over ``a < 1``,
the low-side the smallest ``20 log10 a`` over ``a > 1`` (both positive dB, NaN where none); the
phase margin is ``180 + arg GH`` wrapped to (-180, 180] at the gain crossover where it is
smallest in magnitude, signed.

Cross-checks of this reference (see tests/stability/test_margins_independent.py):
:func:`python_control_margins` (python-control's ``stability_margins``, its polynomial method
on the transfer function) and :func:`gain_sweep_margins`, the loop gains at which a closed-loop
root is on the imaginary axis found with no frequency at all: the real generalised eigenvalues
``kappa`` of the Kronecker-sum pencil ``(A (+) A, BC (+) BC)`` (``A - kappa BC`` has a root pair
+-jw only where its Kronecker sum with itself is singular), each followed by secant steps on the
real part of ``eig(A - kappa BC)`` to the gain where the root is on the axis,
``k = kappa / (1 - kappa D)``.
"""
import dataclasses
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg

ROOT = Path(__file__).resolve().parents[2]

#: same exclusion as dispersion.stability.margins.HUGE: crossings at |GH| >= HUGE or <= 1/HUGE
HUGE = 1e6
#: eq 79's +-6 dB / +-30 deg zone as (a, b, c) of a d^2 + b d phi + c phi^2 = 1
EQ79 = (1.0 / 36.0, 0.0, 1.0 / 900.0)
DB_PER_NEPER = 20.0 / np.log(10.0)
#: points per chunk of the flat exact evaluation (bounds memory at ~50 MB for 18 states)
_CHUNK = 8192


# ---------------------------------------------------------------------------------------------
# samples


def dispersed_maxq_full(n, seed, condition="maxq"):
    """``n`` dispersed samples of ``scenarios/maxq_full.toml`` as its campaign draws them.

    Returns
    -------
    structure, params
        The condition's structure and its SI parameters, each (n,).
    """
    from dispersion.sampling.plan import draw_chunk, sample_plan
    from dispersion.scenario.load import read_scenario

    sc = read_scenario(ROOT / "scenarios" / "maxq_full.toml")
    camp = dataclasses.replace(sc.campaign, flythrough=False)
    plan = dataclasses.replace(sample_plan(sc, camp, n, n, 0), seed=seed)
    d = draw_chunk(plan, 0, sc.conditions)
    return sc.condition(condition).structure, d.params[condition]


def balanced(A, B, C, D):
    """A diagonal similarity that balances A, then B and C scaled to the same norm (GH unchanged)."""
    A = np.asarray(A, float)
    _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    A = A * scale[None, :] / scale[:, None]
    B = np.asarray(B, float) / scale
    C = np.asarray(C, float) * scale
    nb, nc = np.linalg.norm(B), np.linalg.norm(C)
    k = np.sqrt(nc / nb) if nb > 0 and nc > 0 else 1.0
    return A, B * k, C / k, float(D)


def rosenbrock_zeros(A, B, C, D):
    """Invariant zeros of a SISO (A, B, C, D): finite eigenvalues of the Rosenbrock pencil."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n], M[n, :n], M[n, n] = A, B, C, D
    E = np.zeros_like(M)
    E[:n, :n] = np.eye(n)
    alpha, beta = scipy.linalg.eigvals(M, E, homogeneous_eigvals=True)
    fin = np.abs(beta) > 1e-12 * np.abs(alpha)
    return alpha[fin] / beta[fin]


# ---------------------------------------------------------------------------------------------
# the batch: per-sample eigenvalue problems, vectorised exact evaluation


class LoopBatch:
    """N loops ``GH(s) = C (sI - A)^-1 B + D``, balanced, with their Schur forms and candidates.

    Parameters
    ----------
    A, B, C, D : ndarray, (N, n, n), (N, n), (N, n), (N,)
    """

    def __init__(self, A, B, C, D):
        A, B, C, D = (np.asarray(x, float) for x in (A, B, C, D))
        N, n = B.shape
        self.N, self.n = N, n
        self.A = np.empty_like(A)
        self.B = np.empty_like(B)
        self.C = np.empty_like(C)
        self.D = D.copy()
        self.T = np.empty((N, n, n), complex)
        self.b = np.empty((N, n), complex)
        self.c = np.empty((N, n), complex)
        phase = []
        for i in range(N):
            a, b_, c_, _ = balanced(A[i], B[i], C[i], D[i])
            self.A[i], self.B[i], self.C[i] = a, b_, c_
            T, U = scipy.linalg.schur(a, output="complex")
            self.T[i], self.b[i], self.c[i] = T, U.conj().T @ b_, c_ @ U
            # phase crossovers: invariant zeros of H(s) = G(s) - G(-s)
            AH = np.zeros((2 * n, 2 * n))
            AH[:n, :n], AH[n:, n:] = a, -a
            phase.append(rosenbrock_zeros(AH, np.concatenate([b_, b_]), np.concatenate([c_, c_]), 0.0))
        self.poles = np.diagonal(self.T, axis1=1, axis2=2).copy()
        self.scale = 1.0 + np.max(np.abs(self.poles), axis=1)
        self.phase_candidates = phase
        # gain crossovers: zeros of G(s) G(-s) - 1, batched
        Z = np.zeros((N, n, n))
        BC = self.B[:, :, None] * self.C[:, None, :]
        As = np.block([[self.A, Z], [BC, -self.A]])
        Bs = np.concatenate([self.B, self.B * D[:, None]], axis=1)
        Cs = np.concatenate([D[:, None] * self.C, -self.C], axis=1)
        Ds = D * D - 1.0
        if np.any(np.abs(Ds) < 1e-12):
            raise ValueError("|D| = 1: the gain-crossover Hamiltonian is singular")
        gain = np.linalg.eigvals(As - Bs[:, :, None] * Cs[:, None, :] / Ds[:, None, None])
        self.gain_candidates = list(gain)
        # poles at the origin (then GH(0) is infinite)
        self.origin_pole = np.min(np.abs(self.poles), axis=1) <= 1e-9 * self.scale

    @classmethod
    def from_loop(cls, loop):
        return cls(loop.A, loop.B, loop.C, loop.D)

    # -- exact evaluation ---------------------------------------------------------------------

    def gh(self, idx, omega):
        """GH(j omega) of samples ``idx`` at ``omega`` (flat, same shape), exactly (Schur form)."""
        idx = np.asarray(idx, int).ravel()
        w = np.asarray(omega, float).ravel()
        out = np.empty(w.size, complex)
        n = self.n
        T = self.T
        for lo in range(0, w.size, _CHUNK):
            sl = slice(lo, lo + _CHUNK)
            k, s = idx[sl], 1j * w[sl]
            b = self.b[k]
            x = np.empty((k.size, n), complex)
            x[:, n - 1] = b[:, n - 1] / (s - T[k, n - 1, n - 1])
            for i in range(n - 2, -1, -1):
                r = b[:, i] + np.einsum("mj,mj->m", T[k, i, i + 1:], x[:, i + 1:])
                x[:, i] = r / (s - T[k, i, i])
            out[sl] = np.einsum("mj,mj->m", self.c[k], x) + self.D[k]
        return out.reshape(np.shape(omega))

    def gh_rows(self, rows, omega):
        """GH(j omega) with ``omega`` (R, K): row r holds frequencies of sample ``rows[r]``.

        The same back substitution as :meth:`gh`, each sample's Schur form read once per row
        rather than once per point.
        """
        rows = np.asarray(rows, int)
        W = np.asarray(omega, float)
        out = np.empty(W.shape, complex)
        n = self.n
        step = max(1, 2_000_000 // max(1, n * W.shape[1]))
        for lo in range(0, rows.size, step):
            sl = slice(lo, lo + step)
            k, s = rows[sl], 1j * W[sl]
            T, b = self.T[k], self.b[k]
            x = np.empty((k.size, n, W.shape[1]), complex)
            x[:, n - 1] = b[:, n - 1, None] / (s - T[:, n - 1, n - 1, None])
            for i in range(n - 2, -1, -1):
                r = b[:, i, None] + np.einsum("mj,mjk->mk", T[:, i, i + 1:], x[:, i + 1:])
                x[:, i] = r / (s - T[:, i, i, None])
            out[sl] = np.einsum("mj,mjk->mk", self.c[k], x) + self.D[k, None]
        return out

    def gh_lu(self, i, omega):
        """GH(j omega) of sample ``i`` by an LU solve of ``(jw I - A) x = B`` per frequency."""
        w = np.atleast_1d(np.asarray(omega, float))
        M = 1j * w[:, None, None] * np.eye(self.n) - self.A[i]
        x = np.linalg.solve(M, np.broadcast_to(self.B[i].astype(complex), (w.size, self.n))[..., None])[..., 0]
        return x @ self.C[i] + self.D[i]

    def gh0(self):
        """GH(0) per sample, inf where a pole is at the origin."""
        out = np.full(self.N, np.inf + 0j)
        for i in np.nonzero(~self.origin_pole)[0]:
            out[i] = self.D[i] - self.C[i] @ np.linalg.solve(self.A[i], self.B[i])
        return out


def illinois(fun, a, b, fa, fb, rtol=1e-15, iterations=200):
    """Roots of ``fun`` in the brackets [a, b] (a sign change each), Illinois regula falsi, vectorised.

    ``fun(active_indices, x)``. Stops where a bracket is below ``rtol`` relative or a value is
    exactly zero; returns the end with the smaller |f|.
    """
    a, b, fa, fb = (np.array(x, float) for x in (a, b, fa, fb))
    side = np.zeros(a.size, int)
    act = np.arange(a.size)
    for _ in range(iterations):
        act = act[(b[act] - a[act]) > 2 * rtol * np.abs(b[act])]
        if act.size == 0:
            break
        A_, B_, FA, FB = a[act], b[act], fa[act], fb[act]
        x = (A_ * FB - B_ * FA) / (FB - FA)
        bad = ~((x > A_) & (x < B_))
        x[bad] = 0.5 * (A_[bad] + B_[bad])
        fx = fun(act, x)
        zero = fx == 0
        right = np.sign(fx) == np.sign(FA)          # the root is in [x, b]
        s = side[act]
        FB = np.where(right & (s == 1), 0.5 * FB, FB)
        FA = np.where(~right & (s == -1), 0.5 * FA, FA)
        a[act] = np.where(right | zero, x, A_)
        fa[act] = np.where(right | zero, fx, FA)
        b[act] = np.where(right & ~zero, B_, x)
        fb[act] = np.where(right & ~zero, FB, fx)
        side[act] = np.where(right, 1, -1)
    return np.where(np.abs(fa) <= np.abs(fb), a, b)


def _phase_quantity(z):
    return z.imag / np.abs(z)


def _gain_quantity(z):
    return np.log(np.abs(z))


def _padded(groups, fill):
    """Ragged per-sample lists as an (N, P) array padded with ``fill``, and its mask."""
    P = max([len(g) for g in groups] + [1])
    out = np.full((len(groups), P), fill, dtype=np.result_type(*[np.asarray(g).dtype for g in groups], type(fill)))
    mask = np.zeros((len(groups), P), bool)
    for i, g in enumerate(groups):
        out[i, :len(g)] = g
        mask[i, :len(g)] = True
    return out, mask


def refine_crossings(batch, candidates, quantity, points=17):
    """Crossings of ``quantity(GH(j w)) = 0`` of every sample near its eigenvalue candidates.

    Returns
    -------
    sample, omega : ndarray
        Flat, sorted by sample then omega, duplicates (1e-12 relative) removed.
    """
    kept = []
    for i, c in enumerate(candidates):
        c = np.asarray(c)
        kept.append(c[(c.imag > 1e-9 * batch.scale[i]) & (np.abs(c.real) < 1e-3 * np.abs(c))])
    lam, mask = _padded(kept, 1j)                      # padding: a window around omega = 1
    N, P = lam.shape
    h = np.maximum(8.0 * np.abs(lam.real), 1e-8 * np.abs(lam))
    grid = lam.imag[..., None] + h[..., None] * np.linspace(-1.0, 1.0, points)      # (N, P, points)
    q = quantity(batch.gh_rows(np.arange(N), grid.reshape(N, -1))).reshape(grid.shape)
    q = np.where(mask[..., None], q, 1.0)
    sgn = np.sign(q)
    i_, p_, c_ = np.nonzero(sgn[..., :-1] * sgn[..., 1:] < 0)
    z_i, z_p, z_c = np.nonzero(q == 0)
    s_out, w_out = [z_i], [grid[z_i, z_p, z_c]]
    if i_.size:
        # brackets laid out per sample (N, Bmax) so each iteration evaluates row-wise
        per = np.bincount(i_, minlength=N)
        Bmax = per.max()
        slot = np.arange(i_.size) - np.repeat(np.cumsum(per) - per, per)
        X = np.ones((N, Bmax))

        def fun(act, x):                               # only the rows with a bracket still open
            X[i_[act], slot[act]] = x
            rows, inv = np.unique(i_[act], return_inverse=True)
            return quantity(batch.gh_rows(rows, X[rows]))[inv, slot[act]]

        a, b = grid[i_, p_, c_], grid[i_, p_, c_ + 1]
        X[i_, slot] = a
        w = illinois(fun, a, b, q[i_, p_, c_], q[i_, p_, c_ + 1])
        s_out.append(i_)
        w_out.append(w)
    s_out, w_out = np.concatenate(s_out), np.concatenate(w_out)
    order = np.lexsort((w_out, s_out))
    s_out, w_out = s_out[order], w_out[order]
    if w_out.size > 1:
        dup = (s_out[1:] == s_out[:-1]) & (np.diff(w_out) <= 1e-12 * w_out[1:])
        keep = np.concatenate([[True], ~dup])
        s_out, w_out = s_out[keep], w_out[keep]
    return s_out, w_out


# ---------------------------------------------------------------------------------------------
# margins from crossings


def gain_margins_from(a, w):
    """Low / high margins [dB] and their omega from negative-real crossings at -a (one sample)."""
    a, w = np.asarray(a, float), np.asarray(w, float)
    ok = (a > 1.0 / HUGE) & (a < HUGE)
    a, w = a[ok], w[ok]
    db = 20.0 * np.log10(a)
    out = []
    for sel, key in ((a > 1.0, db), (a < 1.0, -db)):
        if np.any(sel):
            i = np.argmin(np.where(sel, key, np.inf))
            out += [float(key[i]), float(w[i])]
        else:
            out += [np.nan, np.nan]
    return out


def phase_margin_from(gh, w):
    """Signed phase margin [deg] of smallest magnitude and its omega from gain crossovers."""
    if len(gh) == 0:
        return np.nan, np.nan
    pm = np.degrees(np.angle(-np.asarray(gh)))            # 180 + arg GH in (-180, 180]
    i = np.argmin(np.abs(pm))
    return float(pm[i]), float(w[i])


@dataclass
class ReferenceMargins:
    """Per-sample reference margins, (N,) each; NaN where a margin does not exist."""

    gain_margin_low_db: np.ndarray
    gain_margin_low_omega: np.ndarray
    gain_margin_high_db: np.ndarray
    gain_margin_high_omega: np.ndarray
    phase_margin_deg: np.ndarray
    phase_margin_omega: np.ndarray
    complex_gain_margin: np.ndarray
    complex_gain_margin_omega: np.ndarray
    phase_crossings: tuple             # (sample, omega, GH) flat: every crossing of the real axis
    gain_crossings: tuple              # (sample, omega, GH) flat: every |GH| = 1
    unmatched_grid_crossings: np.ndarray   # (N,) sign changes on the dense grid with no refined crossing
    batch: object = None                   # the LoopBatch


def reference_margins(loop, complex_margin=True, ellipse=EQ79):
    """Reference margins of every sample of a batched ``Loop`` (or a :class:`LoopBatch`)."""
    batch = loop if isinstance(loop, LoopBatch) else LoopBatch.from_loop(loop)
    N = batch.N
    ps, pw = refine_crossings(batch, batch.phase_candidates, _phase_quantity)
    gs, gw = refine_crossings(batch, batch.gain_candidates, _gain_quantity)
    pv, gv = batch.gh(ps, pw), batch.gh(gs, gw)
    gh0 = batch.gh0()
    out = {f: np.full(N, np.nan) for f in ("gain_margin_low_db", "gain_margin_low_omega", "gain_margin_high_db",
                                           "gain_margin_high_omega", "phase_margin_deg", "phase_margin_omega",
                                           "complex_gain_margin", "complex_gain_margin_omega")}
    p_start = np.searchsorted(ps, np.arange(N + 1))
    g_start = np.searchsorted(gs, np.arange(N + 1))
    for i in range(N):
        v, w = pv[p_start[i]:p_start[i + 1]], pw[p_start[i]:p_start[i + 1]]
        neg = v.real < 0
        a, ww = -v.real[neg], w[neg]
        if np.isfinite(gh0[i]) and gh0[i].real < 0 and gh0[i].imag == 0:
            a, ww = np.append(a, -gh0[i].real), np.append(ww, 0.0)
        (out["gain_margin_low_db"][i], out["gain_margin_low_omega"][i],
         out["gain_margin_high_db"][i], out["gain_margin_high_omega"][i]) = gain_margins_from(a, ww)
        out["phase_margin_deg"][i], out["phase_margin_omega"][i] = phase_margin_from(
            gv[g_start[i]:g_start[i + 1]], gw[g_start[i]:g_start[i + 1]])
    unmatched = np.zeros(N, int)
    if complex_margin:
        cgm, cgw, unmatched = _complex_gain_margin(batch, ellipse, (ps, pw), (gs, gw))
        out["complex_gain_margin"], out["complex_gain_margin_omega"] = cgm, cgw
    return ReferenceMargins(**out, phase_crossings=(ps, pw, pv), gain_crossings=(gs, gw, gv),
                            unmatched_grid_crossings=unmatched, batch=batch)


# ---------------------------------------------------------------------------------------------
# complex gain margin


def ellipse_distance(gh, ellipse=EQ79):
    """Normalised distance of (gain [dB], phase [deg]) that take GH to -1 from the zone (1 on it)."""
    a, b, c = ellipse
    z = -1.0 / np.asarray(gh)
    d = DB_PER_NEPER * np.log(np.abs(z))
    phi = np.degrees(np.angle(z))
    return np.sqrt(np.maximum(a * d * d + b * d * phi + c * phi * phi, 0.0))


def _ellipse_step(g1, g2, ellipse):
    """Ellipse-norm length of the step between two responses (phase step wrapped)."""
    a, b, c = ellipse
    d = DB_PER_NEPER * (np.log(np.abs(g2)) - np.log(np.abs(g1)))
    phi = np.degrees(np.angle(g2 / g1))
    return np.sqrt(np.maximum(a * d * d + b * d * phi + c * phi * phi, 0.0))


def sensitivity_metric(gh):
    """|1 + GH|, the distance of the Nyquist curve from -1 (python-control's stability margin)."""
    return np.abs(1.0 + np.asarray(gh))


def _complex_gain_margin(batch, ellipse, phase, gain, base_points=600, step=0.02, depth=8, sub=8):
    """Dense, adaptive, then zoomed minimum of the ellipse distance; also a check of the crossings.

    ``ellipse`` may also be :func:`sensitivity_metric` (a cross-check against python-control):
    then the steps are measured as |GH2 - GH1|.
    """
    if callable(ellipse):
        metric = ellipse
        _step = lambda g1, g2: np.abs(g2 - g1)         # noqa: E731
    else:
        metric = lambda g: ellipse_distance(g, ellipse)  # noqa: E731
        _step = lambda g1, g2: _ellipse_step(g1, g2, ellipse)  # noqa: E731
    N, n = batch.N, batch.n
    # open-loop partial fractions (eigenvectors of A) and closed-loop roots, batched
    poles, V = np.linalg.eig(batch.A)
    res = np.einsum("nj,njk->nk", batch.C, V) * np.linalg.solve(V, batch.B[..., None].astype(complex))[..., 0]
    cl = np.linalg.eigvals(batch.A - batch.B[:, :, None] * (batch.C / (1.0 + batch.D)[:, None])[:, None, :])
    feats = []
    for i in range(N):
        a, b_, c_, d_ = batch.A[i], batch.B[i], batch.C[i], batch.D[i]
        f = np.concatenate([poles[i], cl[i], rosenbrock_zeros(a, b_, c_, d_)])
        m = np.abs(f)
        feats.append(f[(m > 1e-9 * batch.scale[i]) & (m < 1e6 * batch.scale[i])])
    t = np.linspace(-10.0, 10.0, 21)
    width = max(np.sum(f.imag > 0) for f in feats) * t.size + base_points
    W = np.empty((N, width))
    for i, f in enumerate(feats):
        m = np.abs(f)
        base = np.geomspace(1e-3 * m.min(), 1e2 * m.max(), base_points)
        up = f[f.imag > 0]
        sig = np.maximum(np.abs(up.real), 1e-6 * np.abs(up))
        loc = (up.imag[:, None] + sig[:, None] * t).ravel()
        loc = np.abs(loc[loc != 0])
        row = np.concatenate([base, loc])
        W[i] = np.sort(np.concatenate([row, np.full(width - row.size, row.max())]))

    def fast(k, w):                                    # partial fractions at omega w of samples k
        k = np.broadcast_to(k, w.shape)
        out = np.broadcast_to(batch.D[k], w.shape).astype(complex)
        s = 1j * w
        for j in range(n):
            out += res[k, j] / (s - poles[k, j])
        return out

    # the regular grid, per sample
    rows = np.broadcast_to(np.arange(N)[:, None], W.shape)
    G = np.empty(W.shape, complex)
    for lo in range(0, N, 256):
        sl = slice(lo, lo + 256)
        G[sl] = batch.D[sl, None]
        for j in range(n):
            G[sl] += res[sl, j, None] / (1j * W[sl] - poles[sl, j, None])
    rho = metric(G)
    best = rho.min(axis=1)
    # flat lists of all points: sample, omega, GH
    S, Wf, Gf = [rows.ravel()], [W.ravel()], [G.ravel()]
    # adaptive subdivision of intervals that move too far and could beat the best
    st = _step(G[:, :-1], G[:, 1:])
    need = (st > step) & (np.minimum(rho[:, :-1], rho[:, 1:]) - st < best[:, None])
    r, c = np.nonzero(need)
    lo_w, hi_w, lo_g, hi_g = W[r, c], W[r, c + 1], G[r, c], G[r, c + 1]
    u = np.arange(1, sub + 1) / (sub + 1)
    for _ in range(depth):
        if r.size == 0:
            break
        x = lo_w[:, None] + (hi_w - lo_w)[:, None] * u
        kk = np.broadcast_to(r[:, None], x.shape)
        g = fast(kk, x)
        S.append(kk.ravel()), Wf.append(x.ravel()), Gf.append(g.ravel())
        rr = metric(g)
        np.minimum.at(best, r, rr.min(axis=1))
        ww = np.concatenate([lo_w[:, None], x, hi_w[:, None]], axis=1)
        gg = np.concatenate([lo_g[:, None], g, hi_g[:, None]], axis=1)
        rh = metric(gg)
        st = _step(gg[:, :-1], gg[:, 1:])
        need = (st > step) & (np.minimum(rh[:, :-1], rh[:, 1:]) - st < best[r][:, None])
        a_, b_ = np.nonzero(need)
        r, lo_w, hi_w, lo_g, hi_g = r[a_], ww[a_, b_], ww[a_, b_ + 1], gg[a_, b_], gg[a_, b_ + 1]
    S, Wf, Gf = np.concatenate(S), np.concatenate(Wf), np.concatenate(Gf)
    order = np.lexsort((Wf, S))
    S, Wf, Gf = S[order], Wf[order], Gf[order]
    keep = np.concatenate([[True], (S[1:] != S[:-1]) | (Wf[1:] != Wf[:-1])])
    S, Wf, Gf = S[keep], Wf[keep], Gf[keep]
    R = metric(Gf)
    best = np.full(N, np.inf)
    np.minimum.at(best, S, R)
    same_prev = np.concatenate([[False], S[1:] == S[:-1]])
    same_next = np.concatenate([S[1:] == S[:-1], [False]])
    Rp = np.concatenate([[np.inf], R[:-1]])
    Rn = np.concatenate([R[1:], [np.inf]])
    is_min = ((R <= Rp) & (R <= Rn) & (R < best[S] + 0.05)) | (R == best[S])   # the grid's best always
    j = np.nonzero(is_min)[0]
    # zoom each local minimum (8 rounds of 21 points on the partial fractions), then GH exactly there
    k = S[j]
    lo = np.where(same_prev[j], Wf[j - 1], Wf[j])
    hi = np.where(same_next[j], Wf[np.minimum(j + 1, Wf.size - 1)], Wf[j])
    tz = np.linspace(0.0, 1.0, 21)
    ar = np.arange(k.size)
    for _ in range(8):
        x = lo[:, None] + (hi - lo)[:, None] * tz
        rz = metric(fast(k[:, None], x))
        m = np.argmin(rz, axis=1)
        lo, hi = x[ar, np.maximum(m - 1, 0)], x[ar, np.minimum(m + 1, tz.size - 1)]
    wmin = x[ar, m]
    val = metric(batch.gh(k, wmin))
    out = np.full(N, np.inf)
    outw = np.full(N, np.nan)
    order = np.argsort(-val)                            # smallest last, so it wins the scatter
    out_k, out_v, out_w = k[order], val[order], wmin[order]
    np.minimum.at(out, out_k, out_v)
    hit = out_v == out[out_k]
    outw[out_k[hit]] = out_w[hit]
    # a check of the eigenvalue-based crossings: every sign change on the dense grid must hold one
    unmatched = np.zeros(N, int)
    for (cs, cw), quantity, real_neg in ((phase, _phase_quantity, True), (gain, _gain_quantity, False)):
        q = quantity(Gf)
        ch = same_next & (np.sign(q) * np.sign(np.concatenate([q[1:], [1.0]])) < 0)
        if real_neg:
            ch &= (Gf.real < 0) | (np.concatenate([Gf.real[1:], [1.0]]) < 0)
        i0 = np.nonzero(ch)[0]
        a_w, b_w, s_ = Wf[i0], Wf[i0 + 1], S[i0]
        # refined crossings of that sample inside [a_w, b_w] (rounding slack 1e-9 relative)
        start = np.searchsorted(cs, np.arange(N + 1))
        for i in np.unique(s_):
            sel = s_ == i
            seg = cw[start[i]:start[i + 1]]
            inside = (np.searchsorted(seg, b_w[sel] * (1 + 1e-9), "right")
                      - np.searchsorted(seg, a_w[sel] * (1 - 1e-9), "left"))
            unmatched[i] += np.sum(inside == 0)
    return out, outw, unmatched


# ---------------------------------------------------------------------------------------------
# cross-checks of the reference itself


def python_control_margins(A, B, C, D):
    """Margins by the same definitions from python-control's ``stability_margins(returnall=True)``.

    Returns (low_db, low_w, high_db, high_w, pm_deg, pm_w).
    """
    import control

    sys_ = control.ss(A, np.asarray(B)[:, None], np.asarray(C)[None, :], [[D]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, wpc, wgc, _ = control.stability_margins(sys_, returnall=True)
    gm, pm, wpc, wgc = (np.asarray(x, float) for x in (gm, pm, wpc, wgc))
    # omega = 0 is among python-control's phase crossovers (Im GH(jw) is odd in w); with a pole
    # at the origin its GM is 0 (a = inf), which the |GH| window drops
    with np.errstate(divide="ignore"):
        low, wl, high, wh = gain_margins_from(1.0 / gm, wpc)
    # python-control: PM = mod(arg GH, 360) - 180 in [-180, 180)
    pmw = (pm + 180.0) % 360.0 - 180.0
    if pmw.size:
        i = np.argmin(np.abs(pmw))
        pm_, wpm = float(pmw[i]), float(wgc[i])
    else:
        pm_, wpm = np.nan, np.nan
    return low, wl, high, wh, pm_, wpm


def gain_sweep_margins(A, B, C, D, axis_tol=1e-10):
    """Gain margins from the loop gains at which a closed-loop root is on the jw axis, no frequency.

    The real generalised eigenvalues ``kappa`` of ``(A (+) A, BC (+) BC)`` (Kronecker sums) are
    the gains at which ``A - kappa BC`` has two roots summing to zero. Each is followed by
    secant steps on the real part of the root of ``eig(A - kappa BC)`` nearest the axis (Im > 0)
    and kept if that root ends within ``axis_tol |s|`` of the axis (a +-x real pair never does).
    A real root through the origin (GH(0) = -1/k finite) is where ``A - kappa BC`` is singular:
    the finite real eigenvalues of the pencil ``(A, BC)``, omega = 0.
    ``k = kappa / (1 - kappa D)`` is the gain on GH. Returns (low_db, low_w, high_db, high_w) by
    the margins' definitions (k > 0 only: the negative real axis) and the list of (k, omega).
    """
    A_, B_, C_, D_ = balanced(A, B, C, D)
    n = A_.shape[0]
    I = np.eye(n)
    BC = np.outer(B_, C_)
    KA = np.kron(A_, I) + np.kron(I, A_)
    KB = np.kron(BC, I) + np.kron(I, BC)
    alpha, beta = scipy.linalg.eigvals(KA, KB, homogeneous_eigvals=True)
    fin = np.abs(beta) > 1e-10 * np.abs(alpha)
    kap = alpha[fin] / beta[fin]
    kap = kap[np.abs(kap.imag) <= 1e-5 * np.abs(kap)].real
    kap = np.unique(kap[kap != 0])
    big = 1.0 + np.max(np.abs(np.linalg.eigvals(A_)))
    found = []

    def axis_root(k, near=None):
        lam = np.linalg.eigvals(A_ - k * BC)
        lam = lam[lam.imag > 1e-9 * big]
        if lam.size == 0:
            return None
        i = np.argmin(np.abs(lam.real) / np.abs(lam)) if near is None else np.argmin(np.abs(lam - near))
        return lam[i]

    for k in kap:
        z = axis_root(k)
        if z is None or abs(z.real) > 1e-4 * abs(z):
            continue
        k0, z0 = k, z
        k1 = k * (1 + 1e-7)
        z1 = axis_root(k1, z0)
        for _ in range(30):
            if z1 is None or z1.real == z0.real:
                break
            k2 = k1 - z1.real * (k1 - k0) / (z1.real - z0.real)
            k0, z0, k1 = k1, z1, k2
            z1 = axis_root(k1, z0)
            if z1 is not None and abs(z1.real) <= 1e-13 * abs(z1):
                break
        if z1 is not None and abs(z1.real) <= axis_tol * abs(z1):
            found.append((k1 / (1.0 - k1 * D_), abs(z1.imag)))
    # a real root through the origin: A - kappa BC singular, the finite real eigenvalues of (A, BC)
    alpha, beta = scipy.linalg.eigvals(A_, BC, homogeneous_eigvals=True)
    fin = np.abs(beta) > 1e-10 * np.abs(alpha)
    k0 = alpha[fin] / beta[fin]
    for k in k0[np.abs(k0.imag) <= 1e-9 * np.abs(k0)].real:
        if k != 0:
            found.append((k / (1.0 - k * D_), 0.0))
    uniq = []                                           # each kappa comes twice in A (+) A
    for g, w in sorted(found):
        if not uniq or abs(g - uniq[-1][0]) > 1e-9 * abs(g) or abs(w - uniq[-1][1]) > 1e-9 * w:
            uniq.append((g, w))
    ks = np.array([u[0] for u in uniq])
    ws = np.array([u[1] for u in uniq])
    pos = ks > 0 if ks.size else np.zeros(0, bool)
    return (*gain_margins_from(1.0 / ks[pos], ws[pos]), uniq)

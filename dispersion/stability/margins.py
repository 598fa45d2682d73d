"""Gain and phase margins and the Nyquist count from the open-loop response.

Definitions (section 4.2.3.3.2, Figure 10): a crossing of the negative real
axis at GH = -a marks the loop-gain factor k = 1/a at which a closed-loop
root reaches the jw axis. The high-side gain margin is the nearest such
factor above 1, the low-side margin the nearest below 1 (a conditionally
stable vehicle goes unstable when the gain drops); both are reported as
positive dB. The phase margin is 180 deg + arg GH at a gain crossover
|GH| = 1, the smallest in magnitude, signed (positive: lag to spare).
"""
from dataclasses import dataclass

import numpy as np

from dispersion.stability.frequency import loop_gain

#: crossings with |GH| above this are the k -> 0 limit of poles at the origin
HUGE = 1e6


@dataclass
class Crossings:
    """Refined crossings of a batch: flat arrays with the sample index."""

    sample: np.ndarray       # (M,) int
    omega: np.ndarray        # (M,) [rad/s]
    value: np.ndarray        # (M,) complex GH at the crossing
    direction: np.ndarray    # (M,) +1 where the crossing quantity increases with omega


def _refine(row, lo, hi, f_lo, f_hi, fun, iterations=40):
    """Illinois regula falsi on brackets [lo, hi], vectorised over brackets."""
    for _ in range(iterations):
        x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        x = np.where(np.isfinite(x) & (x > lo) & (x < hi), x, 0.5 * (lo + hi))
        fx = fun(row, x)
        left = np.sign(fx) == np.sign(f_lo)
        lo, f_lo, f_hi = np.where(left, x, lo), np.where(left, fx, f_lo), np.where(left, 0.5 * f_hi, f_hi)
        hi, f_hi, f_lo = np.where(left, hi, x), np.where(left, f_hi, fx), np.where(left, f_lo, 0.5 * f_lo)
        if np.all(hi - lo <= 1e-12 * hi):
            break
    return 0.5 * (lo + hi)


def find_crossings(omega, gh, roots_cl, poles_ol, d, kind):
    """Crossings of the sampled response, refined to machine precision.

    Parameters
    ----------
    omega : ndarray, (N, K)
    gh : ndarray, complex, (N, K)
        GH(j omega) on ``omega``.
    roots_cl, poles_ol, d
        As for :func:`~dispersion.stability.frequency.loop_gain`.
    kind : {"phase", "gain"}
        ``"phase"``: GH crosses the negative real axis (sin arg GH = 0 with
        Re GH < 0); ``"gain"``: |GH| crosses 1.

    Returns
    -------
    Crossings
    """
    def quantity(z):
        return z.imag / np.abs(z) if kind == "phase" else np.log(np.abs(z))

    f = quantity(gh)
    # omega = 0 is a crossing of its own (see nyquist_encirclements), not a bracket
    change = (np.sign(f[:, :-1]) * np.sign(f[:, 1:]) < 0) & (omega[:, 1:] > omega[:, :-1]) & (omega[:, :-1] > 0)
    if kind == "phase":
        change &= (gh.real[:, :-1] < 0) | (gh.real[:, 1:] < 0)
    row, j = np.nonzero(change)

    def fun(r, x):
        return quantity(loop_gain(1j * x[:, None], roots_cl[r], poles_ol[r], d[r])[:, 0])

    w = _refine(row, omega[row, j], omega[row, j + 1], f[row, j], f[row, j + 1], fun)
    value = loop_gain(1j * w[:, None], roots_cl[row], poles_ol[row], d[row])[:, 0]
    keep = value.real < 0 if kind == "phase" else np.ones(len(w), bool)
    direction = np.sign(f[row, j + 1] - f[row, j]).astype(int)
    return Crossings(row[keep], w[keep], value[keep], direction[keep])


@dataclass
class Margins:
    """Stability margins of a batch; NaN where the margin does not exist.

    Attributes
    ----------
    gain_margin_low_db, gain_margin_high_db : ndarray, (N,)
        Gain reduction / increase to marginal stability [dB], both >= 0.
    gain_margin_low_omega, gain_margin_high_omega : ndarray, (N,)
        Phase-crossover frequencies where they occur [rad/s].
    phase_margin_deg : ndarray, (N,)
        Signed phase margin of smallest magnitude [deg].
    phase_margin_omega : ndarray, (N,)
        Its gain-crossover frequency [rad/s].
    """

    gain_margin_low_db: np.ndarray
    gain_margin_low_omega: np.ndarray
    gain_margin_high_db: np.ndarray
    gain_margin_high_omega: np.ndarray
    phase_margin_deg: np.ndarray
    phase_margin_omega: np.ndarray


def _nearest(sample, key, omega, mask, n):
    """Per sample, the smallest ``key`` among masked crossings and its omega."""
    best = np.full(n, np.inf)
    np.minimum.at(best, sample[mask], key[mask])
    hit = mask & (key == best[sample])
    w = np.full(n, np.nan)
    w[sample[hit]] = omega[hit]
    best[~np.isfinite(best)] = np.nan
    return best, w


def stability_margins(phase, gain, gh0, n):
    """Gain and phase margins from refined crossings.

    Parameters
    ----------
    phase, gain : Crossings
        Phase and gain crossovers (:func:`find_crossings`).
    gh0 : ndarray, complex, (N,)
        GH at omega = 0 (finite after indentation); counted as a crossing when
        it is negative real and not at infinity.
    n : int
        Batch size N.

    Returns
    -------
    Margins
    """
    a = np.concatenate([-phase.value.real, -gh0.real])
    w = np.concatenate([phase.omega, np.zeros(n)])
    sample = np.concatenate([phase.sample, np.arange(n)])
    valid = np.concatenate([np.ones(len(phase.omega), bool), gh0.real < 0]) & (a < HUGE) & (a > 1 / HUGE)
    db = 20 * np.log10(np.where(a > 0, a, 1.0))
    low, w_low = _nearest(sample, db, w, valid & (a > 1), n)
    high, w_high = _nearest(sample, -db, w, valid & (a < 1), n)
    pm = np.degrees(np.angle(-gain.value))                   # 180 + arg GH, wrapped
    best, w_pm = _nearest(gain.sample, np.abs(pm), gain.omega, np.ones(len(pm), bool), n)
    signed = np.full(n, np.nan)
    hit = np.abs(pm) == best[gain.sample]
    signed[gain.sample[hit]] = pm[hit]
    return Margins(low, w_low, high, w_high, signed, w_pm)


def nyquist_encirclements(phase, gh0, gh_first, n):
    """Clockwise encirclements of -1 counted on the Nyquist curve.

    Every crossing of the ray (-inf, -1) for omega > 0 counts twice (the
    curve for negative omega is its mirror image), +1 when Im GH increases
    through it (clockwise), -1 otherwise; a crossing at omega = 0 counts
    once. By eq 76 the result equals Z - P.

    Parameters
    ----------
    phase : Crossings
    gh0 : ndarray, complex, (N,)
        GH(0) of the indented loop.
    gh_first : ndarray, complex, (N,)
        GH at the first positive grid frequency (direction at omega = 0).
    n : int

    Returns
    -------
    ndarray, int, (N,)
    """
    count = np.zeros(n, int)
    left = -phase.value.real > 1
    np.add.at(count, phase.sample[left], 2 * phase.direction[left])
    at_zero = gh0.real < -1
    count += np.where(at_zero, np.sign(gh_first.imag).astype(int), 0)
    return count

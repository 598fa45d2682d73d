"""Zones of exclusion: complex gain margins (eqs 77-80) and statistical ones (eqs 87-97).

A complex gain margin K e^{j phi} multiplies GH; the system is marginal when
K e^{j phi} GH = -1. Writing u + j v = ln(-1/GH(j omega)) [nepers, rad], the
Nyquist curve enters the zone of exclusion where (8.686 u, 57.3 v) in
(dB, deg) lies inside the zone's ellipse.
"""
from dataclasses import dataclass

import numpy as np
from scipy import stats

from dispersion.units import DB_PER_NEPER

#: radius of the 99.73 % ellipse of a bivariate normal: sqrt(-2 ln 0.0027) = sqrt(chi2.ppf(0.9973, 2))
ELLIPSE_99_73 = float(np.sqrt(stats.chi2.ppf(0.9973, 2)))


@dataclass(frozen=True)
class Ellipse:
    """``a d^2 + b d phi + c phi^2 = 1`` in (gain d [dB], phase phi [deg]) (eq 103)."""

    a: float
    b: float
    c: float

    @classmethod
    def from_margins(cls, gain_db=6.0, phase_deg=30.0):
        """Eq 79: uncorrelated +-gain_db, +-phase_deg specification."""
        return cls(1.0 / gain_db**2, 0.0, 1.0 / phase_deg**2)

    @property
    def max_gain_db(self):
        """Largest gain deviation on the ellipse [dB]."""
        return float(np.sqrt(self.c / (self.a * self.c - self.b**2 / 4)))

    @property
    def max_phase_deg(self):
        """Largest phase deviation on the ellipse [deg]."""
        return float(np.sqrt(self.a / (self.a * self.c - self.b**2 / 4)))

    def distance(self, gain_db, phase_deg):
        """Normalised distance: 1 on the ellipse, < 1 inside."""
        q = self.a * gain_db**2 + self.b * gain_db * phase_deg + self.c * phase_deg**2
        return np.sqrt(q)


def zone_of_exclusion(criteria):
    """The zone a scenario's :class:`~dispersion.scenario.criteria.Criteria` state, as
    :func:`~dispersion.stability.analysis.stability_analysis` takes it: eq 79's ellipse with the
    stated semi-axes, or ``"eq80"``."""
    return "eq80" if criteria.zone == "eq80" else Ellipse.from_margins(criteria.zone_gain_db, criteria.zone_phase_deg)


def describe_zone(criteria):
    """The zone in words, for tables and reports."""
    if criteria.zone == "eq80":
        return "eq80 (GH-plane ellipse)"
    return f"eq79 (+-{criteria.zone_gain_db:g} dB, +-{criteria.zone_phase_deg:g} deg)"


def margin_coordinates(gh):
    """(gain [dB], phase [deg]) that take GH to -1: 20 log10|1/GH|, arg(-1/GH)."""
    z = -1.0 / gh
    return DB_PER_NEPER * np.log(np.abs(z)), np.degrees(np.angle(z))


def eq80_distance(gh):
    """Normalised distance from the GH-plane ellipse of eq 80 (1 on its boundary).

    The approximation of the +-6 dB / +-30 deg zone centred at -1.25 with
    semi-axes 0.75 and 0.5815.
    """
    return np.sqrt(((gh.real + 1.25) / 0.75) ** 2 + (gh.imag / 0.5815) ** 2)


def zone_distance(gh, zone="eq79"):
    """Normalised distance of GH values from a zone of exclusion (1 on its boundary)."""
    if isinstance(zone, str) and zone not in ("eq79", "eq80"):
        raise ValueError(f"zone must be 'eq79', 'eq80' or an Ellipse, not {zone!r}")
    if isinstance(zone, str) and zone == "eq80":
        return eq80_distance(gh)
    ellipse = Ellipse.from_margins() if isinstance(zone, str) else zone
    return ellipse.distance(*margin_coordinates(gh))


#: local minima of the grid within this factor of the smallest are refined
CANDIDATE_FACTOR = 1.03
#: golden-section steps of the refinement: the bracket shrinks to 0.618^8 = 0.02 of a grid
#: interval: the distance, quadratic at its minimum, within 2.6e-6 of the independent reference
#: on 10,000 maxq_full samples (tests/stability/test_margins_independent.py)
GOLDEN_STEPS = 8


def complex_gain_margin(omega, gh, zone="eq79", gain_at=None, rho=None, closest=None):
    """Smallest normalised distance of GH(j omega) from a zone of exclusion.

    Parameters
    ----------
    omega : ndarray, (N, K)
    gh : ndarray, complex, (N, K)
    zone : "eq79", "eq80" or Ellipse
        The +-6 dB/+-30 deg ellipse of eq 79 in (dB, deg), its GH-plane
        approximation of eq 80, or any (e.g. statistical, eq 103) ellipse.
    gain_at : callable, optional
        ``gain_at(rows, w)``: GH(j w) of samples ``rows`` at frequencies ``w``, (M,). With it,
        each local minimum of the grid within ``CANDIDATE_FACTOR`` of the smallest is refined
        by golden-section search between its neighbours; without it, the grid minimum (an
        upper bound).
    rho : ndarray, (N, K), optional
        :func:`zone_distance` of ``gh`` where already known (inf at omega = 0), e.g. from
        :func:`~dispersion.stability.bounds.settled_response`.
    closest : ndarray, (N, 4), optional
        A closest approach found off the grid: distance, frequency and the interval about it
        (:func:`~dispersion.stability.bounds.settled_grid`); its interval is refined too.

    Returns
    -------
    distance, omega_min : ndarray, (N,)
        Distance > 1: the curve stays out by that factor; < 1: it enters.
    """
    if rho is None:
        rho = np.where(omega > 0, zone_distance(gh, zone), np.inf)
    k = np.argmin(rho, axis=-1)
    best = np.take_along_axis(rho, k[:, None], -1)[:, 0]
    w_best = np.take_along_axis(omega, k[:, None], -1)[:, 0]
    if gain_at is None:
        return best, w_best
    inner = rho[:, 1:-1]
    local = (inner <= rho[:, :-2]) & (inner <= rho[:, 2:]) & (inner <= CANDIDATE_FACTOR * best[:, None])
    row, j = np.nonzero(local)
    j = j + 1
    lo, hi = omega[row, j - 1], omega[row, j + 1]
    if closest is not None:
        off = closest[:, 0] < best
        best, w_best = np.where(off, closest[:, 0], best), np.where(off, closest[:, 1], w_best)
        row = np.concatenate([row, np.nonzero(off)[0]])
        lo, hi = np.concatenate([lo, closest[off, 2]]), np.concatenate([hi, closest[off, 3]])
    f = lambda w: zone_distance(gain_at(row, w), zone)
    # golden section: each step keeps the part of the bracket that holds the lower point
    g = (np.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(GOLDEN_STEPS):
        left = f1 < f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x2n = np.where(left, x1, lo + g * (hi - lo))
        x1n = np.where(left, hi - g * (hi - lo), x2)
        fn = f(np.where(left, x1n, x2n))
        f2, f1 = np.where(left, f1, fn), np.where(left, fn, f2)
        x1, x2 = x1n, x2n
    value = np.minimum(f1, f2)
    at = np.where(f1 <= f2, x1, x2)
    refined = best.copy()
    np.minimum.at(refined, row, value)
    hit = (value == refined[row]) & (value < best[row])
    w_best[row[hit]] = at[hit]
    return refined, w_best


@dataclass
class StatisticalZone:
    """The zone of exclusion of one closed-loop root (eqs 87-97, 103).

    Attributes
    ----------
    root : complex
        Nominal closed-loop root s_bar [rad/s].
    g, h : ndarray
        d ln GH / dx_i at s_bar: real and imaginary parts (eq 89), per variate.
    sigma : ndarray
        Standard deviations of the variates (their units).
    cov : ndarray
        Covariance of the variates.
    """

    mode: str
    root: complex
    names: tuple
    g: np.ndarray
    h: np.ndarray
    sigma: np.ndarray
    cov: np.ndarray

    @property
    def sigma_u2(self):
        return float(self.g @ self.cov @ self.g)

    @property
    def sigma_v2(self):
        return float(self.h @ self.cov @ self.h)

    @property
    def mu_uv(self):
        return float(self.g @ self.cov @ self.h)

    @property
    def gamma_deg(self):
        """Rotation of the principal axes, tan 2 gamma = 2 mu_uv/(s_u^2 - s_v^2) (eq 94)."""
        return float(np.degrees(0.5 * np.arctan2(2 * self.mu_uv, self.sigma_u2 - self.sigma_v2)))

    @property
    def principal_variances(self):
        """sigma_w^2, sigma_z^2 of eq 94 (along and across gamma)."""
        g = np.radians(self.gamma_deg)
        su, sv, m = self.sigma_u2, self.sigma_v2, self.mu_uv
        w2 = su * np.cos(g) ** 2 + 2 * m * np.sin(g) * np.cos(g) + sv * np.sin(g) ** 2
        z2 = su * np.sin(g) ** 2 - 2 * m * np.sin(g) * np.cos(g) + sv * np.cos(g) ** 2
        return float(w2), float(z2)

    @property
    def covariance_db_deg(self):
        """Covariance of (u, v) in (dB, deg), (2, 2): eq 89's variances in the zone's plane."""
        scale = np.diag([DB_PER_NEPER, np.degrees(1.0)])
        return scale @ np.array([[self.sigma_u2, self.mu_uv], [self.mu_uv, self.sigma_v2]]) @ scale

    @property
    def ellipse(self):
        """The 99.73 % ellipse in (dB, deg): coefficients of eq 97/103.

        A zone that the tolerances do not spread in two independent directions (a singular
        covariance: no toleranced parameter moves the mode, or all move it along one line) has
        no ellipse, and its coefficients are NaN.
        """
        cov = self.covariance_db_deg
        if not np.all(np.isfinite(cov)) or np.linalg.cond(cov) > 1e12:
            return Ellipse(np.nan, np.nan, np.nan)
        m = np.linalg.inv(cov) / ELLIPSE_99_73**2
        return Ellipse(float(m[0, 0]), float(2 * m[0, 1]), float(m[1, 1]))

    def contributors(self):
        """Each variate's share of sigma_u^2, sigma_v^2 and their sum (Table 4 discussion).

        Shares use the diagonal of the covariance; with correlated variates
        the shares need not add to one.
        """
        var = np.diag(self.cov)
        gu, hv = self.g**2 * var, self.h**2 * var
        total = (gu + hv) / (self.sigma_u2 + self.sigma_v2)
        rows = [{"parameter": n, "g": float(g), "h": float(h), "sigma": float(s),
                 "share_u": float(a / self.sigma_u2), "share_v": float(b / self.sigma_v2), "share": float(t)}
                for n, g, h, s, a, b, t in zip(self.names, self.g, self.h, self.sigma, gu, hv, total)]
        return sorted(rows, key=lambda r: -r["share"])


def zone_from_sensitivities(mode, root, names, g, h, sigma, cov=None):
    """Build a :class:`StatisticalZone` from eq 89 sensitivities (e.g. Table 4)."""
    sigma = np.asarray(sigma, float)
    cov = np.diag(sigma**2) if cov is None else np.asarray(cov, float)
    return StatisticalZone(mode, complex(root), tuple(names), np.asarray(g, float), np.asarray(h, float), sigma, cov)

"""Statistical wind profiles for places and months with no measured set.

Each component is its monthly mean plus its standard deviation times a
standardised Gaussian anomaly a(z). The anomalies of u and v are correlated
at each altitude as the climatology says (R(U,V)), and along altitude with

    corr(a(z), a(z + dz)) = exp(-(|dz| / L) ** (2 * SHEAR_EXPONENT)),

so the mean square wind difference over a thin layer grows as dz^1.4 and
the shear (the wind difference) as dz^0.7: the thickness law of Fichtl
(G. H. Fichtl, "Small-scale wind shear definition for aerospace vehicle
design", J. Spacecraft and Rockets 9 (2), 1972). The stretched exponential
is positive definite for exponents up to 2. L, the depth over which
anomalies decorrelate, is not in the monthly tables: 3 km by default (an
assumption; change it to match a site's measured inter-level correlation).
Seeded and reproducible: the same seed and inputs give the same profiles.

Profiles are generated on the grid campaigns fly, the store's (50 m by default), not on the
climatology's own levels: a profile generated at 500 m and interpolated linearly has, over 50 m,
a tenth of the 500 m difference, 0.67 m/s where the law gives 1.35, and a fly-through would
miss the small-scale shear that excites loads.
"""
from dataclasses import dataclass

import numpy as np

#: the thickness exponent of the shear: wind difference over a layer ~ thickness ** 0.7 (Fichtl 1972)
SHEAR_EXPONENT = 0.7


@dataclass(frozen=True)
class Climatology:
    """Per-altitude monthly vector-wind statistics on a grid (see :class:`~dispersion.winds.rra.MonthlyWinds`)."""

    altitude_m: np.ndarray
    mean_u: np.ndarray
    sd_u: np.ndarray
    mean_v: np.ndarray
    sd_v: np.ndarray
    r_uv: np.ndarray

    @classmethod
    def from_rra(cls, monthly):
        return cls(monthly.altitude_m, monthly.mean_u, monthly.sd_u, monthly.mean_v, monthly.sd_v, monthly.r_uv)

    def on_grid(self, altitude_m):
        """Statistics interpolated linearly onto another altitude grid."""
        f = lambda y: np.interp(altitude_m, self.altitude_m, y)
        return Climatology(np.asarray(altitude_m, float), f(self.mean_u), f(self.sd_u), f(self.mean_v),
                           f(self.sd_v), f(self.r_uv))


def vertical_correlation(altitude_m, scale_m=3000.0):
    """Correlation matrix of the standardised anomaly between altitudes (module notes)."""
    dz = np.abs(altitude_m[:, None] - altitude_m[None, :])
    return np.exp(-(dz / scale_m) ** (2 * SHEAR_EXPONENT))


def generate_profiles(climatology, count, seed, scale_m=3000.0):
    """Random wind profiles with the climatology's statistics.

    Parameters
    ----------
    climatology : Climatology
        On the altitude grid wanted, the store's (:meth:`Climatology.on_grid` with
        :func:`~dispersion.winds.qc.grid_levels`).
    count : int
    seed : int or numpy.random.SeedSequence
    scale_m : float
        Decorrelation depth L of the anomalies [m].

    Returns
    -------
    u, v : ndarray, (count, n_altitudes)
        Toward east and north [m/s].
    """
    z = climatology.altitude_m
    chol = np.linalg.cholesky(vertical_correlation(z, scale_m) + 1e-10 * np.eye(len(z)))
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((2, count, len(z)))
    a_u = w[0] @ chol.T
    b = w[1] @ chol.T
    rho = np.clip(climatology.r_uv, -0.999, 0.999)
    a_v = rho * a_u + np.sqrt(1 - rho**2) * b
    u = climatology.mean_u + climatology.sd_u * a_u
    v = climatology.mean_v + climatology.sd_v * a_v
    return u, v


def generated_profiles(climatology, count, seed, station, year, month, source):
    """:func:`generate_profiles` packaged as :class:`~dispersion.winds.profile.Profile` objects.

    The ``count`` profiles are dated evenly through the first 28 days of the
    month (whole seconds), so each has its own id and all stay in ``month``.
    """
    from datetime import datetime, timedelta

    from dispersion.winds.profile import Profile
    u, v = generate_profiles(climatology, count, seed)
    start = datetime(year, month, 1, 12)
    step = timedelta(seconds=max(1, (28 * 86400) // max(count, 1)))
    return [Profile(station, start + k * step, climatology.altitude_m, u[k], v[k], source_file=source,
                    source_line=k + 1, format="synthetic") for k in range(count)]

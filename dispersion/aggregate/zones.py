"""The zone of exclusion of a mode from Monte Carlo samples, beside the analytic one (eqs 87-97).

Eq 89 linearises ``ln GH(s_bar)`` in the parameters at the nominal root ``s_bar``; its
variance gives the analytic ellipse. The Monte Carlo zone evaluates ``ln GH(s_bar)`` exactly
for every sample, ``u + j v = ln GH(s_bar) - ln GH_nominal(s_bar)``, and takes the ellipse of
that cloud: the two agree where ``ln GH`` is linear over the tolerance band, and the
difference measures eq 89's linearisation error.

Both zones are also written in the monograph's own form, eq 103's ``a d^2 + b d phi + c phi^2 = 1``
(d in dB, phi in deg) with eq 94's rotation gamma (:func:`eq103_ellipse`), so that either can be
carried into another tool.
"""
import numpy as np
from scipy import stats

from dispersion.aggregate.statistics import THREE_SIGMA, ellipse, ellipse_axes, inside_ellipse
from dispersion.sampling.distributions import variates_to_parameters
from dispersion.stability.zone import DB_PER_NEPER
from dispersion.vehicle.assembly import open_loop

#: degrees per radian: the zone's plane is (gain dB, phase deg)
DEG_PER_RAD = 180.0 / np.pi
#: a zone's ellipse in eq 103's form and eq 94's rotation (:func:`eq103_ellipse`), as zone rows name them
EQ103_COLUMNS = ("ellipse_a", "ellipse_b", "ellipse_c", "gamma_deg")


def log_loop_gain(condition, variates_, values, s, fixed=None):
    """``ln GH(s)`` of every sample at each point ``s`` (k,), (N, k) complex; ``fixed`` a sweep point."""
    p = variates_to_parameters(condition, variates_, values, fixed=fixed)
    loop = open_loop(condition.structure, p)
    n = loop.A.shape[-1]
    b = loop.B[..., None].astype(complex)
    gh = [np.einsum("ni,ni->n", loop.C, np.linalg.solve(sk * np.eye(n) - loop.A, b)[..., 0]) + loop.D
          for sk in np.atleast_1d(s)]
    return np.log(np.stack(gh, axis=1))


def zone_coordinates(condition, variates_, values, s, fixed=None):
    """Each sample's (gain dB, phase deg) of ``ln GH(s) - ln GH_nominal(s)`` at each root ``s`` (k,):
    the zones' plane, two (N, k) arrays.

    The phase is wrapped to (-180, 180] about the nominal's, which holds while the tolerances
    move arg GH by less than half a turn.
    """
    nominal = np.array([[v.nominal for v in variates_]])
    w = (log_loop_gain(condition, variates_, values, s, fixed)
         - log_loop_gain(condition, variates_, nominal, s, fixed))
    return w.real * DB_PER_NEPER, np.angle(np.exp(1j * w.imag)) * DEG_PER_RAD


def eq103_ellipse(cov_db_deg, probability=THREE_SIGMA):
    """The ``probability`` ellipse of a (gain dB, phase deg) covariance in eq 103's form, with gamma.

    Parameters
    ----------
    cov_db_deg : array_like, (2, 2)
        Covariance of the gain [dB] and phase [deg] deviations.
    probability : float
        Of the ellipse: 0.9973 gives eq 96's 3.44 sigmas.

    Returns
    -------
    dict
        ``a`` [1/dB^2], ``b`` [1/(dB deg)], ``c`` [1/deg^2] of ``a d^2 + b d phi + c phi^2 = 1``
        (eqs 97, 103: ``[[a, b/2], [b/2, c]] = C^-1 / k^2``, k^2 = chi2.ppf(probability, 2)),
        about the zone's centre; and ``gamma_deg``, the counterclockwise rotation of the
        principal axis w (the larger variance) from the u axis in the (u [nepers], v [rad])
        plane, ``tan 2 gamma = 2 mu_uv / (sigma_u^2 - sigma_v^2)`` (eqs 92-94), in (-90, 90].
        All NaN for a degenerate (singular) covariance.

    Examples
    --------
    Eq 91's sigma_u^2, sigma_v^2 and mu_uv of the max-q example (Table 4, in nepers and rad)
    give eq 103, 0.6645 d^2 + 0.1394 d phi + 0.0202 phi^2 = 1 (the page rounded sigma_w, sigma_z
    first), and gamma = -38.38 deg:

    >>> to_db_deg = np.outer([DB_PER_NEPER, DEG_PER_RAD], [DB_PER_NEPER, DEG_PER_RAD])
    >>> z = eq103_ellipse(np.array([[0.002648, -0.001382], [-0.001382, 0.001997]]) * to_db_deg)
    >>> [round(z[k], 4) for k in ("a", "b", "c")], round(z["gamma_deg"], 2)
    ([0.6624, 0.139, 0.0202], -38.37)
    """
    cov = np.asarray(cov_db_deg, float)
    uv = cov / np.outer([DB_PER_NEPER, DEG_PER_RAD], [DB_PER_NEPER, DEG_PER_RAD])
    gamma = float(np.degrees(0.5 * np.arctan2(2 * uv[0, 1], uv[0, 0] - uv[1, 1])))
    if not np.all(np.isfinite(cov)) or np.linalg.det(cov) <= 0:
        return {"a": np.nan, "b": np.nan, "c": np.nan, "gamma_deg": np.nan if not np.all(np.isfinite(cov)) else gamma}
    m = np.linalg.inv(cov) / stats.chi2.ppf(probability, 2)
    return {"a": float(m[0, 0]), "b": float(2 * m[0, 1]), "c": float(m[1, 1]), "gamma_deg": gamma}


def compare_zones(u, v, zone, probability=THREE_SIGMA):
    """The Monte Carlo zone of the samples (u dB, v deg) beside the analytic ``zone`` (a StatisticalZone).

    Returns
    -------
    dict
        Analytic and Monte Carlo standard deviations of the gain [dB] and phase [deg] at
        s_bar, their correlation, the principal-axis angle, the ellipses' semi-axes, the Monte
        Carlo mean offset, the coverage of both ellipses on the samples, and both ellipses in
        eq 103's form (:func:`eq103_ellipse`): ``analytic_ellipse_a`` ... ``analytic_gamma_deg``
        about the nominal, ``mc_ellipse_a`` ... ``mc_gamma_deg`` about the Monte Carlo mean.
    """
    ok = np.isfinite(u) & np.isfinite(v)
    u, v = u[ok], v[ok]
    mc = ellipse(u, v, probability)
    cov, k = zone.covariance_db_deg, mc["scale"]
    analytic = ellipse_axes(cov, k)
    # a degenerate zone (no variate moves the phase, say) has no inside
    inside = (inside_ellipse(np.stack([u, v], axis=1), cov, k) if analytic["semi_minor"] > 0
              else np.full(u.size, np.nan))
    mc_cov = np.cov(np.stack([u, v]))
    return {
        "mode": zone.mode, "root_real": zone.root.real, "root_imag": zone.root.imag, "n": int(u.size),
        "analytic_sigma_db": float(np.sqrt(cov[0, 0])), "mc_sigma_db": float(np.sqrt(mc_cov[0, 0])),
        "analytic_sigma_deg": float(np.sqrt(cov[1, 1])), "mc_sigma_deg": float(np.sqrt(mc_cov[1, 1])),
        "analytic_correlation": float(cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1])),
        "mc_correlation": float(mc_cov[0, 1] / np.sqrt(mc_cov[0, 0] * mc_cov[1, 1])),
        **{f"analytic_{key}": value for key, value in analytic.items()},
        "mc_semi_major": mc["semi_major"], "mc_semi_minor": mc["semi_minor"], "mc_angle_deg": mc["angle_deg"],
        "mc_mean_db": mc["centre_x"], "mc_mean_deg": mc["centre_y"],
        "analytic_coverage": float(inside.mean()), "mc_coverage": mc["coverage"],
        **{f"analytic_{k}": x for k, x in zip(EQ103_COLUMNS, eq103_ellipse(cov, probability).values())},
        **{f"mc_{k}": x for k, x in zip(EQ103_COLUMNS, eq103_ellipse(mc_cov, probability).values())},
    }


def monte_carlo_zone(condition, variates_, values, zone, probability=THREE_SIGMA, fixed=None):
    """The zone of ``zone`` rebuilt from samples ``values`` (N, m): :func:`compare_zones` of
    :func:`zone_coordinates`."""
    u, v = zone_coordinates(condition, variates_, values, [zone.root], fixed)
    return compare_zones(u[:, 0], v[:, 0], zone, probability)

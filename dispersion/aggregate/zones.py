"""The zone of exclusion of a mode from Monte Carlo samples, beside the analytic one (eqs 87-97).

Eq 89 linearises ``ln GH(s_bar)`` in the parameters at the nominal root ``s_bar``; its
variance gives the analytic ellipse. The Monte Carlo zone evaluates ``ln GH(s_bar)`` exactly
for every sample, ``u + j v = ln GH(s_bar) - ln GH_nominal(s_bar)``, and takes the ellipse of
that cloud: the two agree where ``ln GH`` is linear over the tolerance band, and the
difference measures eq 89's linearisation error.
"""
import numpy as np

from dispersion.aggregate.statistics import THREE_SIGMA, ellipse
from dispersion.sampling.distributions import variates_to_parameters
from dispersion.vehicle.assembly import open_loop

#: dB per neper and degrees per radian: the zone's plane is (gain dB, phase deg)
DB_PER_NEPER = 20.0 / np.log(10.0)
DEG_PER_RAD = 180.0 / np.pi


def log_loop_gain(condition, variates_, values, s):
    """``ln GH(s)`` of every sample, (N,) complex (arg continuous near the nominal's)."""
    p = variates_to_parameters(condition, variates_, values)
    loop = open_loop(condition.structure, p)
    n = loop.A.shape[-1]
    x = np.linalg.solve(s * np.eye(n) - loop.A, loop.B[..., None].astype(complex))[..., 0]
    return np.log(np.einsum("ni,ni->n", loop.C, x) + loop.D)


def monte_carlo_zone(condition, variates_, values, zone, probability=THREE_SIGMA):
    """The zone of ``zone`` (a StatisticalZone) rebuilt from samples ``values`` (N, m).

    Returns
    -------
    dict
        Analytic and Monte Carlo standard deviations of the gain [dB] and phase [deg] at
        s_bar, their correlation, the principal-axis angle, the ellipses' semi-axes, the Monte
        Carlo mean offset and the coverage of both ellipses on the samples.
    """
    nominal = np.array([[v.nominal for v in variates_]])
    w = log_loop_gain(condition, variates_, values, zone.root) - log_loop_gain(condition, variates_, nominal, zone.root)
    u, v = w.real * DB_PER_NEPER, np.angle(np.exp(1j * w.imag)) * DEG_PER_RAD
    mc = ellipse(u, v, probability)
    cov = np.array([[zone.sigma_u2 * DB_PER_NEPER**2, zone.mu_uv * DB_PER_NEPER * DEG_PER_RAD],
                    [zone.mu_uv * DB_PER_NEPER * DEG_PER_RAD, zone.sigma_v2 * DEG_PER_RAD**2]])
    k2 = mc["scale"] ** 2
    d = np.stack([u, v], axis=1)
    inside = np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d) <= k2
    evals, evecs = np.linalg.eigh(cov)
    mc_cov = np.cov(np.stack([u, v]))
    return {
        "mode": zone.mode, "root_real": zone.root.real, "root_imag": zone.root.imag, "n": int(u.size),
        "analytic_sigma_db": float(np.sqrt(cov[0, 0])), "mc_sigma_db": float(np.sqrt(mc_cov[0, 0])),
        "analytic_sigma_deg": float(np.sqrt(cov[1, 1])), "mc_sigma_deg": float(np.sqrt(mc_cov[1, 1])),
        "analytic_correlation": float(cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1])),
        "mc_correlation": float(mc_cov[0, 1] / np.sqrt(mc_cov[0, 0] * mc_cov[1, 1])),
        "analytic_semi_major": float(mc["scale"] * np.sqrt(evals[1])),
        "analytic_semi_minor": float(mc["scale"] * np.sqrt(evals[0])),
        "analytic_angle_deg": float(np.degrees(np.arctan2(evecs[1, 1], evecs[0, 1]))),
        "mc_semi_major": mc["semi_major"], "mc_semi_minor": mc["semi_minor"], "mc_angle_deg": mc["angle_deg"],
        "mc_mean_db": mc["centre_x"], "mc_mean_deg": mc["centre_y"],
        "analytic_coverage": float(inside.mean()), "mc_coverage": mc["coverage"],
    }

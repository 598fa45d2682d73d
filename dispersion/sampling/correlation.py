"""Correlated tolerances: a Gaussian correlation induced among normal variates.

Two ways, one law. Plain Monte Carlo and Sobol designs correlate the variates' normal scores
by the lower Cholesky factor of the scenario's matrix (:func:`cholesky_correlate`). A Latin
hypercube would lose its strata that way, so it induces the correlation by ranks instead
(:func:`iman_conover`): each column keeps its own stratified values, only their pairing
changes, so that the normal scores of the ranks take the scenario's correlation (R. L. Iman
and W. J. Conover, "A distribution-free approach to inducing rank correlation among input
variables", Commun. Statist. B 11 (3), 1982). For normal variates the matrix is the Pearson
correlation in both; the Spearman rank correlation is then (6/pi) asin(rho/2).

Products with a batch of samples are written as element-wise sums in a fixed order, not as
matrix products: a BLAS product takes another path for a one-row batch, and a sample's draws
must not depend on the chunk it falls in.
"""
import numpy as np
from scipy import linalg, stats


def lower_product(z, factor):
    """``z @ factor.T`` for a lower-triangular ``factor``, row by row the same whatever the rows.

    Parameters
    ----------
    z : ndarray, (n, k)
    factor : ndarray, (k, k)
        Lower triangular.

    Returns
    -------
    ndarray, (n, k)
        Column ``i`` is ``sum_j<=i z[:, j] factor[i, j]``, summed in order of ``j``.
    """
    z = np.asarray(z, float)
    out = np.empty_like(z)
    for i in range(z.shape[1]):
        acc = z[:, 0] * factor[i, 0]
        for j in range(1, i + 1):
            acc = acc + z[:, j] * factor[i, j]
        out[:, i] = acc
    return out


def cholesky_correlate(z, matrix):
    """Independent standard normals ``z`` (n, k) correlated by ``matrix`` (k, k)."""
    return lower_product(z, np.linalg.cholesky(np.asarray(matrix, float)))


def normal_scores(u):
    """Van der Waerden scores of each column's ranks: Phi^-1(rank / (n + 1)), ranks from 1."""
    n = u.shape[0]
    ranks = np.argsort(np.argsort(u, axis=0, kind="stable"), axis=0, kind="stable")
    return stats.norm.ppf((ranks + 1.0) / (n + 1.0))


def score_correlation(scores):
    """Pearson correlation matrix of score columns, by pairwise sums (no BLAS)."""
    c = scores - scores.mean(axis=0)
    k = c.shape[1]
    m = np.array([[np.sum(c[:, i] * c[:, j]) for j in range(k)] for i in range(k)])
    d = np.sqrt(np.diag(m))
    return m / np.outer(d, d)


def iman_conover(u, matrix):
    """Re-pair the columns of a design so that their rank correlation is ``matrix``.

    Parameters
    ----------
    u : ndarray, (n, k)
        A whole design block (uniforms, e.g. a Latin hypercube): the result depends on all of it.
    matrix : ndarray, (k, k)
        Target correlation of the columns' normal scores.

    Returns
    -------
    ndarray, (n, k)
        Each column a permutation of the same column of ``u`` (its strata kept); the first
        column unchanged. With ``n <= k`` the scores' correlation is singular and ``u`` is
        returned as it is: no pairing of so few points has a rank correlation to speak of.
    """
    u = np.asarray(u, float)
    n, k = u.shape
    if n <= k:
        return u.copy()
    scores = normal_scores(u)
    try:
        q = np.linalg.cholesky(score_correlation(scores))
    except np.linalg.LinAlgError:
        return u.copy()
    p = np.linalg.cholesky(np.asarray(matrix, float))
    # P Q^-1, lower triangular like both factors
    target = lower_product(scores, np.tril(linalg.solve_triangular(q, p.T, trans="T", lower=True).T))
    out = np.empty_like(u)
    for j in range(k):
        order = np.argsort(np.argsort(target[:, j], kind="stable"), kind="stable")
        out[:, j] = np.sort(u[:, j])[order]
    return out

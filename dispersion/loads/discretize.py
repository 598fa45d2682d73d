"""Exact discretisation of a batch of linear systems over one step.

With the coefficients held over a segment, ``x' = A x + B_w w + B_d d`` has
the exact step solution

    x_{k+1} = Phi x_k + G0 w_k + G1 w_{k+1} + G_d d_k

for ``w`` linear over the step (first-order hold, as ``scipy.signal.lsim``
interpolates) and ``d`` held (zero-order hold; the fly-through's constant
engine-limit input). Phi and the G's are blocks of
one matrix exponential of the augmented matrix (Van Loan's method):

    expm([[A h, B_w h, 0, B_d h], [0, 0, 1, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
      = [[Phi, P0, P1, G_d], ...],   G1 = P1,  G0 = P0 - P1.

The exponential is the degree-16 Taylor polynomial (Paterson-Stockmeyer:
seven matrix products) after scaling by a power of two chosen per sample,
then squaring: a sample's numbers never depend on the other samples in its
batch.
"""
from math import factorial

import numpy as np

#: after scaling, ||M||_1 <= THETA = 1, where the degree-16 remainder is below 1/17! = 2.8e-15
THETA = 1.0
COEFFICIENTS = [1.0 / factorial(k) for k in range(17)]
CHUNKS = np.array(COEFFICIENTS[:16]).reshape(4, 4)


def expm_batch(M):
    """Matrix exponentials of a stack ``M`` (N, s, s), per-sample scaling and squaring."""
    norm = np.abs(M).sum(axis=-2).max(axis=-1)
    squarings = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / THETA))).astype(int)
    X = M / (2.0 ** squarings)[:, None, None]
    X2 = X @ X
    X4 = X2 @ X2
    powers = np.empty((4,) + X.shape)
    powers[0] = np.eye(M.shape[-1])
    powers[1], powers[2] = X, X2
    np.matmul(X2, X, out=powers[3])
    # the four degree-3 chunks c_4j I + c_4j+1 X + c_4j+2 X^2 + c_4j+3 X^3 in one product
    chunks = np.tensordot(CHUNKS, powers, axes=(1, 0))
    E = chunks[3] + COEFFICIENTS[16] * X4
    for j in (2, 1, 0):
        E = chunks[j] + X4 @ E
    for j in range(int(squarings.max(initial=0))):
        more = squarings > j
        if more.all():
            E = E @ E
        else:
            E[more] = E[more] @ E[more]
    return E


def discretize(A, B_w, B_d, h):
    """Step matrices of ``x' = A x + B_w w + B_d d`` over ``h`` (module notes).

    Parameters
    ----------
    A : ndarray, (N, n, n)
    B_w, B_d : ndarray, (N, n)
    h : float

    Returns
    -------
    Phi : ndarray, (N, n, n)
    G0, G1, G_d : ndarray, (N, n)
    """
    N, n = A.shape[:2]
    M = np.zeros((N, n + 3, n + 3))
    M[:, :n, :n] = A * h
    M[:, :n, n] = B_w * h
    M[:, n, n + 1] = 1.0
    M[:, :n, n + 2] = B_d * h
    E = expm_batch(M)
    P0, P1 = E[:, :n, n], E[:, :n, n + 1]
    return E[:, :n, :n], P0 - P1, P1, E[:, :n, n + 2]

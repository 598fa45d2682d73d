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
six matrix products) after scaling by a power of two chosen per sample,
then squaring. The scaling follows Al-Mohy and Higham (2009, Theorem 4.2):
the remainder of the series from degree 17 on is bounded through
``alpha = max(||X^3||^(1/3), ||X^4||^(1/4))``, the powers the polynomial
needs anyway, and for a step's matrices alpha is far below the 1-norm (1.6
against 4.3, the median over a fly-through), so one squaring is left of
the 2.7 the 1-norm asks for. Their correction for highly non-normal
matrices of large norm (the ell term of their Algorithm 5.1, which adds
squarings back) is not applied: a step's matrices have 1-norms of 3-9.
(Balancing, as LAPACK's gebal, would bring the 1-norm down too, but costs
more than it saves.) Each sample's exponential is
computed on its own, compiled, its products by BLAS into arrays that stay in
the first-level cache: its numbers never depend on the other samples in its
batch. :func:`step_matrices` builds the augmented matrix and writes the
blocks straight into the fly-through kernel's transposed layout.
"""
import ctypes
from math import factorial

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic
from numba.np.linalg import ensure_blas

#: after scaling, alpha <= THETA = 1 (module notes), where the degree-16 remainder is at most 1.06/17! = 3e-15
THETA = 1.0
COEFFICIENTS = np.array([1.0 / factorial(k) for k in range(17)])
#: a bound that only a non-finite matrix reaches (its exponential is then non-finite, never a hang)
MAX_SQUARINGS = 64


@intrinsic
def _blas_product(typingctx, a_ptr, b_ptr, c_ptr, m, n, k):
    """``C = A @ B`` for row-major (m, k) and (k, n) matrices at raw addresses, by BLAS dgemm.

    The call ``np.dot(a, b, out)`` makes, with the same arguments (so the same numbers), without
    the reference counting of its three arrays and its result: atomic operations that took a
    tenth of an exponential's time.
    """
    sig = types.void(types.uintp, types.uintp, types.uintp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        ensure_blas()
        char, void_p, intp_t = ir.IntType(8), ir.IntType(8).as_pointer(), context.get_value_type(types.intp)
        fnty = ir.FunctionType(ir.IntType(32), [char, char, char, intp_t, intp_t, intp_t, void_p, void_p, intp_t,
                                                void_p, intp_t, void_p, void_p, intp_t])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "numba_xxgemm")
        a, b, c = (builder.inttoptr(x, void_p) for x in args[:3])
        m, n, k = args[3:]
        slot = lambda v: builder.bitcast(cgutils.alloca_once_value(builder, ir.Constant(ir.DoubleType(), v)), void_p)
        notrans = ir.Constant(char, ord("n"))
        # row-major C = A B is column-major C^T = B^T A^T: numba's argument order for np.dot
        res = builder.call(fn, (ir.Constant(char, ord("d")), notrans, notrans, n, m, k, slot(1.0), b, n, a, k,
                                slot(0.0), c, n))
        with builder.if_then(cgutils.is_not_null(builder, res), likely=False):
            context.call_conv.return_user_exc(builder, RuntimeError, ("BLAS dgemm failed",))
        return context.get_dummy_value()
    return sig, codegen


def _python_blas_product(a_ptr, b_ptr, c_ptr, m, n, k):
    """:func:`_blas_product` in Python, for debugging with numba's compiler off."""
    view = lambda ptr, shape: np.ctypeslib.as_array(ctypes.cast(int(ptr), ctypes.POINTER(ctypes.c_double)), shape)
    np.dot(view(a_ptr, (m, k)), view(b_ptr, (k, n)), view(c_ptr, (m, n)))


#: a matrix product of the exponentials: BLAS without reference counts, or its Python twin with NUMBA_DISABLE_JIT=1
blas_product = _python_blas_product if numba.config.DISABLE_JIT else _blas_product


def expm_batch(M):
    """Matrix exponentials of a stack ``M`` (N, s, s), each scaled and squared on its own."""
    M = np.ascontiguousarray(M, dtype=float)
    out = np.empty_like(M)
    _expm_stack(M, out, COEFFICIENTS)
    return out


@numba.njit(cache=True)
def _expm_stack(M, out, C):
    N, m = M.shape[0], M.shape[1]
    work = np.empty((5, m, m))
    for n in range(N):
        _expm_into(M[n], out[n], work, C)


@numba.njit(cache=True)
def _expm_into(M, E, work, C):
    """``E = expm(M)`` for one (m, m) matrix (module notes); ``work`` (5, m, m) is scratch."""
    m = M.shape[0]
    mm = m * m
    X, X2, X3, X4, T = work[0], work[1], work[2], work[3], work[4]
    # the elementwise work on flat views, loops the compiler vectorises
    Mf, Xf, X2f, X3f, X4f = M.reshape(mm), X.reshape(mm), X2.reshape(mm), X3.reshape(mm), X4.reshape(mm)
    Ef, Tf = E.reshape(mm), T.reshape(mm)
    # the products by address (:func:`blas_product`)
    pX, pX2, pX3, pX4, pT, pE = X.ctypes.data, X2.ctypes.data, X3.ctypes.data, X4.ctypes.data, T.ctypes.data, \
        E.ctypes.data
    norm = _norm1(M)
    # scale by the 1-norm first (the powers cannot overflow), then undo as much of it as
    # alpha allows: a power of two, so the powers rescale exactly
    squarings = 0
    while norm > THETA and squarings < MAX_SQUARINGS:
        norm /= 2.0
        squarings += 1
    f = 2.0 ** -squarings
    for k in range(mm):
        Xf[k] = Mf[k] * f
    blas_product(pX, pX, pX2, m, m, m)           # into preallocated arrays: no allocation per product
    blas_product(pX2, pX, pX3, m, m, m)
    blas_product(pX2, pX2, pX4, m, m, m)
    alpha = max(_norm1(X3) ** (1 / 3), _norm1(X4) ** 0.25)
    back = 0
    while back < squarings and 2.0 * alpha <= THETA:
        alpha *= 2.0
        back += 1
    if back:
        squarings -= back
        g = 2.0 ** back
        g2 = g * g
        g3, g4 = g2 * g, g2 * g2
        for k in range(mm):
            Xf[k] *= g
            X2f[k] *= g2
            X3f[k] *= g3
            X4f[k] *= g4
    # Paterson-Stockmeyer: E = c16 X^4 + chunk_3, then E = X^4 E + chunk_j for j = 2, 1, 0, with
    # chunk_j = c_4j I + c_4j+1 X + c_4j+2 X^2 + c_4j+3 X^3
    c1, c2, c3, c4 = C[13], C[14], C[15], C[16]
    for k in range(mm):
        Ef[k] = c4 * X4f[k] + c1 * Xf[k] + c2 * X2f[k] + c3 * X3f[k]
    for i in range(m):
        E[i, i] += C[12]
    for c in (8, 4, 0):
        blas_product(pX4, pE, pT, m, m, m)
        c1, c2, c3 = C[c + 1], C[c + 2], C[c + 3]
        for k in range(mm):
            Ef[k] = Tf[k] + c1 * Xf[k] + c2 * X2f[k] + c3 * X3f[k]
        for i in range(m):
            E[i, i] += C[c]
    for _ in range(squarings):
        blas_product(pE, pE, pT, m, m, m)
        for k in range(mm):
            Ef[k] = Tf[k]


def step_matrices(A, B_w, h, out, B_d=None, outputs=None):
    """Step matrices of ``x' = A x + B_w w (+ B_d d)`` over ``h`` (module notes), written transposed into ``out``.

    Row ``j < n`` of ``out[i]`` is column ``j`` of Phi, then rows G0, G1 and, with ``B_d``, G_d,
    in columns ``:n``: the fly-through kernel's layout (:mod:`dispersion.loads.kernel`), built per
    sample with its augmented matrix in the first-level cache. ``outputs`` (N, n + 1, r), the
    coefficients of r output rows ``C x + D_w w``, go to ``out[:, :n + 1, n:n + r]`` in the same
    pass, while a sample's rows are in the cache; the rest of ``out`` is left as it is. Without
    ``B_d`` the augmented matrix is one smaller; Phi, G0 and G1 are the same bit for bit unless
    ``B_d h`` is large enough to change the scaling.

    Parameters
    ----------
    A : ndarray, (N, n, n)
    B_w : ndarray, (N, n)
    h : float
    out : ndarray, (N, >= n + 3 with ``B_d``, else n + 2; >= n + r)
    B_d : ndarray, (N, n), optional
    outputs : ndarray, (N, n + 1, r), optional
    """
    N, n = np.shape(B_w)
    B_d = np.zeros((N, 0)) if B_d is None else np.ascontiguousarray(B_d, dtype=float)
    outputs = np.zeros((N, n + 1, 0)) if outputs is None else np.ascontiguousarray(outputs, dtype=float)
    if out.shape[0] != N or out.shape[1] < n + 2 + (B_d.shape[1] > 0) or out.shape[2] < n + outputs.shape[2]:
        raise ValueError(f"step_matrices: out has shape {out.shape}, too small for {N} samples of {n} states")
    _step_stack(np.ascontiguousarray(A, dtype=float), np.ascontiguousarray(B_w, dtype=float), B_d, float(h), out,
                outputs, COEFFICIENTS)


@numba.njit(cache=True)
def _step_stack(A, B_w, B_d, h, out, outputs, C):
    N, n = A.shape[0], A.shape[1]
    held = B_d.shape[1] > 0
    m = n + 3 if held else n + 2
    M, E, work = np.zeros((m, m)), np.empty((m, m)), np.empty((5, m, m))
    M[n, n + 1] = 1.0
    for s in range(N):
        for i in range(n):
            for j in range(n):
                M[i, j] = A[s, i, j] * h
            M[i, n] = B_w[s, i] * h
        for i in range(n if held else 0):
            M[i, n + 2] = B_d[s, i] * h
        _expm_into(M, E, work, C)
        for j in range(n):
            for o in range(n):
                out[s, j, o] = E[o, j]
        for o in range(n):
            out[s, n, o] = E[o, n] - E[o, n + 1]
            out[s, n + 1, o] = E[o, n + 1]
        for o in range(n if held else 0):
            out[s, n + 2, o] = E[o, n + 2]
        for j in range(n + 1):
            for r in range(outputs.shape[2]):
                out[s, j, n + r] = outputs[s, j, r]


@numba.njit(cache=True)
def _norm1(X):
    norm = 0.0
    for j in range(X.shape[1]):
        col = 0.0
        for i in range(X.shape[0]):
            col += abs(X[i, j])
        norm = max(norm, col)
    return norm

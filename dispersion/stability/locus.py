"""Root loci (section 4.2.2, Figures 6, 7) and D-decomposition (section 4.2.4.4)."""
from dataclasses import dataclass

import numpy as np

from dispersion.errors import ModelError
from dispersion.stability.roots import closed_loop_roots
from dispersion.vehicle.assembly import open_loop
from dispersion.vehicle.parameters import batch_parameters


def root_locus(condition, path, values):
    """Closed-loop roots as one parameter runs over ``values`` (SI).

    Parameters
    ----------
    condition : Condition
    path : str
        Parameter path, e.g. ``"autopilot.K_A"`` (Figure 6) or
        ``"autopilot.K_R"`` (Figure 7).
    values : array_like, (M,)

    Returns
    -------
    Roots
        One row per value; the loci are the columns followed along the rows.
    """
    values = np.asarray(values, float)
    if path not in condition.params:
        raise ModelError(f"condition {condition.name!r} has no parameter {path!r}")
    p = batch_parameters(condition, len(values), {path: values})
    loop = open_loop(condition.structure, p)
    return closed_loop_roots(loop.closed_loop(), loop.layout)


def characteristic_values(condition, p, s):
    """det(sI - A_cl) at points ``s`` for a batch of parameter sets, (N, K)."""
    loop = open_loop(condition.structure, p)
    lam = np.linalg.eigvals(loop.closed_loop())
    return np.prod(s[None, :, None] - lam[:, None, :], axis=-1)


@dataclass
class DDecomposition:
    """Stability boundaries in the plane of two parameters (eqs 117-119).

    Attributes
    ----------
    omega : ndarray
        Frequencies [rad/s] of the boundary points.
    k1, k2 : ndarray
        Boundary curve K1(omega), K2(omega) of eq 119 (SI); empty when the
        decomposition is degenerate.
    lines : list of dict
        Straight boundaries ``k1 = intercept + slope * k2``: the single
        intersection at s = 0 (eq 121) and, when N1 and N2 are proportional
        (eq 120), the double intersections at the frequencies where
        Im(D/N1) = 0 (eq 122), each with ``omega``.
    """

    omega: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    lines: list


def d_decomposition(condition, path1, path2, omega):
    """D-decomposition of the (K1, K2) plane for two parameters that enter linearly.

    The characteristic polynomial is written ``D(s) + K1 N1(s) + K2 N2(s)``
    (eq 117); D, N1 and N2 are recovered from det(sI - A_cl) at three
    parameter points and linearity is checked at a fourth.

    Parameters
    ----------
    condition : Condition
    path1, path2 : str
        Parameter paths (e.g. ``autopilot.K_psi`` and
        ``autopilot.load_relief.K_y`` for eq 120).
    omega : array_like
        Frequency grid [rad/s] on which boundaries are sought; roots of
        Im(D/N1) are refined between grid points.

    Returns
    -------
    DDecomposition
    """
    for path in (path1, path2):
        if path not in condition.params:
            raise ModelError(f"condition {condition.name!r} has no parameter {path!r}")
    omega = np.asarray(omega, float)
    corners = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], float)

    def evaluate(s):
        p = batch_parameters(condition, 4, {path1: corners[:, 0], path2: corners[:, 1]})
        v = characteristic_values(condition, p, s)
        D, N1, N2 = v[0], v[1] - v[0], v[2] - v[0]
        scale = np.abs(v).max(axis=0)
        if np.max(np.abs(v[3] - (D + N1 + N2)) / scale) > 1e-8:
            raise ModelError(f"{path1} and {path2} do not enter the characteristic equation linearly")
        return D, N1, N2

    D, N1, N2 = evaluate(1j * omega)
    det = N1.real * N2.imag - N2.real * N1.imag
    lines = []
    D0, N10, N20 = (x[0].real for x in evaluate(np.array([0j])))
    if N10 != 0:
        lines.append({"omega": 0.0, "intercept": -D0 / N10, "slope": -N20 / N10})
    degenerate = np.all(np.abs(det) <= 1e-9 * np.abs(N1) * np.abs(N2) + 1e-300)
    if not degenerate:
        k1 = (D.imag * N2.real - D.real * N2.imag) / det
        k2 = (D.real * N1.imag - D.imag * N1.real) / det
        return DDecomposition(omega, k1, k2, lines)
    # eq 120: N2/N1 real for all omega; boundaries where Im(D/N1) = 0 (eq 122)
    f = lambda w: (lambda d, n1, n2: (d / n1).imag / np.abs(d / n1))(*evaluate(1j * np.atleast_1d(w)))
    r = (D / N1).imag / np.abs(D / N1)
    for j in np.nonzero(np.sign(r[:-1]) * np.sign(r[1:]) < 0)[0]:
        lo, hi = omega[j], omega[j + 1]
        flo = r[j]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            fm = f(mid)[0]
            lo, hi, flo = (mid, hi, fm) if np.sign(fm) == np.sign(flo) else (lo, mid, flo)
        w = 0.5 * (lo + hi)
        d, n1, n2 = evaluate(np.array([1j * w]))
        lines.append({"omega": float(w), "intercept": float(-(d / n1)[0].real), "slope": float(-(n2 / n1)[0].real)})
    return DDecomposition(omega, np.array([]), np.array([]), lines)

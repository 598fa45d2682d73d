"""Root loci (section 4.2.2, Figures 6, 7) and D-decomposition (section 4.2.4.4)."""
from dataclasses import dataclass

import numpy as np
import scipy.linalg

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


# --- where the loci cross the imaginary axis (eqs 113-114 with K the parameter) -----------------

#: a root this close to the imaginary axis, relative to the size of the closed-loop matrix, is on it
AXIS_TOLERANCE = 1e-7
#: a crossing this far below the nominal (160 dB) is the open loop's own root on the axis, at 0
ZERO_GAIN = 1e-8
#: crossings are sought within this factor of the nominal value (or of the value that moves the
#: closed-loop matrix by its own size, for a nominal 0): 80 dB of gain either side
VALUE_RANGE = 1e4


def affine_closed_loop(condition, path, fixed=None):
    """``A_cl(K) = A_0 + K A_1`` of one parameter ``K`` (SI), with the affinity checked.

    Parameters
    ----------
    condition : Condition
    path : str
        A parameter the closed-loop matrix is affine in: a gain of the autopilot's loop
        (``autopilot.K_A``, ``K_psi``, ``K_R``, a load-relief gain) when the loop has no
        feedthrough (``D = 0``).
    fixed : dict of str to float, optional
        Other parameters at other than their nominal values (SI).

    Returns
    -------
    A0, A1 : ndarray, (n, n)
    layout : StateLayout
    """
    if path not in condition.params:
        raise ModelError(f"condition {condition.name!r} has no parameter {path!r}")
    over = {k: np.full(3, v) for k, v in (fixed or {}).items()}
    p = batch_parameters(condition, 3, {**over, path: np.array([0.0, 1.0, 2.0])})
    loop = open_loop(condition.structure, p)
    a = loop.closed_loop()
    A0, A1 = a[0], a[1] - a[0]
    if np.max(np.abs(a[2] - A0 - 2 * A1)) > 1e-9 * (np.max(np.abs(a)) + 1e-300):
        raise ModelError(f"the closed loop of condition {condition.name!r} is not affine in {path} "
                         "(a loop with feedthrough, D != 0): no axis crossings by eq 114")
    return A0, A1, loop.layout


def axis_crossings(condition, path, fixed=None):
    """Values of ``path`` at which a closed-loop root lies on the imaginary axis, exactly.

    The root locus in one parameter K (eqs 113-114) meets the axis where ``A_0 + K A_1`` has a
    root at the origin or a pair +-j omega; in both cases two of its roots add to zero, so K
    is a real eigenvalue of the pencil ``(A_0 (+) A_0) + K (A_1 (+) A_1)``, with ``X (+) X =
    X (x) I + I (x) X`` the Kronecker sum (its eigenvalues are the sums of two roots). No grid
    of frequencies or gains is searched, so no crossing is missed. Each candidate is refined
    by Newton's method on the real part of the root nearest the axis (its derivative is the
    eigenvalue sensitivity ``w^H A_1 v / w^H v``) and kept if that root is on the axis.

    Parameters
    ----------
    condition : Condition
    path : str
        See :func:`affine_closed_loop`.
    fixed : dict of str to float, optional
        Other parameters at other than their nominal values (SI).

    Returns
    -------
    list of dict
        Within :data:`VALUE_RANGE`, sorted by value: ``value`` (SI), ``omega`` [rad/s] of the
        root on the axis (0 for a real root through the origin), and ``rhp_below``,
        ``rhp_above``: the closed-loop roots in the right half-plane just below and just above
        that value.
    """
    A0, A1, _ = affine_closed_loop(condition, path, fixed)
    n = A0.shape[0]
    eye = np.eye(n)
    kron = lambda X: np.kron(X, eye) + np.kron(eye, X)
    cand = scipy.linalg.eigvals(kron(A0), -kron(A1))
    nominal = abs((fixed or {}).get(path, condition.params[path]))
    # the pencil is mostly infinite (A_1 has low rank); its near-infinite finite eigenvalues are
    # rounding, and a crossing at 10^4 times the gain that moves the matrix by its own size is
    # of no interest and beyond what the eigenvalues can resolve
    bound = VALUE_RANGE * max(nominal, np.max(np.abs(A0)) / max(np.max(np.abs(A1)), 1e-300))
    cand = cand[np.isfinite(cand) & (np.abs(cand.imag) <= 1e-6 * (1 + np.abs(cand))) & (np.abs(cand) <= bound)].real
    out = []
    for k in np.sort(cand):
        if any(abs(k - c["value"]) <= 1e-6 * max(nominal, abs(k)) for c in out):
            continue                            # a root pair's two sums (s + s*, s* + s)
        k, root = _refine_crossing(A0, A1, k)
        if abs(k) <= ZERO_GAIN * max(nominal, 1.0):
            k = 0.0                             # an open-loop root on the axis: the integrator, an undamped mode
        if root is None or abs(k) > bound or abs(root.real) > AXIS_TOLERANCE * np.max(np.abs(A0 + k * A1)):
            continue                            # two real roots +-a, not a root on the axis
        if any(abs(k - c["value"]) <= 1e-9 * max(nominal, abs(k)) for c in out):
            continue
        step = 1e-6 * max(nominal, abs(k))
        rhp = [int(np.sum(np.linalg.eigvals(A0 + x * A1).real > 0)) for x in (k - step, k + step)]
        out.append({"value": float(k), "omega": float(abs(root.imag)), "rhp_below": rhp[0], "rhp_above": rhp[1]})
    return sorted(out, key=lambda c: c["value"])


def _refine_crossing(A0, A1, k, iterations=8):
    """Newton on Re(root nearest the axis) of ``A0 + k A1``; (k, that root) or (k, None)."""
    root = None
    for _ in range(iterations):
        lam, vl, vr = scipy.linalg.eig(A0 + k * A1, left=True, right=True)
        i = int(np.argmin(np.abs(lam.real)))
        root = lam[i]
        d = (vl[:, i].conj() @ A1 @ vr[:, i]) / (vl[:, i].conj() @ vr[:, i])
        if d.real == 0 or not np.isfinite(d):
            return k, None
        dk = -root.real / d.real
        if not np.isfinite(k + dk):                # diverged: no crossing to refine here
            return k, None
        k += dk
        if abs(dk) <= 1e-15 * max(1.0, abs(k)):
            break
    lam = np.linalg.eigvals(A0 + k * A1)
    return k, lam[np.argmin(np.abs(lam.real))]


def stable_range(crossings, nominal, stable):
    """The interval of a parameter around ``nominal`` in which the closed loop stays stable.

    Parameters
    ----------
    crossings : list of dict
        :func:`axis_crossings`.
    nominal : float
    stable : bool
        Whether the closed loop is stable at ``nominal``.

    Returns
    -------
    (low, high) : floats, -inf/inf where no crossing bounds it; None when not stable at the
        nominal (no stable interval contains it).
    """
    if not stable:
        return None
    values = np.array([c["value"] for c in crossings])
    below, above = values[values < nominal], values[values > nominal]
    return (float(below.max()) if below.size else -np.inf, float(above.min()) if above.size else np.inf)


# --- departure angles (section 4.2.2.3, step 5) --------------------------------------------------

#: open-loop poles with a damping ratio below this are lightly damped: the parasitic modes have
#: "damping ratios of a few percent at most" against 0.3-0.7 for a servo (section 4.2)
LIGHTLY_DAMPED = 0.1


def departure_angle(pole, poles, zeros, gain=1.0):
    """Direction [deg] in which the root locus of ``1 + K GH(s) = 0``, K > 0, leaves a simple pole (eq 41).

    ``theta = 180 - sum_j arg(p_k - p_j) + sum_i arg(p_k - z_i)``, the sums over the other
    poles and all the zeros, measured counterclockwise from the 3 o'clock position; a negative
    leading ``gain`` of GH adds 180 deg (the locus of -|K| is the positive-feedback one, eq 40).

    Parameters
    ----------
    pole : complex
        p_k [rad/s]; one occurrence is taken out of ``poles``.
    poles, zeros : array_like, complex
        All poles and zeros of GH [rad/s].
    gain : float
        Leading coefficient of GH (its sign is what counts).

    Returns
    -------
    float
        In (-180, 180] [deg].

    Examples
    --------
    A lightly damped pair with a zero pair above it (the locus bends up toward the zero):

    >>> round(departure_angle(-0.1 + 2j, [-0.1 + 2j, -0.1 - 2j], [-0.1 + 3j, -0.1 - 3j]), 6)
    90.0
    """
    poles = np.asarray(poles, complex)
    others = np.delete(poles, np.argmin(np.abs(poles - pole)))
    theta = (np.pi - np.sum(np.angle(pole - others)) + np.sum(np.angle(pole - np.asarray(zeros, complex)))
             + (np.pi if gain < 0 else 0.0))
    return float(np.degrees(np.angle(np.exp(1j * theta))))


def departure_angles(loop, threshold=LIGHTLY_DAMPED):
    """Departure angles of the root locus from the lightly damped open-loop poles, per sample.

    As the loop gain rises from 0 (K_A in Figure 6), a closed-loop root leaves each simple pole
    ``p_k`` of GH along ``-r_k``, ``r_k = (C v_k)(w_k^H B)/(w_k^H v_k)`` the residue of GH at
    ``p_k`` (v, w its right and left eigenvectors): first-order eigenvalue perturbation of
    ``A - K B C``, the same direction as eq 41 gives from the poles and zeros, without
    computing the zeros.

    Parameters
    ----------
    loop : Loop
        The loop broken at the error (:func:`~dispersion.vehicle.assembly.open_loop`), (N, ...).
    threshold : float
        Poles with Im > 0 and damping ratio below this are reported (:data:`LIGHTLY_DAMPED`).

    Returns
    -------
    list (N) of list of dict
        Per sample, one dict per such pole, by frequency: ``mode`` (the block with the largest
        participation in the pole), ``pole`` (complex, rad/s), ``damping``, ``angle_deg`` in
        (-180, 180] (NaN for a pole GH does not see: zero residue) and ``residue``.
    """
    out = []
    for k in range(loop.A.shape[0]):
        A, B, C = loop.A[k], loop.B[k], loop.C[k]
        lam, vl, vr = scipy.linalg.eig(A, left=True, right=True)
        rows = []
        for i in np.argsort(np.abs(lam)):
            p = lam[i]
            zeta = -p.real / abs(p) if abs(p) > 0 else 1.0
            if p.imag <= 0 or zeta >= threshold:
                continue
            v, w = vr[:, i], vl[:, i]
            wv = w.conj() @ v
            r = (C @ v) * (w.conj() @ B) / wv
            seen = abs(r) > 1e-12 * np.linalg.norm(C) * np.linalg.norm(B) * np.linalg.norm(v) * np.linalg.norm(w) / abs(wv)
            share = np.abs(v * w.conj())
            mode = max(loop.layout.blocks, key=lambda b: share[list(b[1])].sum())[0]
            rows.append({"mode": mode, "pole": complex(p), "damping": float(zeta),
                         "angle_deg": float(np.degrees(np.angle(-r))) if seen else float("nan"),
                         "residue": complex(r)})
        out.append(rows)
    return out

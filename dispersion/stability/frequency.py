"""Open-loop frequency response GH(j omega) from the closed-loop modes, on a grid that cannot miss.

Breaking the loop at the error signal (eq 195), the closed loop is
``A_cl = A - B (1 + D)^-1 C`` and the sensitivity ``S = 1/(1 + GH)`` is

    S(s) = 1/(1 + D) - sum_i rho_i / (s - lambda_i),
    rho_i = (C V)_i (V^-1 B)_i / (1 + D)^2,

with ``A_cl = V diag(lambda) V^-1``: the eigen-decomposition that labels
the roots also gives GH at O(n) per frequency and sample, with no matrix
solve, and a mode the loop neither excites nor senses has rho = 0 and drops
out exactly. Open-loop poles and closed-loop roots on the imaginary axis
(integrators, undamped modes) are moved a hair into the left half-plane,
the usual indentation of the Nyquist contour (Figure 8).
"""
import numpy as np

#: relative shift that indents open-loop poles on the imaginary axis
AXIS_SHIFT = 1e-7
#: local frequency offsets around each lightly damped root, in units of |Re s|
LOCAL_OFFSETS = np.array([-1.0, 0.0, 1.0])
#: offsets in units of the distance from a pole to the nearest closed-loop root (and back); the
#: crossings need none (dispersion.stability.bounds settles every interval), these place the
#: complex gain margin's search about a dipole's loop
DIPOLE_OFFSETS = np.array([-1.0, 1.0])


def origin_tolerance(poles):
    """Poles with |s| below this count as at the origin [rad/s], (N,)."""
    return 1e-6 * (1.0 + np.max(np.abs(poles), axis=-1))


def _indent(z, tol):
    mag = np.abs(z)
    at_origin = mag < tol
    on_axis = (np.abs(z.real) <= 1e-9 * mag) & ~at_origin
    out = np.where(at_origin, -1e-6 * tol + 0j, z)
    return np.where(on_axis, -AXIS_SHIFT * mag + 1j * z.imag, out)


def indent(roots_cl, poles_ol):
    """Indent open-loop poles and closed-loop roots on the jw axis into the LHP.

    Poles and roots at the origin (below :func:`origin_tolerance`) become
    ``-1e-6 tol``; those with |Re| <= 1e-9 |s| get Re = -AXIS_SHIFT |s|. A
    closed-loop root on the axis (a marginal system) then counts as not in
    the right half-plane, as Z does.

    Returns
    -------
    roots_cl, poles_ol : ndarray, complex, (N, n)
    """
    tol = origin_tolerance(poles_ol)[:, None]
    return _indent(roots_cl, tol), _indent(poles_ol, tol)


def modal_residues(wb, cv, D):
    """Residues rho_i of the sensitivity S = 1/(1 + GH) at the closed-loop roots, (N, n).

    ``rho_i = (C V)_i (V^-1 B)_i / (1 + D)^2`` from the modal projections of
    :func:`~dispersion.stability.roots.closed_loop_modes`.
    """
    return wb * cv / ((1.0 + D) ** 2)[:, None]


#: above this |GH| the product form is used (S is small there and the modal sum loses digits)
LARGE_GAIN = 1e3


def _product_fallback(s, gh, roots, d, poles):
    """Replace GH where |GH| > LARGE_GAIN by the product form (see :func:`loop_gain`)."""
    r, c = np.nonzero(~(np.abs(gh) <= LARGE_GAIN))
    if r.size:
        z = s[r, c][:, None]
        gh[r, c] = (1.0 + d[r]) * np.prod((z - roots[r]) / (z - poles[r]), axis=-1) - 1.0
    return gh


def loop_gain(s, roots, residues, d, poles):
    """GH(s) of each sample from its closed-loop roots, modal residues and poles.

    Parameters
    ----------
    s : ndarray, complex, (N, K)
        Points of the s-plane.
    roots, residues : ndarray, complex, (N, n)
        Closed-loop roots (indented) and :func:`modal_residues`.
    d : ndarray, (N,)
        Feedthrough of GH (zero for a strictly proper loop).
    poles : ndarray, complex, (N, n)
        Indented open-loop poles.

    Returns
    -------
    ndarray, complex, (N, K)

    Notes
    -----
    The modal sum for S = 1/(1 + GH) is used where |GH| <= LARGE_GAIN.
    Elsewhere (near open-loop poles, the origin included) S is small and
    ``1 + GH = (1 + D) prod(s - roots) / prod(s - poles)`` is used instead: it
    keeps full relative accuracy there and follows the indentation of the
    poles on the axis.
    """
    sens = np.broadcast_to((1.0 / (1.0 + d))[:, None], s.shape).astype(complex)
    for k in range(roots.shape[-1]):             # loop over modes, not samples
        sens = sens - residues[:, k:k + 1] / (s - roots[:, k:k + 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        gh = 1.0 / sens - 1.0
    return _product_fallback(s, gh, roots, d, poles)


def lowest_frequency(roots_cl, poles_ol):
    """Bottom of the main log grid: 0.02 x the slowest root or pole off the origin [rad/s], (N,)."""
    mag = np.abs(np.concatenate([roots_cl, poles_ol], axis=-1))
    tol = origin_tolerance(poles_ol)[:, None]
    lo = np.min(np.where(mag > tol, mag, np.inf), axis=-1)
    return 0.02 * np.where(np.isfinite(lo), lo, 1.0)


def frequency_grid(roots_cl, poles_ol, base_points=96, pairs=None):
    """Per-sample frequencies [rad/s] that resolve every lightly damped root and dipole.

    The grid is where the search starts: :func:`~dispersion.stability.bounds.settled_response`
    adds the frequencies that leave no crossing between its points.

    A log grid of ``base_points`` from well below the slowest to well above
    the fastest root (each sample its own span, so a sample's grid does not
    depend on the batch), plus, around the frequency of every root and pole
    in the upper half-plane, points at ``LOCAL_OFFSETS`` of |Re s| (the
    middle one on the damped frequency, where a lightly damped pole peaks)
    and at ``DIPOLE_OFFSETS`` of the distance to the nearest root of the
    other set (pole to closed-loop root and back), which spans the loop a
    pole-zero dipole draws even when it is undamped. The first column is
    omega = 0.

    Parameters
    ----------
    roots_cl, poles_ol : ndarray, complex, (N, n)
        Closed-loop roots and open-loop poles, indented (:func:`indent`).
    base_points : int
    pairs : int, optional
        How many oscillatory modes the model can have (rigid body, each slosh
        and bending mode, servo, filter pairs); local points go to that many
        roots of each set, plus one. Default: half the states.

    Returns
    -------
    ndarray, (N, K), sorted along the last axis
    """
    N = roots_cl.shape[0]
    w_lo = lowest_frequency(roots_cl, poles_ol)
    w_hi = 30.0 * np.maximum(np.max(np.abs(np.concatenate([roots_cl, poles_ol], axis=-1)), axis=-1), 50 * w_lo)
    t = np.linspace(0.0, 1.0, base_points)
    base = w_lo[:, None] * (w_hi / w_lo)[:, None] ** t
    # a few points per decade below the slowest root, down to the indentation scale
    floor = np.geomspace(1e-4, 1.0, 5)[None, :] * w_lo[:, None]
    parts = [np.zeros((N, 1)), floor, base]
    for own, other in ((roots_cl, poles_ol), (poles_ol, roots_cl)):
        h = min(own.shape[-1], (own.shape[-1] // 2 if pairs is None else pairs) + 1)
        idx = np.argsort(-own.imag, axis=-1)[:, :h]
        top = np.take_along_axis(own, idx, -1)
        sigma = np.maximum(np.abs(top.real), 1e-9 * np.abs(top) + 1e-12)
        dist = np.min(np.abs(top[..., None] - other[:, None, :]), axis=-1)
        pts = np.concatenate([top.imag[..., None] + sigma[..., None] * LOCAL_OFFSETS,
                              top.imag[..., None] + dist[..., None] * DIPOLE_OFFSETS], axis=-1)
        parts.append(np.abs(pts).reshape(N, -1))
    grid = np.concatenate(parts, axis=-1)
    grid = np.where((grid > 0) | (np.arange(grid.shape[-1]) == 0), grid, w_lo[:, None])
    return np.sort(grid, axis=-1)

"""Open-loop frequency response GH(j omega) from roots, on a grid that cannot miss.

Breaking the loop at the error signal (eq 195) with the closed loop
``A_cl = A_ol - B (1 + D)^-1 C`` gives, for the same state vector,

    1 + GH(s) = (1 + D) det(sI - A_cl) / det(sI - A_ol),

so GH follows from the closed-loop roots and the open-loop poles at O(n)
per frequency and sample, with no matrix solve. Open-loop poles on the
imaginary axis (integrators, undamped modes) are moved a hair into the left
half-plane, which is the usual indentation of the Nyquist contour (Figure 8)
and keeps the curve finite.
"""
import numpy as np

#: relative shift that indents open-loop poles on the imaginary axis
AXIS_SHIFT = 1e-7
#: local frequency offsets around each lightly damped root, in units of |Re s|
LOCAL_OFFSETS = np.array([-1.0, 0.0, 1.0])


def origin_tolerance(poles):
    """Poles with |s| below this count as at the origin [rad/s], (N,)."""
    return 1e-6 * (1.0 + np.max(np.abs(poles), axis=-1))


def indent_axis_poles(poles):
    """Move open-loop poles on (or, numerically, next to) the jw axis into the LHP.

    Parameters
    ----------
    poles : ndarray, complex, (N, n)

    Returns
    -------
    ndarray, complex, (N, n)
        Poles at the origin become ``-1e-6 tol``; poles with
        |Re| <= 1e-9 |s| get Re = -AXIS_SHIFT |s|.
    """
    tol = origin_tolerance(poles)[:, None]
    mag = np.abs(poles)
    at_origin = mag < tol
    on_axis = (np.abs(poles.real) <= 1e-9 * mag) & ~at_origin
    out = np.where(at_origin, -1e-6 * tol + 0j, poles)
    return np.where(on_axis, -AXIS_SHIFT * mag + 1j * poles.imag, out)


def loop_gain(s, roots_cl, poles_ol, d):
    """GH(s) of each sample from its closed-loop roots and open-loop poles.

    Parameters
    ----------
    s : ndarray, complex, (N, K)
        Points of the s-plane (j omega for the frequency response).
    roots_cl, poles_ol : ndarray, complex, (N, n)
    d : ndarray, (N,)
        Feedthrough of GH (zero for a strictly proper loop).

    Returns
    -------
    ndarray, complex, (N, K)
    """
    ratio = np.ones(s.shape, complex)
    for k in range(roots_cl.shape[-1]):          # loop over states, not samples
        ratio *= (s - roots_cl[:, k:k + 1]) / (s - poles_ol[:, k:k + 1])
    return (1.0 + d)[:, None] * ratio - 1.0


def frequency_grid(roots_cl, poles_ol, points_per_decade=20):
    """Per-sample frequencies [rad/s] that resolve every lightly damped root.

    A log grid from well below the slowest to well above the fastest root,
    plus ``LOCAL_OFFSETS`` of |Re s| around the frequency of every root and
    pole in the upper half-plane (the middle one on the damped frequency,
    where a lightly damped pole peaks), so a bending pole with 0.5 %
    damping gets points across its half-power width. The first column is
    omega = 0.

    Parameters
    ----------
    roots_cl, poles_ol : ndarray, complex, (N, n)
        Closed-loop roots and (indented) open-loop poles.

    Returns
    -------
    ndarray, (N, K), sorted along the last axis
    """
    both = np.concatenate([roots_cl, poles_ol], axis=-1)
    mag = np.abs(both)
    tol = origin_tolerance(poles_ol)[:, None]
    lo = np.min(np.where(mag > tol, mag, np.inf), axis=-1)
    lo = np.where(np.isfinite(lo), lo, 1.0)
    hi = np.max(mag, axis=-1)
    w_lo, w_hi = 0.02 * lo, 30.0 * np.maximum(hi, lo)
    decades = np.log10(w_hi / w_lo)
    nb = int(np.ceil(points_per_decade * np.max(decades)))
    t = np.linspace(0.0, 1.0, nb)
    base = w_lo[:, None] * (w_hi / w_lo)[:, None] ** t
    # a few points per decade below the slowest root, down to the indentation scale
    floor = np.geomspace(1e-4, 1.0, 9)[None, :] * w_lo[:, None]
    # local points around every upper-half-plane root and pole
    h = both.shape[-1] // 2 + 1
    top = -np.sort(-both.imag, axis=-1)[:, :h]
    idx = np.argsort(-both.imag, axis=-1)[:, :h]
    sigma = np.abs(np.take_along_axis(both.real, idx, axis=-1))
    sigma = np.maximum(sigma, 1e-9 * np.abs(top) + 1e-12)
    local = np.abs(top[..., None] + sigma[..., None] * LOCAL_OFFSETS).reshape(len(both), -1)
    local = np.where(local > 0, local, w_lo[:, None])
    grid = np.concatenate([np.zeros((len(both), 1)), floor, base, local], axis=-1)
    return np.sort(grid, axis=-1)

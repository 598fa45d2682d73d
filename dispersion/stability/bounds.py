"""Bounds on the sensitivity between grid frequencies: a grid on which no crossing can hide.

The margins are read off the sensitivity ``S = 1/(1 + GH)`` in its modal form

    S(j w) = 1/(1 + D) + sum_k T_k(w),    T_k(w) = -rho_k / (j w - lambda_k),

(:mod:`dispersion.stability.frequency`). In ``S`` every event a margin depends on is linear:

- a phase crossover (GH = -a real, eq 62) is ``Im S = 0``: the high-side gain margin's at
  ``S = 1/(1 - a) > 1``, the low side's at ``S < 0``;
- a gain crossover ``|GH| = 1`` is ``Re S = 1/2``, with ``Im S`` giving the phase margin;

and each ``T_k`` traces, as w runs over the real line, a circle through the origin (centre
``-rho_k / (2 alpha_k)``, radius ``|rho_k| / (2 |alpha_k|)``, ``alpha_k = -Re lambda_k``), so the
range of ``Re T_k`` and ``Im T_k`` over any frequency interval is exact: the values at its ends,
widened to the circle's extreme where the interval holds the frequency that reaches it. Summed
over the modes, these give a box that holds ``S`` on the whole interval, without sampling it.

An interval of the grid is *settled* when, for every margin it could still change, either the
event cannot occur in it (its box misses ``Im S = 0`` or ``Re S = 1/2``, or every crossing it
could hold is farther from marginal than one already bracketed elsewhere: branch and bound; for
the Nyquist count, a box of S wholly below 0 or wholly above it, where crossings cancel in
pairs or do not count), or the quantity is strictly monotone on it, so that it holds at most
one crossing and the sign change at its ends brackets it. Monotony follows from the derivative
at the interval's midpoint and the bound
``|d^2 S / d w^2| <= sum 2 |rho_k| / dist(lambda_k, j [w_a, w_b])^3``.

The complex gain margin's verdict is settled too: while every point found is clear of the zone
(distance >= 1), an interval stays open while a lower bound of the zone distance on it (first
order from the box, then third-order Taylor about the midpoint, :func:`_zone_taylor_bound`) is
below 1. On request (``zone_tolerance``) its value is settled as well: an interval then also
stays open while that bound is more than the tolerance below the smallest distance found.

Intervals that are not settled are split at their midpoint until every interval is settled or
``MAX_DEPTH`` halvings (or ``MAX_EXTRA`` new points) leave one unsettled (counted: a root on
the jw axis, where the loop passes through -1, is the usual cause). Midpoints the crossings
needed join the grid; those only the zone needed do not, and the closest approach found is
returned with the interval about it.

A pair of crossings between two grid points, the way a margin used to be missed next to a
lightly damped pole-zero dipole, is therefore impossible: any interval that could hold one is
either monotone or split.
"""
import numpy as np
from numba import njit

from dispersion.stability.frequency import _product_fallback
from dispersion.stability.margins import S_AT_HUGE, S_AT_TINY
from dispersion.stability.zone import DB_PER_NEPER, Ellipse

#: halvings of a grid interval before it is left unsettled
MAX_DEPTH = 40
#: new frequencies per sample before the rest are left unsettled
MAX_EXTRA = 400


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _term(w, lr, li, rr, ri):
    """T = -rho / (j w - lambda), as (Re, Im)."""
    a = -lr
    b = w - li
    den = a * a + b * b
    return -(rr * a + ri * b) / den, -(ri * a - rr * b) / den


@njit(cache=True, nogil=True, error_model="numpy")
def _circle_extremes(lr, li, rr, ri, out):
    """Frequencies at which each T_k reaches its circle's top, bottom, right and left [rad/s].

    ``out[k] = (w_top, w_bottom, w_right, w_left, centre_re, centre_im, radius)``; a frequency is
    inf where that extreme is the origin, reached only as w -> +-inf.
    """
    for k in range(lr.shape[0]):
        a = -lr[k]
        cr = -rr[k] / (2.0 * a)
        ci = -ri[k] / (2.0 * a)
        R = np.hypot(rr[k], ri[k]) / (2.0 * abs(a))
        out[k, 4] = cr
        out[k, 5] = ci
        out[k, 6] = R
        for e in range(4):
            pr = cr + (R if e == 2 else (-R if e == 3 else 0.0))
            pi = ci + (R if e == 0 else (-R if e == 1 else 0.0))
            p2 = pr * pr + pi * pi
            if not p2 > 1e-24 * R * R:
                out[k, e] = np.inf
            else:
                out[k, e] = li[k] + (rr[k] * pi - ri[k] * pr) / p2


@njit(cache=True, nogil=True, error_model="numpy")
def _box(wa, wb, lr, li, rr, ri, ext, s0, box):
    """Box (re_lo, re_hi, im_lo, im_hi) that holds S(j w) for every w in [wa, wb].

    Each term's range is the hull of its end values, widened to its circle's extreme where
    the interval holds the frequency that reaches it (``ext``, :func:`_circle_extremes`).
    """
    box[0] = box[1] = s0
    box[2] = box[3] = 0.0
    size = abs(s0)
    for k in range(lr.shape[0]):
        ar, ai = _term(wa, lr[k], li[k], rr[k], ri[k])
        br, bi = _term(wb, lr[k], li[k], rr[k], ri[k])
        e = ext[k]
        lo_r = e[4] - e[6] if wa < e[3] < wb else min(ar, br)
        hi_r = e[4] + e[6] if wa < e[2] < wb else max(ar, br)
        lo_i = e[5] - e[6] if wa < e[1] < wb else min(ai, bi)
        hi_i = e[5] + e[6] if wa < e[0] < wb else max(ai, bi)
        box[0] += lo_r
        box[1] += hi_r
        box[2] += lo_i
        box[3] += hi_i
        size += max(abs(lo_r), abs(hi_r)) + max(abs(lo_i), abs(hi_i))
    slack = 1e-13 * size                        # rounding of the sums
    box[0] -= slack
    box[1] += slack
    box[2] -= slack
    box[3] += slack


@njit(cache=True, nogil=True, error_model="numpy")
def _midpoint(wa, wb, lr, li, rr, ri, s0):
    """S, dS/dw and d^2 S/dw^2 at the midpoint m of [wa, wb]
    (``dT/dw = j rho/(j w - lambda)^2``, ``d^2 T/dw^2 = 2 rho/(j w - lambda)^3``)."""
    m = 0.5 * (wa + wb)
    s = complex(s0, 0.0)
    ds = 0j
    dds = 0j
    for k in range(lr.shape[0]):
        rho = complex(rr[k], ri[k])
        inv = 1.0 / complex(-lr[k], m - li[k])
        s -= rho * inv
        ds += 1j * rho * inv * inv
        dds += 2.0 * rho * inv * inv * inv
    return m, s, ds, dds


@njit(cache=True, nogil=True, error_model="numpy")
def _zone_distance(sr, si, kind, qa, qb, qc):
    """Normalised zone distance of GH = 1/S - 1 (kind 0: ellipse in (dB, deg) of ln(-1/GH); 1: eq 80)."""
    s2 = sr * sr + si * si
    gr = sr / s2 - 1.0
    gi = -si / s2
    if kind == 1:
        return np.sqrt(((gr + 1.25) / 0.75) ** 2 + (gi / 0.5815) ** 2)
    g2 = gr * gr + gi * gi                       # -1/GH
    zr, zi = -gr / g2, gi / g2
    u = DB_PER_NEPER * 0.5 * np.log(zr * zr + zi * zi)
    v = np.degrees(np.arctan2(zi, zr))
    return np.sqrt(max(qa * u * u + qb * u * v + qc * v * v, 0.0))


@njit(cache=True, nogil=True, error_model="numpy")
def _zone_lower_bound(box, kind, qa, qb, qc, lip):
    """Lower bound of the zone distance over a box of S values.

    From the distance at the box's centre less its Lipschitz constant times the change of
    ln(-1/GH) (eq 80: of GH) over the disk round the box; where that disk comes near S = 0 or
    S = 1 (|GH| very large or very small), from the gain alone.
    """
    cr = 0.5 * (box[0] + box[1])
    ci = 0.5 * (box[2] + box[3])
    r = 0.5 * np.hypot(box[1] - box[0], box[3] - box[2])
    s_abs = np.hypot(cr, ci)
    s1_abs = np.hypot(cr - 1.0, ci)
    if kind == 1:
        if s_abs > r:
            return _zone_distance(cr, ci, 1, qa, qb, qc) - r / (s_abs * (s_abs - r)) / 0.5815
        return (1.0 / (s_abs + r) - 1.0 - 1.25) / 0.75          # |GH| >= 1/|S| - 1
    if s_abs <= r or s1_abs <= r:
        # |-1/GH| = |S/(S - 1)| is bounded away from 1 on one side, or nothing is known
        gain_only = np.sqrt(max(qa - qb * qb / (4.0 * qc), 0.0))
        z_max = (s_abs + r) / max(s1_abs - r, 0.0) if s1_abs > r else np.inf
        z_min = max(s_abs - r, 0.0) / (s1_abs + r)
        if z_max < 1.0:
            return -gain_only * DB_PER_NEPER * np.log(z_max)
        if z_min > 1.0:
            return gain_only * DB_PER_NEPER * np.log(z_min)
        return -np.inf
    dz = r / ((s_abs - r) * (s1_abs - r))     # |d ln(S/(S-1))| over the disk
    s2 = cr * cr + ci * ci
    gr, gi = cr / s2 - 1.0, -ci / s2
    g2 = gr * gr + gi * gi
    zr, zi = -gr / g2, gi / g2
    u = DB_PER_NEPER * 0.5 * np.log(zr * zr + zi * zi)
    v0 = np.degrees(np.arctan2(zi, zr))
    # the phase is on its principal branch: the neighbouring sheets bound its jump
    best = np.inf
    for v in (v0 - 360.0, v0, v0 + 360.0):
        best = min(best, np.sqrt(max(qa * u * u + qb * u * v + qc * v * v, 0.0)))
    return best - lip * dz


@njit(cache=True, nogil=True, error_model="numpy")
def _slope_bounds(wa, wb, lr, li, rho_abs):
    """Bounds on |S'|, |S''| and |S'''| (d/dw) over [wa, wb]: sums of ``|rho| / d^2``,
    ``2 |rho| / d^3`` and ``6 |rho| / d^4``, d the distance from each root to j [wa, wb]."""
    s1, s2, s3 = 0.0, 0.0, 0.0
    for k in range(lr.shape[0]):
        gap = max(0.0, wa - li[k], li[k] - wb)
        inv = 1.0 / (lr[k] * lr[k] + gap * gap)
        t = rho_abs[k] * inv
        s1 += t
        s2 += 2.0 * t * np.sqrt(inv)
        s3 += 6.0 * t * inv
    return s1, s2, s3


@njit(cache=True, nogil=True, error_model="numpy")
def _zone_taylor_bound(box, s, ds, dds, h, s1, s2, s3, kind, zq):
    """Lower bound of the zone distance over an interval of width ``h`` about its midpoint m.

    The distance squared is a quadratic form ``f = zeta^T Q zeta`` of ``zeta = ln(S/(S - 1))``
    (kind 0: the gain and phase of -1/GH in nepers and radians) or ``zeta = GH + 1.25`` (kind 1,
    eq 80), analytic in w where the box of S keeps clear of 0 and 1. The value and first two
    derivatives of ``f`` at m follow exactly from ``S``, ``S'`` and ``S''`` there (``s, ds, dds``);
    the third derivative is bounded on the interval through ``s1, s2, s3`` (bounds of the first
    three derivatives of S, :func:`_slope_bounds`) and ``|S| >= a``, ``|S - 1| >= b`` on the
    box's circumscribed disk (the third derivative of ln S is
    ``S'''/S - 3 S'' S'/S^2 + 2 S'^3/S^3``). Taylor's theorem then bounds ``f`` below by its
    quadratic at m less ``F3 (h/2)^3 / 6``. The sheets +-2 pi of the phase bound the distance
    where its principal branch jumps. -inf where the disk reaches 0 or 1.
    ``zq = (q11, q12, q22, largest eigenvalue)`` of Q in zeta's units.
    """
    cr = 0.5 * (box[0] + box[1])
    ci = 0.5 * (box[2] + box[3])
    r = 0.5 * np.hypot(box[1] - box[0], box[3] - box[2])
    a = np.hypot(cr, ci) - r
    if kind == 1:
        if not a > 0.0:
            return -np.inf
        z = 1.0 / s + 0.25
        dz = -ds / (s * s)
        ddz = -dds / (s * s) + 2.0 * ds * ds / (s * s * s)
        z1 = s1 / (a * a)
        z2 = s2 / (a * a) + 2.0 * s1 * s1 / a ** 3
        z3 = s3 / (a * a) + 6.0 * s2 * s1 / a ** 3 + 6.0 * s1 ** 3 / a ** 4
        sheets = 1
    else:
        b = np.hypot(cr - 1.0, ci) - r
        if not (a > 0.0 and b > 0.0):
            return -np.inf
        u = s - 1.0
        z = np.log(s / u)
        dz = ds / s - ds / u
        ddz = dds / s - ds * ds / (s * s) - dds / u + ds * ds / (u * u)
        z1 = s1 / (a * b)
        z2 = s2 * (1.0 / a + 1.0 / b) + s1 * s1 * (1.0 / a ** 2 + 1.0 / b ** 2)
        z3 = (s3 * (1.0 / a + 1.0 / b) + 3.0 * s2 * s1 * (1.0 / a ** 2 + 1.0 / b ** 2)
              + 2.0 * s1 ** 3 * (1.0 / a ** 3 + 1.0 / b ** 3))
        sheets = 3
    q11, q12, q22, lam = zq[0], zq[1], zq[2], zq[3]
    x = 0.5 * h
    best = np.inf
    for k in range(sheets):
        zr = z.real
        zi = z.imag + ((k - 1) * 2.0 * np.pi if sheets == 3 else 0.0)
        qzr, qzi = q11 * zr + q12 * zi, q12 * zr + q22 * zi          # Q zeta
        f = zr * qzr + zi * qzi
        df = 2.0 * (qzr * dz.real + qzi * dz.imag)
        ddf = 2.0 * (q11 * dz.real ** 2 + 2.0 * q12 * dz.real * dz.imag + q22 * dz.imag ** 2
                     + qzr * ddz.real + qzi * ddz.imag)
        root_f_max = np.sqrt(max(f, 0.0)) + np.sqrt(lam) * z1 * x
        f3 = 6.0 * lam * z1 * z2 + 2.0 * root_f_max * np.sqrt(lam) * z3
        # the least of f + df t + ddf t^2 / 2 over |t| <= x
        lower = min(f - df * x, f + df * x) + 0.5 * ddf * x * x
        if ddf > 0.0 and abs(df) < ddf * x:
            lower = f - 0.5 * df * df / ddf
        lower -= f3 * x ** 3 / 6.0
        best = min(best, np.sqrt(max(lower, 0.0)))
    return best


@njit(cache=True, nogil=True, error_model="numpy")
def _grid_boxes(omega, lr, li, rr, ri, s0, ext, s_out):
    """S on the grid and the box of every grid interval, mode by mode (the inner loops vectorise).

    Each term's range over an interval is the hull of its end values, widened to its circle's
    extreme where the interval holds the frequency that reaches it (found by bisection). The
    slack for rounding is one per sample: every term lies on its circle, within ``|c| + R``.
    """
    n = lr.shape[0]
    K = omega.shape[0]
    boxes = np.empty((max(K - 1, 0), 4))
    sr = np.full(K, s0)
    si = np.zeros(K)
    tr = np.empty(K)
    ti = np.empty(K)
    boxes[:, 0] = s0
    boxes[:, 1] = s0
    boxes[:, 2] = 0.0
    boxes[:, 3] = 0.0
    size = abs(s0)
    for k in range(n):
        a = -lr[k]
        a2 = a * a
        pa = rr[k] * a
        qa = ri[k] * a
        for j in range(K):
            b = omega[j] - li[k]
            inv = 1.0 / (a2 + b * b)
            tr[j] = -(pa + ri[k] * b) * inv
            ti[j] = -(qa - rr[k] * b) * inv
            sr[j] += tr[j]
            si[j] += ti[j]
        for j in range(K - 1):
            boxes[j, 0] += min(tr[j], tr[j + 1])
            boxes[j, 1] += max(tr[j], tr[j + 1])
            boxes[j, 2] += min(ti[j], ti[j + 1])
            boxes[j, 3] += max(ti[j], ti[j + 1])
        cr, ci, R = ext[k, 4], ext[k, 5], ext[k, 6]
        size += np.hypot(cr, ci) + R
        for e in range(4):
            w = ext[k, e]
            j = np.searchsorted(omega, w) - 1          # omega[j] < w <= omega[j + 1]
            if j < 0 or j >= K - 1 or not (omega[j] < w < omega[j + 1]):
                continue
            if e == 0:
                boxes[j, 3] += ci + R - max(ti[j], ti[j + 1])
            elif e == 1:
                boxes[j, 2] += ci - R - min(ti[j], ti[j + 1])
            elif e == 2:
                boxes[j, 1] += cr + R - max(tr[j], tr[j + 1])
            else:
                boxes[j, 0] += cr - R - min(tr[j], tr[j + 1])
    slack = 1e-13 * size
    for j in range(K):
        s_out[j] = complex(sr[j], si[j])
    for j in range(K - 1):
        boxes[j, 0] -= slack
        boxes[j, 1] += slack
        boxes[j, 2] -= slack
        boxes[j, 3] += slack
    return boxes


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _zone_bar(zone_best, tol):
    """What an interval's zone distance must be able to beat to stay open: the best found less
    ``tol``, and 1 (the zone's edge) while nothing found is inside, so that the verdict, in the
    zone or clear of it, is always settled."""
    return max(zone_best - tol, 1.0 if zone_best >= 1.0 else -np.inf)


@njit(cache=True, nogil=True, error_model="numpy")
def _settle_sample(omega, lr, li, rr, ri, s0, kind, qa, qb, qc, lip, zq, tol, s_out, rho_out, extra, s_extra,
                   rho_extra, closest):
    """Sensitivity on one sample's grid, the midpoints that settle its crossings (returned in
    ``extra``), and the closest approach found (``closest``: distance, frequency and the
    bracket about it); midpoints that only the zone needed stay out of the grid."""
    n = lr.shape[0]
    K = omega.shape[0]
    ext = np.empty((n, 7))
    _circle_extremes(lr, li, rr, ri, ext)
    boxes = _grid_boxes(omega, lr, li, rr, ri, s0, ext, s_out)
    # what is already bracketed bounds what an interval must beat to matter
    high, low, y_min, zone_best = S_AT_TINY, S_AT_HUGE, 0.0, np.inf
    j_best = 0
    for j in range(K):
        rho_out[j] = _zone_distance(s_out[j].real, s_out[j].imag, kind, qa, qb, qc) if omega[j] > 0 else np.inf
        if rho_out[j] < zone_best:
            zone_best, j_best = rho_out[j], j
    closest[0], closest[1] = zone_best, omega[j_best]
    closest[2], closest[3] = omega[max(j_best - 1, 0)], omega[min(j_best + 1, K - 1)]
    for j in range(K - 1):
        if omega[j + 1] > omega[j]:
            high, low, y_min = _bracketed(s_out[j], s_out[j + 1], boxes[j], high, low, y_min)
    # depth-first over the intervals that are not settled; a grid interval's box is at hand
    size = K + 2 * extra.shape[0] + 2
    stack_a = np.empty(size)
    stack_b = np.empty(size)
    stack_d = np.empty(size, np.int64)
    stack_c = np.empty(size, np.bool_)         # the interval's crossings are still open
    rho_abs = np.hypot(rr, ri)
    top = 0
    for j in range(K - 2, -1, -1):              # low frequencies first, where the margins are
        if omega[j + 1] > omega[j]:
            stack_a[top], stack_b[top], stack_d[top], stack_c[top] = omega[j], omega[j + 1], -1 - j, True
            top += 1
    used = 0
    zone_used = 0
    unsettled = 0
    box = np.empty(4)
    while top > 0:
        top -= 1
        wa, wb, depth = stack_a[top], stack_b[top], stack_d[top]
        if depth < 0:
            box[:] = boxes[-1 - depth]
            depth = 0
        else:
            _box(wa, wb, lr, li, rr, ri, ext, s0, box)
        crossings = stack_c[top]
        # a phase crossover that could beat the bracketed margins, or that the Nyquist count
        # needs: one with S < 0 paired with one of S > 0 leaves no sign change at the ends
        phase = crossings and (box[2] <= 0.0 <= box[3]) and (box[1] >= high or box[0] <= low or box[0] <= 0.0 <= box[1])
        gain = crossings and (box[0] <= 0.5 <= box[1]) and max(abs(box[2]), abs(box[3])) >= y_min
        bar = _zone_bar(zone_best, tol)
        zone = bar > -np.inf and _zone_lower_bound(box, kind, qa, qb, qc, lip) < bar
        if not (phase or gain or zone):
            continue
        m, sm, ds, dds = _midpoint(wa, wb, lr, li, rr, ri, s0)
        s1, s2, s3 = _slope_bounds(wa, wb, lr, li, rho_abs)
        half = 0.5 * (wb - wa) * s2 * (1.0 + 1e-12)
        if phase and abs(ds.imag) > half:
            phase = False                       # Im S monotone: one crossing at most
        if gain and abs(ds.real) > half:
            gain = False                        # Re S monotone
        if zone:
            zone = _zone_taylor_bound(box, sm, ds, dds, wb - wa, s1, s2, s3, kind, zq) < bar
        if not (phase or gain or zone):
            continue
        crossings = phase or gain
        full = used >= extra.shape[0] if crossings else zone_used >= extra.shape[0]
        if depth >= MAX_DEPTH or full or not (wa < m < wb):
            unsettled += 1
            continue
        rho_m = _zone_distance(sm.real, sm.imag, kind, qa, qb, qc)
        if crossings:
            extra[used], s_extra[used], rho_extra[used] = m, sm, rho_m
            used += 1
        else:
            zone_used += 1
        if rho_m < zone_best:
            zone_best = rho_m
            closest[0], closest[1], closest[2], closest[3] = rho_m, m, wa, wb
        for lo, hi in ((wa, m), (m, wb)):
            stack_a[top], stack_b[top], stack_d[top], stack_c[top] = lo, hi, depth + 1, crossings
            top += 1
    return used, unsettled


@njit(cache=True, nogil=True, error_model="numpy")
def _bracketed(sa, sb, box, high, low, y_min):
    """Tighten the thresholds with the crossings that an interval's end values bracket."""
    if sa.imag * sb.imag < 0.0:                 # a phase crossover with Re S in the box
        if box[0] > S_AT_TINY:
            high = max(high, box[0])
        if box[1] < S_AT_HUGE:
            low = min(low, box[1])
    if (sa.real - 0.5) * (sb.real - 0.5) < 0.0:  # a gain crossover with Im S in the box
        if box[2] > 0.0:
            y_min = max(y_min, box[2])
        elif box[3] < 0.0:
            y_min = max(y_min, -box[3])
    return high, low, y_min


@njit(cache=True, nogil=True, error_model="numpy")
def _settle(omega, lr, li, rr, ri, s0, kind, qa, qb, qc, lip, zq, tol, s_out, rho_out, extra, s_extra, rho_extra,
            closest, used, unsettled):
    for i in range(omega.shape[0]):
        used[i], unsettled[i] = _settle_sample(omega[i], lr[i], li[i], rr[i], ri[i], s0[i], kind,
                                               qa, qb, qc, lip, zq, tol, s_out[i], rho_out[i], extra[i],
                                               s_extra[i], rho_extra[i], closest[i])


def _zone_form(zone):
    """(kind, a, b, c, Lipschitz constant of the distance in ln(-1/GH), Q of
    :func:`_zone_taylor_bound`) for the kernel."""
    if isinstance(zone, str) and zone == "eq80":
        M = np.diag([1.0 / 0.75 ** 2, 1.0 / 0.5815 ** 2])
        return 1, 0.0, 0.0, 0.0, 0.0, np.array([M[0, 0], 0.0, M[1, 1], M[1, 1]])
    e = Ellipse.from_margins() if isinstance(zone, str) else zone
    scale = np.diag([DB_PER_NEPER, np.degrees(1.0)])
    M = scale @ np.array([[e.a, e.b / 2.0], [e.b / 2.0, e.c]]) @ scale
    lam = float(np.max(np.linalg.eigvalsh(M)))
    return 0, float(e.a), float(e.b), float(e.c), np.sqrt(lam), np.array([M[0, 0], M[0, 1], M[1, 1], lam])


def settled_grid(omega, roots, residues, d, zone="eq79", zone_tolerance=None):
    """Sensitivity on the grid, and the frequencies to add so that no crossing can hide.

    Parameters
    ----------
    omega : ndarray, (N, K)
        Sorted frequency grid [rad/s] (:func:`~dispersion.stability.frequency.frequency_grid`).
    roots, residues : ndarray, complex, (N, n)
        Indented closed-loop roots and modal residues of S
        (:func:`~dispersion.stability.frequency.modal_residues`).
    d : ndarray, (N,)
        Feedthrough of GH.
    zone : "eq79", "eq80" or Ellipse
        The zone of the complex gain margin.
    zone_tolerance : float, optional
        Also settle the closest approach to the zone to this much of its normalised distance.
        Without it only the verdict is settled (no interval is left that could enter the zone
        while every point found is clear of it) and the value is left to
        :func:`~dispersion.stability.zone.complex_gain_margin`'s refinement.

    Returns
    -------
    sens, rho : ndarray, (N, K)
        S(j omega) on the grid, and the zone distance there (inf at omega = 0).
    extra, sens_extra, rho_extra : ndarray, (N, E)
        Frequencies added for the crossings (NaN beyond each sample's count), S and the zone
        distance there.
    closest : ndarray, (N, 4)
        The smallest zone distance found, its frequency, and the interval about it [rad/s]
        (from the grid or from a midpoint only the zone needed, which is not returned in
        ``extra``).
    unsettled : ndarray, int, (N,)
        Intervals left unsettled at ``MAX_DEPTH`` or ``MAX_EXTRA``.
    """
    N, K = omega.shape
    kind, qa, qb, qc, lip, zq = _zone_form(zone)
    omega = np.ascontiguousarray(omega, float)
    sens = np.empty((N, K), complex)
    rho = np.empty((N, K))
    extra = np.empty((N, MAX_EXTRA))
    sens_extra = np.empty((N, MAX_EXTRA), complex)
    rho_extra = np.empty((N, MAX_EXTRA))
    closest = np.empty((N, 4))
    used = np.zeros(N, np.int64)
    unsettled = np.zeros(N, np.int64)
    parts = [np.ascontiguousarray(x, float) for x in (roots.real, roots.imag, residues.real, residues.imag)]
    tol = np.inf if zone_tolerance is None else float(zone_tolerance)
    _settle(omega, *parts, 1.0 / (1.0 + np.asarray(d, float)), kind, qa, qb, qc, lip, zq, tol,
            sens, rho, extra, sens_extra, rho_extra, closest, used, unsettled)
    E = int(used.max()) if N else 0
    beyond = np.arange(E) >= used[:, None]
    extra, sens_extra, rho_extra = (np.where(beyond, np.nan, x[:, :E]) for x in (extra, sens_extra, rho_extra))
    return sens, rho, extra, sens_extra, rho_extra, closest, unsettled


@njit(cache=True, nogil=True, error_model="numpy")
def _merge(omega, sens, rho, extra, s_extra, rho_extra, used, w_out, gh_out, rho_out):
    """Each sample's grid and added frequencies in one sorted row, with GH = 1/S - 1; the rest
    of the row repeats its last frequency."""
    N, K = omega.shape
    for i in range(N):
        order = np.argsort(extra[i, :used[i]])
        a, b, out = 0, 0, 0
        while a < K or b < used[i]:
            if b >= used[i] or (a < K and omega[i, a] <= extra[i, order[b]]):
                w, s, r = omega[i, a], sens[i, a], rho[i, a]
                a += 1
            else:
                k = order[b]
                w, s, r = extra[i, k], s_extra[i, k], rho_extra[i, k]
                b += 1
            den = s.real * s.real + s.imag * s.imag       # S = 0 at an open-loop pole: inf, replaced later
            w_out[i, out], gh_out[i, out], rho_out[i, out] = w, complex(s.real / den - 1.0, -s.imag / den), r
            out += 1
        for j in range(out, w_out.shape[1]):
            w_out[i, j], gh_out[i, j], rho_out[i, j] = w_out[i, out - 1], gh_out[i, out - 1], rho_out[i, out - 1]


def settled_response(omega, roots, residues, d, poles, zone="eq79", zone_tolerance=None):
    """GH(j omega) on the grid joined by the frequencies that settle it (:func:`settled_grid`).

    Parameters
    ----------
    omega : ndarray, (N, K)
        Sorted base grid [rad/s].
    roots, residues, d, poles
        As for :func:`~dispersion.stability.frequency.loop_gain` (indented).
    zone, zone_tolerance
        As for :func:`settled_grid`.

    Returns
    -------
    omega : ndarray, (N, K + E)
        The grid with the added frequencies, sorted; a sample with fewer than E repeats its
        last frequency (a zero-width interval, which no crossing search uses).
    gh : ndarray, complex, (N, K + E)
    rho : ndarray, (N, K + E)
        Zone distance of each point (inf at omega = 0).
    closest : ndarray, (N, 4)
        As for :func:`settled_grid`.
    unsettled : ndarray, int, (N,)
    """
    sens, rho, extra, sens_extra, rho_extra, closest, unsettled = settled_grid(omega, roots, residues, d, zone,
                                                                                zone_tolerance)
    N, K = omega.shape
    E = extra.shape[1]
    w_out, gh, rho_out = np.empty((N, K + E)), np.empty((N, K + E), complex), np.empty((N, K + E))
    _merge(np.ascontiguousarray(omega, float), sens, rho, np.ascontiguousarray(extra),
               np.ascontiguousarray(sens_extra), np.ascontiguousarray(rho_extra),
               np.sum(np.isfinite(extra), axis=1), w_out, gh, rho_out)
    return w_out, _product_fallback(1j * w_out, gh, roots, d, poles), rho_out, closest, unsettled

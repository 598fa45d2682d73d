"""Fly a batch of dispersed vehicles up through their wind profiles and record the loads.

Monograph sections 3.3.3, 4.2.4 and 4.3.2.2: each sample has its own
parameters and its own wind; both control planes are flown at once (the
along-track wind in pitch, the cross-track wind in yaw) with the same
vehicle, and the loads combine as vectors (section 3.3.3).

Numerics: each step is exact for the loop frozen at that time
(:mod:`dispersion.loads.discretize`, the wind linear over a step). The step
matrices are computed at segment ends (every table row and switch, at most
``segment`` apart) and interpolated linearly in between, so a step is one
batched matrix product that also yields the outputs. The nonlinearities:

* engine deflection limit: a (sample, plane) whose command is beyond the
  limit takes that step with the limit as a constant engine input, exactly
  (:class:`_LimitedSteps`); the engine also stops at the limit;
* integrator limit: at its limit and pushed outward the integrator holds
  still, again an exact step; it moves back the step its input changes sign
  (section 3.2.2, no memory);
* a filter switch carries the filter state so the command stays continuous;
* a sample whose own angle (psi - v/V, both planes combined: the angle of
  attack less the wind's) passes ``divergence_alpha`` (or goes non-finite)
  is ended and flagged, its peaks and flags kept as they were.

The wind angle of attack is ``alpha_w = w_n(h(t)) / V(t)`` (eq 1), with
``w_n`` the wind component normal to the flight path: the cross-track wind
in yaw, the along-track wind times sin(gamma) in pitch (a horizontal wind
along a climbing flight path is partly a head or tail wind).
"""
import dataclasses
from dataclasses import dataclass, field

import numpy as np

from dispersion.errors import ModelError
from dispersion.loads.discretize import discretize
from dispersion.loads.system import flythrough_system
from dispersion.loads.trajectory import (
    apply_dispersion, flight_path, interpolate_rows, nominal_parameters, start_time,
)
from dispersion.vehicle.assembly import filter_realization
from dispersion.winds.gusts import discrete_gust, in_plane_components

#: parameters that are the trajectory itself, not dispersed in a fly-through
TRAJECTORY = {"rigid_body.V"}

#: steps between refreshes of the interpolated step matrices (0.2 s at the largest step)
SUBSTEPS = 8

#: largest step [s]; and steps per period of the fastest oscillatory closed-loop mode
MAX_STEP = 0.025
STEPS_PER_PERIOD = 16


@dataclass
class Winds:
    """In-plane winds of a batch on one altitude grid.

    Attributes
    ----------
    altitude_m : ndarray, (G,)
        Increasing geometric altitudes [m].
    along, cross : ndarray, (N, G)
        Along-track (toward the flight direction) and cross-track (toward
        the right) wind [m/s]. Beyond the grid the end values hold.
    """

    altitude_m: np.ndarray
    along: np.ndarray
    cross: np.ndarray

    @property
    def n(self):
        return self.along.shape[0]


def in_plane_winds(altitude_m, u_ms, v_ms, azimuth_deg):
    """:class:`Winds` from east/north components (N, G) for a flight at ``azimuth_deg``."""
    along, cross = in_plane_components(np.atleast_2d(u_ms), np.atleast_2d(v_ms), azimuth_deg)
    return Winds(np.asarray(altitude_m, float), along, cross)


def add_gusts(winds, base_m, amplitude_ms, half_wavelength_m, yaw_plane, sign=1.0):
    """Superimpose one discrete 1 - cos gust per sample (eq 20 along altitude).

    Parameters are per sample, (N,) or scalars; ``yaw_plane`` True puts the
    gust in the cross-track wind, False in the along-track wind.
    """
    n = winds.n
    b = lambda x: np.broadcast_to(np.asarray(x, float), (n,))[:, None]
    g = np.broadcast_to(np.asarray(sign, float), (n,))[:, None] * discrete_gust(
        winds.altitude_m[None, :], b(base_m), b(amplitude_ms), b(half_wavelength_m))
    yaw = np.broadcast_to(np.asarray(yaw_plane, bool), (n,))[:, None]
    return Winds(winds.altitude_m, winds.along + np.where(yaw, 0.0, g), winds.cross + np.where(yaw, g, 0.0))


@dataclass
class FlyResult:
    """Per-sample loads of a fly-through (SI, radians; planes ordered pitch, yaw).

    Peaks are over the whole flight, or up to the divergence of a divergent
    sample. ``passed`` holds one boolean array per criterion; a criterion
    without a limit in the scenario is absent.
    """

    max_q_alpha: np.ndarray
    max_q_alpha_time: np.ndarray
    max_q_alpha_altitude: np.ndarray
    max_q_alpha_plane: np.ndarray
    max_alpha: np.ndarray
    max_alpha_plane: np.ndarray
    max_engine_deflection: np.ndarray
    max_engine_deflection_plane: np.ndarray
    engine_limited: np.ndarray
    integrator_limited: np.ndarray
    bending_moment_ratio: np.ndarray         # (N, S)
    bending_moment_ratio_time: np.ndarray    # (N, S)
    drift: np.ndarray                        # (N, 2) lateral displacement at the end (or at divergence)
    divergent: np.ndarray
    divergence_time: np.ndarray
    passed: dict
    stations: tuple
    engine_limit: float
    q_alpha_limit: object
    step: float
    segments: int
    start_time: float
    end_time: float
    histories: dict = field(default_factory=dict)

    @property
    def max_bending_moment_ratio(self):
        """Largest ratio over all stations, (N,); 0 without stations."""
        r = self.bending_moment_ratio
        return r.max(axis=1) if r.shape[1] else np.zeros(r.shape[0])

    @property
    def all_passed(self):
        """True where every criterion holds, (N,)."""
        out = np.ones(self.max_q_alpha.shape[0], bool)
        for flags in self.passed.values():
            out &= flags
        return out


def choose_step(ascent, condition, t0, t1):
    """Step from the fastest oscillatory closed-loop mode of the nominal flight.

    The discretisation is exact, so the step is not limited by stability; it
    must sample the fastest oscillation finely enough to catch its peaks:
    ``STEPS_PER_PERIOD`` steps a period, and at most ``MAX_STEP``.
    """
    fastest = 0.0
    for t in np.linspace(t0, t1, 16):
        nominal = apply_dispersion(nominal_parameters(ascent, condition, t), {}, 1)
        sys = flythrough_system(_structure(ascent, condition, t), nominal)
        lam = np.linalg.eigvals(sys.A[0])
        osc = lam[np.abs(lam.imag) > 1e-6 * np.abs(lam)]
        if osc.size:
            fastest = max(fastest, float(np.abs(osc).max()))
    return MAX_STEP if fastest == 0 else min(MAX_STEP, 2 * np.pi / (STEPS_PER_PERIOD * fastest))


def fly_through(ascent, condition, winds, factors=None, step=None, segment=None, histories=()):
    """Fly ``winds.n`` samples through the ascent of ``condition``.

    Parameters
    ----------
    ascent : Ascent
    condition : Condition
        Structure and constant parameters (usually the ascent's own).
    winds : Winds
        One in-plane wind profile per sample (:func:`in_plane_winds`, :func:`add_gusts`).
    factors : dict, optional
        Per-sample departures from the condition
        (:func:`~dispersion.loads.trajectory.dispersion_factors`); none: every
        sample is the nominal vehicle.
    step, segment : float, optional
        Override the ascent's step and segment length [s].
    histories : sequence of int
        Samples whose full time histories to keep.

    Returns
    -------
    FlyResult
    """
    factors = factors or {}
    N = winds.n
    _check_winds(winds)
    fixed = sorted(set(factors) & TRAJECTORY)
    if fixed:
        raise ModelError(f"tolerances.{fixed[0]}: the ascent's trajectory is flown as tabulated; "
                         "disperse vehicle and autopilot parameters, not the trajectory")
    t0, t1 = start_time(ascent), float(ascent.time[-1])
    if t1 <= t0:
        raise ModelError("the ascent table ends before the vehicle reaches min_velocity")
    h = step or ascent.step or choose_step(ascent, condition, t0, t1)
    K = max(1, int(np.ceil((t1 - t0) / h - 1e-9)))
    h = (t1 - t0) / K
    times = t0 + h * np.arange(K + 1)
    path = flight_path(ascent, times)
    aw = _WindInput(winds, path)
    st = _StationCoefficients(ascent, times)
    edges = _segment_edges(ascent, times, segment or ascent.segment)
    lim = ascent.engine_limit
    peaks = _Peaks(N, len(ascent.stations), histories)
    alive = ascent.divergence_alpha

    bufs = None
    zpk_prev = last = None
    rows = _output_rows(st.inertial)

    def end(t, structure):
        """Parameters, closed loop and step matrices at schedule time t (the previous segment's end is reused)."""
        if last is not None and last[0] == t and last[1] == structure.filter_zpk:
            return last[2]
        p = apply_dispersion(nominal_parameters(ascent, condition, t), factors, N)
        sysm = flythrough_system(structure, p)
        width = sysm.A.shape[-1] + max(2, len(rows))
        return p, sysm, _step_matrix(sysm, rows, h, width)

    for (a, _, t_a), (b, t_b, _) in zip(edges[:-1], edges[1:]):
        structure = _structure(ascent, condition, 0.5 * (t_a + t_b))
        ends = [end(t_a, structure), end(t_b, structure)]
        last = (t_b, structure.filter_zpk, ends[1])
        (_, sysm, M_a), (_, _, M_b) = ends
        n = sysm.A.shape[-1]
        width = M_a.shape[-1]
        if bufs is None:
            bufs = [np.zeros((N, width, 2)), np.zeros((N, width, 2))]
            Mk = np.empty_like(M_a)
        elif structure.filter_zpk != zpk_prev:
            _carry_filter_state(bufs[0], sysm, zpk_prev, structure.filter_zpk)
        zpk_prev = structure.filter_zpk
        # the step matrices vary linearly over the segment; they are refreshed every SUBSTEPS steps
        dM = M_b - M_a
        limited = _LimitedSteps(ascent, condition, structure, factors, t_a, t_b, h)
        j0 = np.arange(b - a) // SUBSTEPS * SUBSTEPS
        theta = 0.5 * (j0 + np.minimum(j0 + SUBSTEPS, b - a)) / (b - a)
        bounds = [_integrator_bound(ascent, e[0], e[1]) for e in ends]
        zmax = None if bounds[0] is None else np.ascontiguousarray(np.broadcast_to(
            (0.5 * (bounds[0] + bounds[1]))[:, None], (N, 2)))
        ix, iz, ixd = sysm.index["xi"], sysm.index.get("integrator"), sysm.index.get("xi_dot")
        ipsi, iv = sysm.index["psi"], sysm.index.get("v")
        wn = aw.normal(a, b + 1)                                  # (steps + 1, plane, N) [m/s]
        inv_v = 1.0 / path["V"][a:b + 1]
        # The plant divides the wind by the V it divides the drift rate by (interpolated like its
        # matrices), so that alpha = psi + (w - v)/V keeps its cancellation when the vehicle drifts
        # with the wind; the outputs use the V of each step.
        if iv is not None:
            s_plant = (1 - theta) / ends[0][0]["rigid_body.V"][0] + theta / ends[1][0]["rigid_body.V"][0]
        else:
            s_plant = 0.5 * (inv_v[:-1] + inv_v[1:])
        U0 = (wn[:-1] * s_plant[:, None, None]).transpose(0, 2, 1).copy()   # (steps, N, plane)
        U1 = (wn[1:] * s_plant[:, None, None]).transpose(0, 2, 1).copy()
        for j, k in enumerate(range(a, b)):
            # ping-pong: Y gets x_{k+1} on top and the outputs at k below
            X, Y = bufs
            X[:, n], X[:, n + 1] = U0[j], U1[j]
            if j % SUBSTEPS == 0:
                np.multiply(dM, theta[j], out=Mk)
                Mk += M_a
            np.matmul(Mk, X, out=Y)
            out = Y[:, n:n + len(rows)].transpose(1, 2, 0).copy()     # (rows, plane, N): fast elementwise
            alpha = _angle_of_attack(X, ipsi, iv, wn[j], inv_v[j])
            # the vehicle's own angle (psi - v/V, both planes), not the wind's: at lift-off w/V alone can pass 30 deg
            own = alpha - wn[j] * inv_v[j]
            bad = ~(own[0] ** 2 + own[1] ** 2 <= alive ** 2)  # also catches NaN
            if bad.any():                                 # freeze peaks and flags as they were, fly on from rest
                peaks.diverge(bad, times[k], X[:, sysm.index["y"]] if "y" in sysm.index else np.zeros((N, 2)))
                Y[bad] = 0.0
                alpha[:, bad] = 0.0
                out[:, :, bad] = 0.0
            peaks.record(k, path, st, alpha, out, X[:, ix].T.copy(), X, sysm, wn[j] * inv_v[j])
            cmd = out[0]
            over = np.abs(cmd) > lim
            if zmax is not None:                # at its limit and pushed outward, the integrator holds still
                z = X[:, iz].T
                clamped = (np.abs(z) >= zmax.T * (1 - 1e-12)) & (z * out[1] > 0)
            else:
                clamped = np.zeros_like(over)
            if over.any() or clamped.any():     # those (sample, plane) steps fly another exact loop
                limited.step(X, Y, over, clamped, np.sign(cmd), n, lim, np.abs(cmd).max(axis=0) > 0.5 * lim, theta[j])
                peaks.engine_limited |= over.any(axis=0)
            if ixd is not None:
                xi = Y[:, ix]
                stop = np.abs(xi) > lim
                if stop.any():
                    Y[:, ixd] = np.where(stop & (Y[:, ixd] * xi > 0), 0.0, Y[:, ixd])
                    Y[:, ix] = np.clip(xi, -lim, lim)
            if zmax is not None:
                clamp = np.abs(Y[:, iz]) > zmax
                if clamp.any():
                    hit = np.flatnonzero(clamp.any(axis=1))
                    Y[hit, iz] = np.clip(Y[hit, iz], -zmax[hit], zmax[hit])
                    peaks.integrator_limited[hit] = True
            bufs.reverse()
    # the state at the last time has no step after it; its outputs come from the end of the last segment
    X, Y = bufs
    K = len(times) - 1
    X[:, n] = X[:, n + 1] = (wn[-1] * s_plant[-1]).T
    np.matmul(M_b, X, out=Y)
    alpha = _angle_of_attack(X, ipsi, iv, wn[-1], inv_v[-1])
    own = alpha - wn[-1] * inv_v[-1]
    bad = ~(own[0] ** 2 + own[1] ** 2 <= alive ** 2)
    if bad.any():
        peaks.diverge(bad, times[K], X[:, sysm.index["y"]] if "y" in sysm.index else np.zeros((N, 2)))
        alpha[:, bad] = 0.0
    peaks.record(K, path, st, alpha, Y[:, n:n + len(rows)].transpose(1, 2, 0).copy(), X[:, ix].T.copy(), X, sysm,
                 wn[-1] * inv_v[-1])
    return peaks.result(ascent, times, path, h, len(edges) - 1, X, sysm)


def _carry_filter_state(X, sysm, old, new):
    """At a filter switch keep the filter output and its first derivatives continuous.

    The new state matches ``C A^j x`` (j < order) of the old one: for a filter of relative degree
    equal to its order (eq 146's form) that is the output and all its derivatives a state can
    hold, whatever the input.
    """
    if "filter" not in sysm.index or not old[1]:
        return                                    # a pure gain has no state to carry
    (a0, _, c0, _), (a1, _, c1, _) = filter_realization(*old), filter_realization(*new)
    obs = lambda a, c: np.array([c @ np.linalg.matrix_power(a, j) for j in range(len(c))])
    T = np.linalg.solve(obs(a1, c1), obs(a0, c0))
    f0, f1 = sysm.index["filter"]
    X[:, f0:f1] = np.einsum("ij,njp->nip", T, X[:, f0:f1])


def _angle_of_attack(X, ipsi, iv, wn, inv_v):
    """alpha = psi - v/V + w_n/V (eq 1) at one step, (plane, N)."""
    alpha = X[:, ipsi].T + wn * inv_v
    if iv is not None:
        alpha -= X[:, iv].T * inv_v
    return alpha


def _check_winds(winds):
    z = np.asarray(winds.altitude_m)
    if z.ndim != 1 or z.size < 2 or np.any(np.diff(z) <= 0) or not np.isfinite(z).all():
        raise ModelError("winds: the altitude grid must be finite and strictly increasing, with two levels or more")
    for name in ("along", "cross"):
        w = getattr(winds, name)
        if w.shape != (winds.n, z.size):
            raise ModelError(f"winds: {name} has shape {w.shape}, expected ({winds.n}, {z.size})")
        bad = ~np.isfinite(w)
        if bad.any():
            i, g = np.argwhere(bad)[0]
            raise ModelError(f"winds: sample {i} has a non-finite {name}-track wind at {z[g]:.0f} m")


def _structure(ascent, condition, t):
    """The condition's structure with the filter in force at time ``t``."""
    zpk = condition.structure.filter_zpk
    for t_switch, f in ascent.filters:
        if t >= t_switch:
            zpk = f
    return dataclasses.replace(condition.structure, filter_zpk=zpk)


def _output_rows(inertial):
    rows = ["command", "error"]
    if inertial:
        rows += ["lateral_acceleration", "angular_acceleration"]
    return rows


def _step_matrix(sysm, rows, h, width):
    """``[[Phi, G0, G1], [C, D_w, 0]]`` (N, width, width) at one time.

    Square, so that the product's lower rows (outputs) can take the next inputs.
    """
    Phi, G0, G1, _ = discretize(sysm.A, sysm.B_w, sysm.B_d, h)
    N, n = G0.shape
    M = np.zeros((N, width, width))
    M[:, :n, :n] = Phi
    M[:, :n, n] = G0
    M[:, :n, n + 1] = G1
    for i, r in enumerate(rows):
        C, D_w = sysm.outputs[r]
        M[:, n + i, :n] = C
        M[:, n + i, n] = D_w
    return M


class _LimitedSteps:
    """Exact steps of the samples whose engine or integrator is at its limit (sections 3.2.1, 3.2.2).

    While the command is beyond the engine limit the engine input is the limit itself, a
    constant; while the integrator sits at its limit pushed outward it holds still. Either way the
    loop is linear again (:meth:`FlySystem.limited`) and is discretised exactly like the free
    loop, at both segment ends and interpolated the same way, for the samples that need it
    (computed on first use, with those whose command is past half the limit, likely to follow).
    """

    def __init__(self, ascent, condition, structure, factors, t_a, t_b, h):
        self.args = ascent, condition, structure, factors, h
        self.times = (t_a, t_b)
        self.modes = {}                           # (engine held, integrator held) -> (positions, matrices)

    def _ensure(self, mode, samples):
        ascent, condition, structure, factors, h = self.args
        pos, mats = self.modes.get(mode, ({}, None))
        new = [i for i in samples if i not in pos]
        if new:
            idx = np.array(new)
            sub = {k: (kind, f[idx]) for k, (kind, f) in factors.items()}
            ends = []
            for t in self.times:
                p = apply_dispersion(nominal_parameters(ascent, condition, t), sub, len(idx))
                ends.append(discretize(*flythrough_system(structure, p).limited(*mode), h))
            more = tuple(ends[0]) + tuple(m1 - m0 for m0, m1 in zip(*ends))
            start = 0 if mats is None else mats[0].shape[0]
            mats = more if mats is None else tuple(np.concatenate([m0, m1]) for m0, m1 in zip(mats, more))
            pos.update({i: start + k for k, i in enumerate(new)})
            self.modes[mode] = (pos, mats)
        return pos, mats

    def step(self, X, Y, over, clamped, sign, n, lim, near, theta):
        for mode in ((True, False), (False, True), (True, True)):
            plane, sample = np.nonzero((over == mode[0]) & (clamped == mode[1]))
            if not sample.size:
                continue
            extra = np.flatnonzero(near | over.any(axis=0)) if mode[0] else np.unique(sample)
            pos, mats = self._ensure(mode, [int(i) for i in np.union1d(extra, sample)])
            k = np.array([pos[int(i)] for i in sample])
            Phi, G0, G1, Gl = (mats[i][k] + theta * mats[4 + i][k] for i in range(4))
            x = X[sample, :n, plane]
            Y[sample, :n, plane] = (np.einsum("mij,mj->mi", Phi, x) + G0 * X[sample, n, plane][:, None]
                                    + G1 * X[sample, n + 1, plane][:, None] + Gl * (sign[plane, sample] * lim)[:, None])


def _integrator_bound(ascent, p, sysm):
    """Bound on the integrator state: the output K_A K_I z is limited (section 3.2.2)."""
    if ascent.integrator_limit is None or "integrator" not in sysm.index:
        return None
    return ascent.integrator_limit / (p["autopilot.K_A"] * p["autopilot.K_I"])


def _segment_edges(ascent, times, segment):
    """Segment boundaries ``(step index, schedule time just before, just after)``, first and last included.

    Boundaries fall on every table row (the schedule is linear between rows, so the step matrices
    are nearly linear over a segment) and every switch, then at most ``segment`` apart. At a switch
    the two sides read the schedule just before and just after the switch time.
    """
    h, K = times[1] - times[0], len(times) - 1
    t = ascent.time
    eps = 1e-9 * max(1.0, abs(t[-1]))
    switches = {float(t[i]) for i in range(1, len(t)) if t[i] == t[i - 1]} | {f[0] for f in ascent.filters}
    cuts = {0: (times[0], times[0]), K: (times[K], times[K])}
    for r in sorted(set(map(float, t)) | switches):
        c = int(round((r - times[0]) / h))
        if 0 < c < K:
            cuts[c] = (r - eps, r + eps) if r in switches else (times[c], times[c])
    idx = sorted(cuts)
    edges = [(0,) + cuts[0]]
    for a, b in zip(idx[:-1], idx[1:]):
        pieces = max(1, int(np.ceil((b - a) * h / segment - 1e-9)))
        for j in range(1, pieces):
            c = a + round((b - a) * j / pieces)
            edges.append((c, times[c], times[c]))
        edges.append((b,) + cuts[b])
    return edges


class _WindInput:
    """The wind component normal to the flight path at each step (module notes)."""

    def __init__(self, winds, path):
        z = winds.altitude_m
        hk = np.clip(path["altitude"], z[0], z[-1])
        self.i = np.clip(np.searchsorted(z, hk, side="right") - 1, 0, len(z) - 2)
        self.f = (hk - z[self.i]) / (z[self.i + 1] - z[self.i])
        self.along = np.ascontiguousarray(winds.along.T)          # (G, N): a step reads rows
        self.cross = np.ascontiguousarray(winds.cross.T)
        self.sin_gamma = path["sin_gamma"]

    def normal(self, a, b):
        """Wind normal to the flight path at steps a..b-1, (b - a, plane, N) [m/s]; steps past the end repeat it."""
        k = np.minimum(np.arange(a, b), len(self.i) - 1)
        i, f = self.i[k], self.f[k, None]
        out = np.empty((b - a, 2, self.along.shape[1]))
        out[:, 0] = (self.along[i] * (1 - f) + self.along[i + 1] * f) * self.sin_gamma[k, None]
        out[:, 1] = self.cross[i] * (1 - f) + self.cross[i + 1] * f
        return out


class _StationCoefficients:
    """Load-indicator coefficients and allowables at each step, (K + 1, S)."""

    def __init__(self, ascent, times):
        s = ascent.stations
        col = lambda key: (np.stack([interpolate_rows(ascent.time, getattr(x, key), times) for x in s], axis=1)
                           if s else np.zeros((len(times), 0)))
        self.A, self.B, self.C_y, self.C_psi, self.allowable = (col(k) for k in ("A", "B", "C_y", "C_psi", "allowable"))
        self.inertial = bool(s) and (np.any(self.C_y) or np.any(self.C_psi))


class _Peaks:
    """Running peaks of a batch, updated once per step without a loop over samples.

    Arrays are (plane, N) or (station, N): the sample axis last keeps the
    per-step elementwise work contiguous.
    """

    def __init__(self, N, S, histories):
        self.qa = np.zeros(N)
        self.qa_k = np.zeros(N, int)
        self.qa_plane = np.zeros((2, N))
        self.alpha = np.zeros(N)
        self.alpha_plane = np.zeros((2, N))
        self.xi = np.zeros(N)
        self.xi_plane = np.zeros((2, N))
        self.bm = np.zeros((S, N))
        self.bm_k = np.zeros((S, N), int)
        self.engine_limited = np.zeros(N, bool)
        self.integrator_limited = np.zeros(N, bool)
        self.divergent = np.zeros(N, bool)
        self.divergence_time = np.full(N, np.nan)
        self.drift_at_divergence = np.zeros((N, 2))
        self.frozen = {}
        self.hist_index = np.asarray(histories, int)
        self.hist = {}

    _PEAKS = ("qa", "qa_k", "qa_plane", "alpha", "alpha_plane", "xi", "xi_plane", "bm", "bm_k",
              "engine_limited", "integrator_limited")

    def record(self, k, path, st, alpha, out, xi, X, sysm, wind_alpha):
        """Peaks at step k from alpha, the outputs ``out`` (rows, plane, N) and engine angles ``xi``, each (plane, N)."""
        q = path["dynamic_pressure"][k]
        abs_alpha = np.abs(alpha)
        total = np.sqrt(alpha[0] ** 2 + alpha[1] ** 2)
        qa = q * total
        np.copyto(self.qa_k, k, where=qa > self.qa)
        np.maximum(self.qa, qa, out=self.qa)
        np.maximum(self.qa_plane, q * abs_alpha, out=self.qa_plane)
        np.maximum(self.alpha, total, out=self.alpha)
        np.maximum(self.alpha_plane, abs_alpha, out=self.alpha_plane)
        np.maximum(self.xi, np.sqrt(xi[0] ** 2 + xi[1] ** 2), out=self.xi)
        np.maximum(self.xi_plane, np.abs(xi), out=self.xi_plane)
        ratio = None
        if self.bm.shape[0]:
            bm = (st.A[k] * q)[:, None, None] * alpha + st.B[k][:, None, None] * xi      # (S, plane, N)
            if st.inertial:
                bm -= st.C_y[k][:, None, None] * out[2] + st.C_psi[k][:, None, None] * out[3]
            ratio = np.sqrt(bm[:, 0] ** 2 + bm[:, 1] ** 2) / st.allowable[k][:, None]
            np.copyto(self.bm_k, k, where=ratio > self.bm)
            np.maximum(self.bm, ratio, out=self.bm)
        if self.hist_index.size:
            self.keep(alpha, out, xi, qa, ratio, X, sysm, wind_alpha)

    def keep(self, alpha, out, xi, qa, ratio, X, sysm, wind_alpha):
        """Append this step of the kept samples' histories, each (H, 2) or (H, S)."""
        j = self.hist_index
        for key, value in (("error", out[1][:, j].T), ("alpha", alpha[:, j].T), ("engine_deflection", xi[:, j].T),
                           ("q_alpha", qa[j]), ("command", out[0][:, j].T), ("psi", X[j, sysm.index["psi"]]),
                           ("wind_angle_of_attack", wind_alpha[:, j].T),
                           ("integrator", X[j, sysm.index["integrator"]] if "integrator" in sysm.index else None),
                           ("bending_moment_ratio", None if ratio is None else ratio[:, j].T)):
            if value is not None:
                self.hist.setdefault(key, []).append(np.array(value))

    def diverge(self, bad, t, y):
        new = bad & ~self.divergent
        if not new.any():
            return
        self.drift_at_divergence[new] = y[new]
        for key in self._PEAKS:
            current = getattr(self, key)
            self.frozen.setdefault(key, current.copy())[..., new] = current[..., new]
        self.divergent |= new
        self.divergence_time[new] = t

    def result(self, ascent, times, path, h, segments, X, sysm):
        get = lambda key: (np.where(self.divergent, self.frozen[key], getattr(self, key)).T
                           if key in self.frozen else getattr(self, key).T)
        qa, k = get("qa"), get("qa_k")
        bm = get("bm")
        xi_plane = get("xi_plane")
        drift = X[:, sysm.index["y"]] if "y" in sysm.index else np.zeros((qa.shape[0], 2))
        passed = {"stable": ~self.divergent,
                  "engine_deflection": ~get("engine_limited") & (xi_plane.max(axis=1) < ascent.engine_limit)}
        if ascent.q_alpha_limit is not None:
            passed["q_alpha"] = qa <= ascent.q_alpha_limit
        if bm.shape[1]:
            passed["bending_moment"] = (bm <= 1.0).all(axis=1)
        histories = {}
        if self.hist_index.size:
            histories = {key: np.stack(v) for key, v in self.hist.items()}
            histories.update(time=times, altitude=path["altitude"], dynamic_pressure=path["dynamic_pressure"],
                             samples=self.hist_index)
        return FlyResult(
            max_q_alpha=qa, max_q_alpha_time=times[k], max_q_alpha_altitude=path["altitude"][k],
            max_q_alpha_plane=get("qa_plane"), max_alpha=get("alpha"), max_alpha_plane=get("alpha_plane"),
            max_engine_deflection=get("xi"), max_engine_deflection_plane=xi_plane,
            engine_limited=get("engine_limited"), integrator_limited=get("integrator_limited"),
            bending_moment_ratio=bm, bending_moment_ratio_time=times[get("bm_k")],
            drift=np.where(self.divergent[:, None], self.drift_at_divergence, drift),
            divergent=self.divergent.copy(), divergence_time=self.divergence_time,
            passed=passed, stations=tuple(s.name for s in ascent.stations), engine_limit=ascent.engine_limit,
            q_alpha_limit=ascent.q_alpha_limit, step=h, segments=segments,
            start_time=float(times[0]), end_time=float(times[-1]), histories=histories)

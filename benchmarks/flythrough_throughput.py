"""Fly-throughs per second per core of the batched loads kernel, against three baselines.

    OPENBLAS_NUM_THREADS=1 python benchmarks/flythrough_throughput.py [--samples 2048] [--baseline-samples 4]

Model: ``scenarios/atlas_centaur_ascent.toml``, condition ``maxq``: rigid body with drift, three spring-mass slosh modes, first-order actuator, PI autopilot with the eq 146 filter
(switched at 45 s) and the gain switch, both planes, engine and integrator limits, three
bending-moment stations. Winds: the embedded store's profiles, cycled; vehicles dispersed by the
scenario's tolerances; flown from V = 100 ft/s (10.1 s) to staging (133.5 s). Measured in one
run, on one core (BLAS threads pinned to 1):

* ``dispersion``: :func:`dispersion.loads.flythrough.fly_through` on N samples at once.
* (a) what a user would write: ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6) per sample on the
  same closed-loop matrices, both planes in one state vector, the limits in the right-hand side
  (command clipped, integrator held while limited and pushed outward). Its peaks are compared with
  the kernel's as a cross-check.
* (b) the floating-point floor: the kernel's operation count (one batched matrix product per step,
  the segment exponentials) at the machine's measured single-core DGEMM rate (512 x 512).
* (c) the same number of bare batched (17 x 17) @ (17 x 2) products, numpy's rate for the shape
  of a step: what the kernel would do with no outputs, limits or segment work at all.
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dispersion.loads.flythrough import (  # noqa: E402
    _carry_filter_state, _segment_edges, _structure, fly_through, in_plane_winds,
)
from dispersion.loads.system import flythrough_system  # noqa: E402
from dispersion.loads.trajectory import (  # noqa: E402
    apply_dispersion, condition_reference, dispersion_factors, flight_path, nominal_parameters, relative_paths,
    start_time,
)
from dispersion.sampling import draw, variates, variates_to_parameters  # noqa: E402
from dispersion.scenario import read_scenario  # noqa: E402
from dispersion.winds.store import WindStore  # noqa: E402

SCENARIO = ROOT / "scenarios" / "atlas_centaur_ascent.toml"
STORE = ROOT / "wind_profiles" / "embedded"


def campaign(n, seed=0):
    """Scenario, condition, winds and dispersion factors of n samples."""
    sc = read_scenario(SCENARIO)
    a = sc.ascent
    c = sc.condition(a.condition)
    var = variates([t for t in sc.tolerances if not t.is_sweep], c, sc.units)
    u = np.random.default_rng(seed).random((n, len(var)))
    p = variates_to_parameters(c, var, draw(var, u, sc.correlations))
    factors = dispersion_factors(p, condition_reference(c), relative_paths(sc.tolerances))
    store = WindStore(STORE)
    ids = list(store.profiles().query("accepted").profile_id)
    z, uu, vv = store.grid_arrays([ids[i % len(ids)] for i in range(n)])
    return sc, a, c, in_plane_winds(z, uu, vv, a.azimuth_deg), factors


def solve_ivp_one(a, c, winds, factors, i, h):
    """Sample i with solve_ivp: the loop a user would write (module notes).

    The closed-loop matrices are tabulated at the kernel's segment ends (both sides of a switch)
    and interpolated linearly in time inside the right-hand side; the filter state is carried
    over at the filter switch as the kernel does.
    """
    t0, t1 = start_time(a), float(a.time[-1])
    K = int(np.ceil((t1 - t0) / h - 1e-9))
    times = t0 + (t1 - t0) / K * np.arange(K + 1)
    edges = _segment_edges(a, times, a.segment)
    one = {k: (kind, f[i:i + 1]) for k, (kind, f) in factors.items()}
    segments = []
    for (_, _, ta), (_, tb, _) in zip(edges[:-1], edges[1:]):
        structure = _structure(a, c, 0.5 * (ta + tb))
        ends = []
        for t in (ta, tb):
            p = apply_dispersion(nominal_parameters(a, c, t), one, 1)
            sysm = flythrough_system(structure, p)
            zmax = None
            if a.integrator_limit is not None and "integrator" in sysm.index:
                zmax = a.integrator_limit / (p["autopilot.K_A"][0] * p["autopilot.K_I"][0])
            ends.append((sysm, zmax, p["rigid_body.V"][0]))
        segments.append((ta, tb, structure.filter_zpk, ends))
    n = segments[0][3][0][0].A.shape[-1]
    lim = a.engine_limit
    fp = flight_path(a, times)
    wn_table = np.stack([np.interp(fp["altitude"], winds.altitude_m, winds.along[i]) * fp["sin_gamma"],
                         np.interp(fp["altitude"], winds.altitude_m, winds.cross[i])])

    def at(t, seg):
        ta, tb, _, ((s0, z0, v0), (s1, z1, v1)) = seg
        th = (t - ta) / (tb - ta)
        mix = lambda x0, x1: x0[0] + th * (x1[0] - x0[0])
        return (mix(s0.A, s1.A), mix(s0.B_w, s1.B_w), mix(s0.B_d, s1.B_d),
                mix(*[x.outputs["command"][0] for x in (s0, s1)]), mix(*[x.outputs["command"][1] for x in (s0, s1)]),
                None if z0 is None else z0 + th * (z1 - z0), 1.0 / (v0 + th * (v1 - v0)), s0.index)

    def rhs(t, x, seg):
        A, Bw, Bd, Cc, Dc, zmax, inv_v, index = at(t, seg)
        aw = np.array([np.interp(t, times, wn_table[0]), np.interp(t, times, wn_table[1])]) * inv_v
        X = x.reshape(2, n)
        cmd = X @ Cc + Dc * aw
        d = cmd - np.clip(cmd, -lim, lim)
        dx = X @ A.T + np.outer(aw, Bw) + np.outer(d, Bd)
        if zmax is not None:
            iz = index["integrator"]
            held = (np.abs(X[:, iz]) >= zmax) & (np.sign(dx[:, iz]) == np.sign(X[:, iz]))
            dx[held, iz] = 0.0
        return dx.ravel()

    x = np.zeros(2 * n)
    qa, nfev, zpk_prev = 0.0, 0, None
    for seg in segments:
        if zpk_prev is not None and seg[2] != zpk_prev:
            X = x.reshape(1, 2, n).copy()
            _carry_filter_state(X, seg[3][0][0], zpk_prev, seg[2])
            x = X.ravel()
        zpk_prev = seg[2]
        t_eval = times[(times >= seg[0]) & (times <= seg[1])]
        sol = solve_ivp(rhs, (seg[0], seg[1]), x, method="RK45", rtol=1e-6, atol=1e-9, t_eval=t_eval,
                        max_step=0.1, args=(seg,))
        nfev += sol.nfev
        x = sol.y[:, -1]
        for k, t in enumerate(sol.t):
            A, Bw, Bd, Cc, Dc, zmax, inv_v, index = at(t, seg)
            X = sol.y[:, k].reshape(2, n)
            aw = np.array([np.interp(t, times, wn_table[0]), np.interp(t, times, wn_table[1])]) * inv_v
            alpha = X[:, index["psi"]] + aw - (X[:, index["v"]] * inv_v if "v" in index else 0.0)
            qa = max(qa, float(np.interp(t, times, fp["dynamic_pressure"]) * np.hypot(*alpha)))
    return qa, nfev


def matmul_rate(size=512, repeat=5):
    x = np.random.default_rng(0).random((size, size))
    x @ x
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        x @ x
        best = min(best, time.perf_counter() - t)
    return 2 * size**3 / best


def bare_products_rate(n_samples, width, steps, repeat=200):
    """Fly-throughs per second if a step were nothing but its batched (width x width) @ (width x 2) product."""
    rng = np.random.default_rng(0)
    M, X = rng.standard_normal((n_samples, width, width)), rng.standard_normal((n_samples, width, 2))
    Y = np.empty_like(X)
    np.matmul(M, X, out=Y)
    t = time.perf_counter()
    for _ in range(repeat):
        np.matmul(M, X, out=Y)
    per_step = (time.perf_counter() - t) / repeat
    return n_samples / (per_step * steps)


def flops_per_flythrough(result, n_state, rows, segments_per_flight):
    width = n_state + max(2, rows)
    steps = (result.end_time - result.start_time) / result.step
    per_step = 2 * width * width * 2                       # (width x width) @ (width x 2)
    per_segment = 7.3 * 2 * (n_state + 2) ** 3            # 6 Taylor products + 1.3 squarings (mean), Van Loan size
    return steps * per_step + segments_per_flight * per_segment


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=2048)
    ap.add_argument("--baseline-samples", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    sc, a, c, winds, factors = campaign(args.samples)
    best = np.inf
    for _ in range(args.repeat):
        t = time.perf_counter()
        res = fly_through(a, c, winds, factors)
        best = min(best, time.perf_counter() - t)
    rate = args.samples / best

    base_t, agree, nfev = [], [], []
    for i in range(args.baseline_samples):
        t = time.perf_counter()
        qa, nf = solve_ivp_one(a, c, winds, factors, i, res.step)
        base_t.append(time.perf_counter() - t)
        agree.append(qa / res.max_q_alpha[i] - 1)
        nfev.append(nf)
    base_rate = 1 / np.mean(base_t)

    sysm = flythrough_system(c.structure, {k: np.atleast_1d(v) for k, v in nominal_parameters(a, c, 60.0).items()})
    gflops = matmul_rate()
    flops = flops_per_flythrough(res, sysm.A.shape[-1], 2, res.segments)
    floor = gflops / flops
    steps = int(round((res.end_time - res.start_time) / res.step))
    bare = bare_products_rate(args.samples, sysm.A.shape[-1] + 2, steps)
    out = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}",
        "samples": args.samples, "states": sysm.A.shape[-1], "step_s": res.step, "segments": res.segments,
        "steps": int(round((res.end_time - res.start_time) / res.step)),
        "flythroughs_per_s": rate,
        "baseline_solve_ivp_per_s": base_rate, "baseline_nfev_mean": float(np.mean(nfev)),
        "speedup_over_solve_ivp": rate / base_rate,
        "dgemm_gflops": gflops / 1e9, "flops_per_flythrough": flops, "floor_flythroughs_per_s": floor,
        "fraction_of_floor": rate / floor,
        "bare_batched_products_flythroughs_per_s": bare, "fraction_of_bare_products": rate / bare,
        "flight_s": res.end_time - res.start_time,
        "solve_ivp_vs_kernel_max_q_alpha_rel": [float(x) for x in agree],
        "divergent": int(res.divergent.sum()), "passed": int(res.all_passed.sum()),
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:38s} {v}")


if __name__ == "__main__":
    main()

"""Samples per second of the whole batched stability analysis, against two baselines.

    python benchmarks/stability_throughput.py [--samples 100000] [--loop-samples 200] [--repeat 2]

Model: ``scenarios/maxq_full.toml`` (max-q rigid body with drift, three slosh modes, one bending
mode, the eq 148 servo with tail-wags-dog, the eq 146 filter; 18 states). Measured in one run:

* ``dispersion``: :func:`dispersion.stability.stability_analysis` on N dispersed samples: roots,
  mode labels (assignment, continued from the nominal), gain and phase margins, Nyquist count,
  complex gain margin (includes assembly).
* (a) the per-sample loop a user would write with python-control on the same loop matrices:
  ``feedback`` poles, eigenvectors for labels, ``stability_margins``, ``nyquist_response`` count.
* (b) the floor: bare batched ``numpy.linalg.eigvals`` of the same closed-loop matrices.

Ratios are what matter; absolute rates depend on the machine.
"""
import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dispersion.sampling import draw, variates, variates_to_parameters  # noqa: E402
try:                                   # labels continued from the nominal (issue 20); older code has none
    from dispersion.sampling import nominal_parameters  # noqa: E402
except ImportError:
    nominal_parameters = None
from dispersion.scenario import read_scenario  # noqa: E402
from dispersion.stability import stability_analysis  # noqa: E402
from dispersion.vehicle import open_loop  # noqa: E402


def dispersed(n, seed=0):
    sc = read_scenario(ROOT / "scenarios" / "maxq_full.toml")
    c = sc.condition()
    var = variates(sc.tolerances, c, sc.units)
    u = np.random.default_rng(seed).random((n, len(var)))
    nominal = {"nominal": nominal_parameters(c, var)} if nominal_parameters else {}
    return c, variates_to_parameters(c, var, draw(var, u)), nominal


def per_sample_loop(loop, count):
    import control
    warnings.filterwarnings("ignore")
    t0 = time.perf_counter()
    for i in range(count):
        sys_ = control.ss(loop.A[i], loop.B[i][:, None], loop.C[i][None, :], [[loop.D[i]]])
        closed = control.feedback(sys_, 1)
        np.linalg.eig(closed.A)                        # roots with eigenvectors (labels)
        control.stability_margins(sys_, returnall=True)
        control.nyquist_response(sys_).count
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--loop-samples", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=2, help="runs of each measurement; the best counts")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    c, p, nominal = dispersed(args.samples)
    # best of repeated runs for both, so a busy moment on the machine does not skew the ratio
    t_batch = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        res = stability_analysis(c.structure, p, **nominal)
        t_batch = min(t_batch, time.perf_counter() - t0)

    A_cl = np.concatenate([open_loop(c.structure, {k: v[i:i + 4096] for k, v in p.items()}).closed_loop()
                           for i in range(0, args.samples, 4096)])
    t_floor = np.inf
    for _ in range(args.repeat + 1):
        t0 = time.perf_counter()
        np.linalg.eigvals(A_cl)
        t_floor = min(t_floor, time.perf_counter() - t0)

    sub = {k: v[:args.loop_samples] for k, v in p.items()}
    t_loop = per_sample_loop(open_loop(c.structure, sub), args.loop_samples)

    out = {
        "samples": args.samples,
        "states": int(A_cl.shape[-1]),
        "dispersion_samples_per_s": args.samples / t_batch,
        "per_sample_loop_samples_per_s": args.loop_samples / t_loop,
        "eigvals_floor_samples_per_s": args.samples / t_floor,
        "speedup_vs_loop": (args.samples / t_batch) / (args.loop_samples / t_loop),
        "time_over_eigvals_floor": t_batch / t_floor,
        "stable_fraction": float(np.mean(res.stable)),
        "nyquist_consistent_fraction": float(np.mean(res.nyquist_consistent)),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
                   f"numpy {np.__version__}",
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:32s} {v:,.3f}" if isinstance(v, float) else f"{k:32s} {v}")


if __name__ == "__main__":
    main()

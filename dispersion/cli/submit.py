"""``dispersion submit SCENARIO``: run (or resume) a Monte Carlo campaign on a dask cluster."""
import json
import os
import sys


def register(sub):
    p = sub.add_parser("submit", help="run or resume a Monte Carlo campaign on a dask cluster",
                       description="Draw the scenario's tolerances, wind profiles and gusts, run the stability "
                                   "analysis at each campaign condition and the fly-through for every sample, "
                                   "chunk by chunk on an embedded or a running dask cluster, and write Parquet under "
                                   "RESULTS/<campaign-id>/. Running the same campaign again resumes it.")
    p.add_argument("scenario", help="scenario TOML file ([campaign] holds the defaults of the options below)")
    p.add_argument("--samples", type=int, metavar="N", help="samples per sweep point")
    p.add_argument("--seed", type=int, metavar="S", help="campaign seed")
    p.add_argument("--design", choices=["mc", "lhs", "sobol"], help="Monte Carlo, Latin hypercube or Sobol")
    p.add_argument("--chunk-size", type=int, metavar="C", help="samples per chunk (one task, one Parquet file)")
    p.add_argument("--workers", type=int, metavar="W", help="worker processes of the embedded cluster (default: cores)")
    p.add_argument("--scheduler", metavar="ADDR", default=os.environ.get("DISPERSION_SCHEDULER"),
                   help="tcp://HOST:PORT or scheduler file of a running dask cluster (default: $DISPERSION_SCHEDULER, "
                        "else an embedded cluster)")
    p.add_argument("--results", metavar="DIR", default=os.environ.get("DISPERSION_RESULTS", "results"),
                   help="results directory (default: $DISPERSION_RESULTS, else results)")
    p.add_argument("--name", help="campaign id (default: scenario name and a hash of the campaign)")
    p.add_argument("--store", metavar="DIR", help="wind-profile store (default: campaign.winds.store)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--json", action="store_true",
                   help='print {"campaign_id", "results_path", "samples", "status"}')
    p.set_defaults(run=run)


def run(args):
    from dispersion.campaign import run_campaign

    res = run_campaign(args.scenario, samples=args.samples, seed=args.seed, design=args.design,
                       chunk_size=args.chunk_size, workers=args.workers, scheduler=args.scheduler,
                       results=args.results, name=args.name, store=args.store, progress=not args.quiet)
    if args.json:
        json.dump(res.to_dict(), sys.stdout)
        sys.stdout.write("\n")
    else:
        print(f"campaign {res.campaign_id}: {res.status}, {res.samples} samples in {res.results_path}")
        for chunk, error in sorted(res.failed.items()):
            print(f"  chunk {chunk} failed: {error}")
    return 0 if res.status == "complete" else 1

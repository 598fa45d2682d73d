"""Options several commands share: where results go and which cluster runs the work."""
import os


def results_option(p):
    p.add_argument("--results", metavar="DIR", default=os.environ.get("DISPERSION_RESULTS", "results"),
                   help="results directory (default: $DISPERSION_RESULTS, else results)")


def cluster_options(p):
    p.add_argument("--workers", type=int, metavar="W",
                   help="worker processes of the embedded cluster (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDR", default=os.environ.get("DISPERSION_SCHEDULER"),
                   help="tcp://HOST:PORT or scheduler file of a running dask cluster (default: "
                        "$DISPERSION_SCHEDULER, else an embedded cluster)")

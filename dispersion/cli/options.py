"""Options several commands share: where results go, which cluster runs the work, and the
units outputs are shown in."""
import os

from dispersion.units import DISPLAY_SYSTEMS


def results_option(p):
    p.add_argument("--results", metavar="DIR", default=os.environ.get("DISPERSION_RESULTS", "results"),
                   help="results directory (default: $DISPERSION_RESULTS, else results)")


def cluster_options(p, default="one per core"):
    p.add_argument("--workers", type=int, metavar="W",
                   help=f"worker processes of the embedded cluster; 0: every chunk in this process, no cluster "
                        f"(default: {default})")
    p.add_argument("--scheduler", metavar="ADDR", default=os.environ.get("DISPERSION_SCHEDULER"),
                   help="tcp://HOST:PORT, tls://HOST:PORT or scheduler file of a running dask cluster (default: "
                        "$DISPERSION_SCHEDULER, else an embedded cluster on the loopback)")
    tls = p.add_argument_group("TLS, for a cluster of several hosts (tls:// addresses; all three together)")
    for name, what in (("ca", "the cluster's certificate authority"), ("cert", "this client's certificate"),
                       ("key", "this client's private key")):
        var = f"DISPERSION_TLS_{name.upper()}"
        tls.add_argument(f"--tls-{name}", metavar="PEM", default=os.environ.get(var) or None,
                         help=f"{what} (default: ${var})")


def units_option(p):
    p.add_argument("--units", choices=DISPLAY_SYSTEMS, default=os.environ.get("DISPERSION_UNITS") or None,
                   help="show outputs in SI (angles in deg, q-alpha in kPa*deg) or US customary units (ft, psf*deg; "
                        "the monograph's); default: $DISPERSION_UNITS, else the scenario file's units")

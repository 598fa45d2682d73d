"""The dask cluster a campaign runs on: an embedded LocalCluster, or any running cluster."""
import contextlib
import logging
import os
from pathlib import Path

from dispersion.results import CampaignError

#: dask settings of the embedded cluster (scheduler, nannies and workers; docker-compose.yml sets
#: the same). A campaign is a few long tasks a second, so dask's defaults for interactive work cost
#: more than they tell (benchmarks/README.md):
#:
#: * the statistical profiler keeps a call tree a second for the last 1,000 s: with it a worker's
#:   memory grew by about 0.1 MB a second of work (553 MB after 790 s); without it, it levelled
#:   off at 389 MB;
#: * the event-loop health check (every 20 ms in every server), each nanny's look at its worker's
#:   memory (100 ms) and the system monitor (500 ms) took 6 % of a core in the scheduler's process,
#:   away from the workers' two cores: 3 % at 1 s, 1 s and 2 s, and the workers' share of the
#:   CPU went from 93.5 % to 96.6 %. A worker past its memory limit is still stopped within a second.
CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}


@contextlib.contextmanager
def connect(scheduler=None, workers=None):
    """A ``distributed.Client``: to ``scheduler`` (an address or a scheduler file), else to an embedded cluster.

    The embedded cluster has ``workers`` worker processes (default: one per core) of one thread
    each, with :data:`CLUSTER_CONFIG`, listens on the loopback only, and stops when the block ends.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        kw = {"scheduler_file": scheduler} if Path(scheduler).is_file() else {"address": scheduler}
        try:
            client = Client(timeout="20s", **kw)
        except (OSError, TimeoutError, ValueError) as e:
            raise CampaignError(f"cannot reach the dask scheduler {scheduler}: {e}") from e
        with client:
            yield client
        return
    n = (os.cpu_count() or 1) if workers is None else workers
    with dask.config.set(CLUSTER_CONFIG):          # the nannies hand their config to the workers they start
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    with cluster, Client(cluster) as client:
        yield client

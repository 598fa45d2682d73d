"""The dask cluster a campaign runs on: an embedded LocalCluster, or any running cluster."""
import contextlib
import logging
import os
from pathlib import Path

from dispersion.campaign.results import CampaignError

#: dask settings of the embedded cluster's workers. dask's statistical profiler keeps a call tree
#: a second for the last 1,000 s (``distributed.admin.low-level-log-length``): with it a worker's
#: memory grew by about 0.1 MB a second of work (413 MB after 300 s of stability chunks, 553 MB
#: after 790 s); without it, it levelled off at 389 MB (benchmarks/README.md).
#: docker-compose.yml sets the same for its workers.
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


@contextlib.contextmanager
def connect(scheduler=None, workers=None):
    """A ``distributed.Client``: to ``scheduler`` (an address or a scheduler file), else to an embedded cluster.

    The embedded cluster has ``workers`` worker processes (default: one per core) of one thread
    each, with :data:`WORKER_CONFIG`, listens on the loopback only, and stops when the block ends.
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
    with dask.config.set(WORKER_CONFIG):           # the nannies hand their config to the workers they start
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    with cluster, Client(cluster) as client:
        yield client

"""The dask cluster a campaign runs on: an embedded LocalCluster, or any running cluster."""
import contextlib
import logging
import os
from pathlib import Path

from dispersion.campaign.results import CampaignError


@contextlib.contextmanager
def connect(scheduler=None, workers=None):
    """A ``distributed.Client``: to ``scheduler`` (an address or a scheduler file), else to an embedded cluster.

    The embedded cluster has ``workers`` worker processes (default: one per core) of one thread
    each, listens on the loopback only, and stops when the block ends.
    """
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
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client

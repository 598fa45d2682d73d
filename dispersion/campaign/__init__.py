"""Campaigns: the sampled vehicles and winds, chunked over a dask cluster, written as Parquet.

Data flow: :mod:`~dispersion.campaign.runner` prepares a campaign (its
:class:`~dispersion.sampling.plan.SamplePlan` and definition) and submits one
:func:`~dispersion.campaign.chunk.run_chunk` task per chunk to the cluster of
:mod:`~dispersion.campaign.cluster`; every chunk writes one part through
:mod:`~dispersion.results`.
"""
from dispersion.results import CampaignError

__all__ = ["CampaignError", "CampaignResult", "prepare_campaign", "run_campaign"]


def __getattr__(name):
    # the runner pulls in the kernels (seconds of imports); reading results should not
    if name in ("CampaignResult", "prepare_campaign", "run_campaign"):
        from dispersion.campaign import runner
        return getattr(runner, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

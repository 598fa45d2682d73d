"""Campaigns: the sampled vehicles and winds, chunked over a dask cluster, written as Parquet.

Data flow: :mod:`~dispersion.campaign.runner` prepares a campaign (its
:class:`~dispersion.sampling.plan.SamplePlan` and definition) and submits one
:func:`~dispersion.campaign.chunk.run_chunk` task per chunk to the cluster of
:mod:`~dispersion.campaign.cluster`; every chunk writes one part through
:mod:`~dispersion.campaign.results`.
"""
from dispersion.campaign.results import CampaignError
from dispersion.campaign.runner import CampaignResult, prepare_campaign, run_campaign

__all__ = ["CampaignError", "CampaignResult", "prepare_campaign", "run_campaign"]

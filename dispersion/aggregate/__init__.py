"""Aggregation: a campaign's samples turned into the tables an engineer decides on.

:mod:`~dispersion.aggregate.statistics` holds the pure statistics (moments, percentiles,
binomial intervals, sample sizes, 3-sigma ellipses), :mod:`~dispersion.aggregate.techniques`
the worst-case and RSS levels of section 4.3.3.1, :mod:`~dispersion.aggregate.zones` the
Monte Carlo zone of exclusion; :mod:`~dispersion.aggregate.tables`
streams a campaign's Parquet parts through them into ``summary.parquet``,
``availability.parquet`` and ``ellipses.parquet`` next to the samples.
"""
from dispersion.aggregate.tables import aggregate_campaign, availability, ellipses, levels, summary

__all__ = ["aggregate_campaign", "availability", "ellipses", "levels", "summary"]

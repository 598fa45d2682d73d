"""Tolerances as random variates; draws for Monte Carlo and designs."""
from dispersion.sampling.distributions import Variate, covariance, draw, variates, variates_to_parameters

__all__ = ["Variate", "covariance", "draw", "variates", "variates_to_parameters"]

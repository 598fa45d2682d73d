"""Stability analysis: roots, frequency response, margins, Nyquist, zones, loci."""
from dispersion.stability.analysis import (
    StabilityResult, loop_sensitivities, stability_analysis, statistical_zone,
)
from dispersion.stability.roots import Roots, closed_loop_roots
from dispersion.stability.ultimate import UltimateState, ultimate_state_response
from dispersion.stability.zone import Ellipse, StatisticalZone, complex_gain_margin

__all__ = ["Ellipse", "Roots", "StabilityResult", "StatisticalZone", "UltimateState", "closed_loop_roots",
           "complex_gain_margin", "loop_sensitivities", "stability_analysis", "statistical_zone",
           "ultimate_state_response"]

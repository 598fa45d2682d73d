"""Scenario files: load, validate, convert to SI (see :mod:`.schema`)."""
from dispersion.scenario.load import (
    Condition, Correlation, Scenario, Structure, Tolerance, parameter_dimension,
    parse_scenario, read_scenario,
)

__all__ = ["Condition", "Correlation", "Scenario", "Structure", "Tolerance",
           "parameter_dimension", "parse_scenario", "read_scenario"]

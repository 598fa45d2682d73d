"""Wind profiles: format readers, quality control, the Parquet profile store.

Profiles are normalised to geometric altitude above mean sea level [m] and
the wind components toward the east (u) and toward the north (v) [m/s].
Directions in every source format are meteorological: the direction the
wind blows FROM, clockwise from north, so u = -s sin(d), v = -s cos(d).
"""
from dispersion.winds.profile import Profile, geopotential_to_geometric, wind_components

__all__ = ["Profile", "geopotential_to_geometric", "wind_components"]

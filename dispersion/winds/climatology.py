"""A compact parametric wind climatology for the embedded, synthetic default profile set.

SYNTHETIC. Per month, the mean wind toward the east is a jet
``U(z) = U_s + (U_j - U_s) exp(-((z - z_j)/w)^2)`` over a light surface wind,
and the standard deviation of each component the same shape from
``sigma_s`` to ``sigma_j``; the mean northward wind is zero and u, v are
uncorrelated. The only published numbers are the jet-level ones: the monthly
mean and standard deviation of the scalar wind speed at 12 km of the Cape
Canaveral Air Force Station Range Reference Atmosphere 2019 (RRA, as
distributed with NASA MSFC EarthGRAM), taken as U_j and sigma_j. Everything
else is an illustrative round number. The profiles it yields look like a
subtropical launch site's but are no substitute for measured ones.
"""
import numpy as np

from dispersion.winds.generator import Climatology

#: Cape Canaveral RRA 2019, 12 km: monthly mean and standard deviation of wind speed [m/s], Jan..Dec
JET_MEAN_MS = (42.11, 43.47, 41.74, 34.37, 23.72, 14.94, 11.17, 10.87, 14.94, 24.29, 30.98, 35.44)
JET_SD_MS = (16.43, 16.44, 17.05, 16.09, 13.32, 8.81, 6.00, 6.45, 8.06, 11.98, 13.11, 15.17)
#: illustrative shape parameters
JET_ALTITUDE_M = 12000.0
JET_WIDTH_M = 6000.0
SURFACE_WIND_MS = 3.0
SURFACE_SD_MS = 3.0
STATION = "SYNTH-CAPE"


def embedded_climatology(month, altitude_m=np.arange(0.0, 30001.0, 50.0)):
    """The synthetic climatology of ``month`` (1-12) on an altitude grid [m] (default: the store's
    50 m grid from 0 to 30 km, on which profiles must be generated to keep their small-scale shear)."""
    shape = np.exp(-((altitude_m - JET_ALTITUDE_M) / JET_WIDTH_M) ** 2)
    u = SURFACE_WIND_MS + (JET_MEAN_MS[month - 1] - SURFACE_WIND_MS) * shape
    sd = SURFACE_SD_MS + (JET_SD_MS[month - 1] - SURFACE_SD_MS) * shape
    zero = np.zeros_like(altitude_m)
    return Climatology(altitude_m, u, sd, zero, sd, zero)

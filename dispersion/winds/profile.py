"""One measured wind profile, normalised, and the conversions every reader needs."""
import hashlib
from dataclasses import dataclass
from datetime import datetime, timezone

import numpy as np

from dispersion.text import printable

#: knots to m/s (exact: 1852 m per nautical mile)
KNOT = 1852.0 / 3600.0
#: standard gravity used to define geopotential metres [m/s^2]
G0 = 9.80665


def wind_components(speed, direction_deg):
    """Eastward u and northward v [m/s] from speed and meteorological direction.

    Parameters
    ----------
    speed : array_like
        Wind speed [m/s].
    direction_deg : array_like
        Direction the wind blows FROM, clockwise from true north [deg].

    Returns
    -------
    u, v : ndarray
        Components toward the east and toward the north [m/s]: a westerly
        (from 270 deg) has u > 0, a northerly (from 0 deg) has v < 0.

    Examples
    --------
    >>> u, v = wind_components(10.0, 270.0)
    >>> round(float(u), 12), round(float(v), 12)
    (10.0, 0.0)
    """
    d = np.radians(np.asarray(direction_deg, float))
    s = np.asarray(speed, float)
    return -s * np.sin(d), -s * np.cos(d)


def speed_direction(u, v):
    """Inverse of :func:`wind_components`: speed [m/s], direction FROM [deg, 0-360)."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    return np.hypot(u, v), np.degrees(np.arctan2(-u, -v)) % 360.0


def geopotential_to_geometric(height_gpm, latitude_deg=45.0):
    """Geometric altitude [m] of a geopotential height [gpm] at a latitude.

    Uses normal gravity on the WGS 84 ellipsoid (Somigliana) and the
    effective Earth radius of Lambert (List, Smithsonian Meteorological
    Tables, 1951): z = R H / (g(phi)/g0 R - H).

    Parameters
    ----------
    height_gpm : array_like
        Geopotential height [geopotential metres].
    latitude_deg : float
        Latitude [deg]; 45 where unknown.

    Returns
    -------
    ndarray
        Geometric altitude above mean sea level [m].

    Examples
    --------
    >>> round(float(geopotential_to_geometric(10000.0, 45.0)), 1)
    10016.2
    """
    phi = np.radians(latitude_deg if np.isfinite(latitude_deg) else 45.0)
    s2 = np.sin(phi) ** 2
    g = 9.7803253359 * (1 + 0.00193185265241 * s2) / np.sqrt(1 - 0.00669437999013 * s2)
    radius = 6378137.0 / (1.006803 - 0.006706 * s2)
    h = np.asarray(height_gpm, float)
    return radius * h / (g / G0 * radius - h)


@dataclass
class Profile:
    """A wind profile as measured: levels sorted by altitude.

    Attributes
    ----------
    station : str
    time_utc : datetime
        Launch (release) time, timezone-aware UTC.
    altitude_m, u_ms, v_ms : ndarray
        Geometric altitude above MSL [m] and wind toward east / north [m/s]
        of the levels that report wind, in the order of the source (quality
        control checks that altitude increases).
    latitude, longitude : float
        [deg], NaN where the source does not say.
    source_file, source_line : str, int
        Where the profile starts in its file (1-based line).
    format : str
        Reader that produced it.
    truncated : bool
        The file ends inside this sounding's table (its reader knows the table's end marker):
        the levels are a prefix of the sounding, flagged by quality control.
    """

    station: str
    time_utc: datetime
    altitude_m: np.ndarray
    u_ms: np.ndarray
    v_ms: np.ndarray
    latitude: float = float("nan")
    longitude: float = float("nan")
    source_file: str = ""
    source_line: int = 0
    format: str = ""
    truncated: bool = False

    def __post_init__(self):
        # a station's name and a file's are the source's own text: what is shown of them is safe
        self.station, self.source_file = printable(self.station), printable(self.source_file)
        if self.time_utc.tzinfo is None:
            self.time_utc = self.time_utc.replace(tzinfo=timezone.utc)
        else:
            self.time_utc = self.time_utc.astimezone(timezone.utc)
        self.altitude_m = np.asarray(self.altitude_m, float)
        self.u_ms = np.asarray(self.u_ms, float)
        self.v_ms = np.asarray(self.v_ms, float)

    #: what every profile id is: the first 16 hex digits of its content hash (and so a safe file name)
    ID_PATTERN = r"[0-9a-f]{16}"

    @property
    def profile_id(self):
        """Stable id: a hash of the normalised content (station, time, levels to 1 cm, 1 mm/s)."""
        if getattr(self, "_id", None) is None:
            self._id = self._hash()
        return self._id

    def _hash(self):
        h = hashlib.sha256()
        h.update(self.station.encode())
        h.update(self.time_utc.strftime("%Y-%m-%dT%H:%M:%SZ").encode())
        for a in (np.round(self.altitude_m, 2), np.round(self.u_ms, 3), np.round(self.v_ms, 3)):
            h.update(np.ascontiguousarray(a + 0.0, "<f8").tobytes())    # + 0.0: no negative zeros
        return h.hexdigest()[:16]

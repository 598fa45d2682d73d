"""Discrete gusts and the in-plane wind components a fly-through needs.

The discrete gust is the 1 - cos shape of eq 20 laid along altitude:

    w(h) = A/2 [1 - cos(pi (h - h_0)/d)]   for h_0 <= h <= h_0 + 2 d,   0 elsewhere,

peaking at A a half-wavelength d above its base h_0. NASA practice for
launch-vehicle assessment (Apollo/Shuttle era) superimposed a 9 m/s gust
with wavelengths of 60-300 m (half-wavelengths 30-150 m) on measured
profiles: F. B. Leahy, "Discrete Gust Model for Launch Vehicle
Assessments", NASA MSFC, 2008. Amplitude, half-wavelength and base altitude
are parameters the sampler disperses.
"""
from dataclasses import dataclass

import numba
import numpy as np

#: Leahy (2008): discrete gust amplitude [m/s] and half-wavelength range [m]
GUST_AMPLITUDE_MS = 9.0
GUST_HALF_WAVELENGTH_M = (30.0, 150.0)


def discrete_gust(altitude_m, base_m, amplitude_ms=GUST_AMPLITUDE_MS, half_wavelength_m=75.0):
    """The 1 - cos gust speed at each altitude [m/s] (module notes).

    Parameters broadcast: a batch of gusts is ``base_m[:, None]`` against an
    altitude grid ``altitude_m[None, :]``.
    """
    return gust_speed(np.asarray(altitude_m, float), base_m, amplitude_ms, half_wavelength_m)


@numba.vectorize(["float64(float64, float64, float64, float64)"], cache=True)
def gust_speed(altitude_m, base_m, amplitude_ms, half_wavelength_m):
    """Eq 20 at one altitude [m/s]: a ufunc for arrays, and a scalar function inside compiled code
    (the fly-through kernel evaluates each sample's gusts with it at every step)."""
    x = (altitude_m - base_m) / half_wavelength_m
    if 0.0 <= x <= 2.0:
        return 0.5 * amplitude_ms * (1.0 - np.cos(np.pi * x))
    return 0.0


def in_plane_components(u_ms, v_ms, azimuth_deg):
    """Along-track (pitch plane) and cross-track (yaw plane) wind [m/s].

    Parameters
    ----------
    u_ms, v_ms : array_like
        Wind toward east and north [m/s].
    azimuth_deg : float or array_like
        Flight azimuth: the direction of flight, clockwise from north [deg].

    Returns
    -------
    along, cross : ndarray
        ``along`` toward the flight direction (a tail wind is positive),
        ``cross`` toward the right of it.
    """
    az = np.radians(azimuth_deg)
    u, v = np.asarray(u_ms, float), np.asarray(v_ms, float)
    return u * np.sin(az) + v * np.cos(az), u * np.cos(az) - v * np.sin(az)


@dataclass(frozen=True)
class Gust:
    """A discrete gust to superimpose: base altitude [m], amplitude [m/s],
    half-wavelength [m], in the ``"pitch"`` (along-track) or ``"yaw"`` (cross-track) plane,
    and its sign (+1 along the plane's positive direction)."""

    base_m: float
    amplitude_ms: float = GUST_AMPLITUDE_MS
    half_wavelength_m: float = 75.0
    plane: str = "pitch"
    sign: float = 1.0


def with_gust(altitude_m, u_ms, v_ms, azimuth_deg, gust):
    """Profile (u, v) with ``gust`` added in its plane for a flight at ``azimuth_deg``."""
    w = gust.sign * discrete_gust(altitude_m, gust.base_m, gust.amplitude_ms, gust.half_wavelength_m)
    az = np.radians(azimuth_deg)
    if gust.plane == "pitch":
        du, dv = w * np.sin(az), w * np.cos(az)
    elif gust.plane == "yaw":
        du, dv = w * np.cos(az), -w * np.sin(az)
    else:
        raise ValueError(f"gust plane must be 'pitch' or 'yaw', not {gust.plane!r}")
    return np.asarray(u_ms) + du, np.asarray(v_ms) + dv

"""Quality control of measured profiles and interpolation onto a fixed altitude grid.

Nothing is dropped silently: a rejected profile keeps its reasons (with the
altitudes concerned) and is stored and listed as rejected.
"""
import dataclasses
from dataclasses import dataclass, field

import numpy as np


#: the altitude grids a store may have [m]: finer than a metre resolves nothing a sounding holds,
#: and makes an array of 30 km / step points per profile (a fuzzed --grid-m 1e-94 asked for 1e98)
GRID_M_RANGE = (1.0, 5000.0)


@dataclass(frozen=True)
class QCConfig:
    """Acceptance criteria (defaults suit ascent through max-q of a large launch vehicle).

    Attributes
    ----------
    min_top_m : float
        Highest wind level must reach this [m] (above the max-q band).
    max_bottom_m : float
        Lowest wind level must be at or below this [m] (the launch pad's winds matter too).
    band_m : (float, float)
        Altitude band where gaps matter most [m].
    max_gap_m : float
        Largest allowed gap between wind levels inside the band [m]. Rawinsonde
        mandatory levels above 200 hPa are 2-2.6 km apart; a wider gap can
        hide a jet core.
    max_speed_ms : float
        Speeds above this are unphysical for the troposphere and lower stratosphere [m/s].
    min_levels : int
        Fewest wind levels a profile may have.
    grid_m : float
        Spacing of the fixed altitude grid [m].
    max_reversal_m : float
        Largest height reversal between adjacent levels that is repaired rather than rejected [m]
        (:func:`repair_reversals`). Heights are reported in whole metres and derived from
        pressures given to 0.1 hPa, which is 3.5 m of height at 200 hPa and 7 m at 100 hPa
        (scale height 7 km): a reversal of up to 3 m between adjacent levels is below the data's
        vertical resolution, not a fault of the sounding.
    """

    min_top_m: float = 18000.0
    max_bottom_m: float = 2000.0
    band_m: tuple = (5000.0, 16000.0)
    max_gap_m: float = 3000.0
    max_speed_ms: float = 150.0
    min_levels: int = 10
    grid_m: float = 50.0
    max_reversal_m: float = 3.0


@dataclass
class QCResult:
    """What quality control found: ``accepted``, the ``reasons`` it is not, the ``notes`` on what
    was repaired or flagged, and the ``profile`` as checked (reversals repaired): what is gridded."""

    accepted: bool
    reasons: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    profile: object = field(default=None, repr=False)

    @property
    def reason(self):
        return "; ".join(self.reasons)

    @property
    def note(self):
        return "; ".join(self.notes)


def quality_control(profile, config=QCConfig()):
    """Check a profile against ``config``.

    Height reversals of at most ``config.max_reversal_m`` are repaired first
    (:func:`repair_reversals`) and noted; a larger one rejects the profile.

    Returns
    -------
    QCResult
        Rejected with every reason found, e.g. ``"top 14.2 km below 18.0 km"``.
    """
    raw = (profile.altitude_m, profile.u_ms, profile.v_ms)
    bad = ~(np.isfinite(raw[0]) & np.isfinite(raw[1]) & np.isfinite(raw[2]))
    if bad.any():
        return QCResult(False, [f"non-finite altitude or wind at level {int(np.argmax(bad)) + 1}"], profile=profile)
    notes = ["truncated: the file ends inside this sounding's table"] if profile.truncated else []
    z, u, v, merged = repair_reversals(*raw, config.max_reversal_m)
    if merged:
        notes.append(f"{len(merged)} height reversal(s) of at most {config.max_reversal_m:g} m repaired by "
                     f"merging the two levels (largest {max(merged):.1f} m)")
        profile = dataclasses.replace(profile, altitude_m=z, u_ms=u, v_ms=v)
    reasons = []
    if len(z) < config.min_levels:
        reasons.append(f"only {len(z)} wind levels (need {config.min_levels})")
    if len(z) == 0:
        return QCResult(False, reasons, notes, profile)
    dz = np.diff(z)
    if np.any(dz < 0):
        k = int(np.argmax(dz < 0))
        reasons.append(f"heights not increasing at level {k + 2} ({z[k]:.0f} m then {z[k + 1]:.0f} m, a reversal "
                       f"beyond the {config.max_reversal_m:g} m of the data's resolution)")
    if float(np.min(z)) > config.max_bottom_m:
        reasons.append(f"lowest wind level at {np.min(z) / 1000:.1f} km, above {config.max_bottom_m / 1000:.1f} km")
    top = float(np.max(z))
    if top < config.min_top_m:
        reasons.append(f"top {top / 1000:.1f} km below {config.min_top_m / 1000:.1f} km")
    speed = np.hypot(u, v)
    if np.any(speed > config.max_speed_ms):
        k = int(np.argmax(speed))
        reasons.append(f"unphysical speed {speed[k]:.0f} m/s at {z[k] / 1000:.1f} km")
    lo, hi = config.band_m
    points = np.union1d(np.clip(z, lo, hi), [lo, hi])           # the band's coverage by wind levels
    gaps = np.diff(points)
    if gaps.max() > config.max_gap_m:
        k = int(np.argmax(gaps))
        reasons.append(f"gap of {gaps[k] / 1000:.1f} km in the {lo / 1000:.0f}-{hi / 1000:.0f} km band "
                       f"above {points[k] / 1000:.1f} km")
    return QCResult(not reasons, reasons, notes, profile)


def repair_reversals(altitude_m, u_ms, v_ms, max_reversal_m):
    """Merge each pair of adjacent levels whose height reverses by at most ``max_reversal_m``.

    The two levels are one measurement within the heights' resolution (see
    :class:`QCConfig`): they are replaced by one level at their mean height with their mean wind,
    which leaves the wind profile's shape above and below untouched. A larger reversal is left for
    quality control to reject.

    Returns
    -------
    altitude_m, u_ms, v_ms : ndarray
        The levels after the merges.
    merged : list of float
        The size of each reversal merged [m].

    Examples
    --------
    >>> z, u, v, merged = repair_reversals([0.0, 7945.0, 7944.0, 9000.0], [1.0, 2.0, 4.0, 5.0], [0.0] * 4, 3.0)
    >>> z.tolist(), u.tolist(), merged
    ([0.0, 7944.5, 9000.0], [1.0, 3.0, 5.0], [1.0])
    """
    z, u, v = (np.array(a, float) for a in (altitude_m, u_ms, v_ms))
    merged = []
    while True:                    # one pair at a time: a merged level can reverse against the next
        dz = np.diff(z)
        small = np.flatnonzero((dz < 0) & (dz >= -max_reversal_m))
        if not small.size:
            return z, u, v, merged
        k = int(small[0])
        merged.append(float(-dz[k]))
        z, u, v = (np.concatenate([a[:k], [(a[k] + a[k + 1]) / 2], a[k + 2:]]) for a in (z, u, v))


def grid_levels(bottom_m, top_m, grid_m=50.0):
    """The store's altitude grid over [bottom_m, top_m]: the multiples of ``grid_m`` within it."""
    return np.arange(np.ceil(bottom_m / grid_m), np.floor(top_m / grid_m) + 1) * grid_m


def to_grid(profile, grid_m=50.0):
    """Profile interpolated linearly onto a fixed altitude grid.

    Returns
    -------
    altitude_m, u_ms, v_ms : ndarray
        Grid from the first multiple of ``grid_m`` at or above the lowest
        level to the last at or below the top.
    interpolated : ndarray of bool
        True where no measured level lies within half a grid step: the
        value spans a gap between measurements.
    """
    z, order = np.unique(profile.altitude_m, return_index=True)       # sorted, duplicates dropped
    u, v = profile.u_ms[order], profile.v_ms[order]
    grid = grid_levels(z[0], z[-1], grid_m)
    gu, gv = np.interp(grid, z, u), np.interp(grid, z, v)
    k = np.clip(np.searchsorted(z, grid), 1, len(z) - 1)
    nearest = np.minimum(np.abs(grid - z[k - 1]), np.abs(z[k] - grid))
    return grid, gu, gv, nearest > grid_m / 2

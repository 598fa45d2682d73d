"""NOAA IGRA version 2 station files (fixed width, many soundings per file).

Header (``#``): ID 2-12, YEAR 14-17, MONTH 19-20, DAY 22-23, HOUR 25-26 (99
missing), RELTIME 28-31, NUMLEV 33-36, LAT 56-62, LON 64-71 (deg x 1e4). Data:
PRESS 10-15 [Pa], GPH 17-21 [gpm], WDIR 41-45 [deg], WSPD 47-51 [0.1 m/s];
-9999 missing, -8888 removed by QC. Heights are geopotential and converted
to geometric. Many significant wind levels report pressure but no height;
their height is interpolated linearly in ln(pressure) between the levels
that report both (the hydrostatic relation for a layer of uniform
temperature), and wind levels outside that range are left out. Levels come ordered by
pressure, with height-only (wind) levels placed among or after them, so the
reader sorts them by altitude.
Reference: IGRA v2 data format description, NOAA NCEI (igra2-data-format.txt).
"""
from datetime import datetime

import numpy as np

from dispersion.errors import WindFormatError
from dispersion.winds.profile import Profile, geopotential_to_geometric, wind_components


def _int(line, a, b, path, lineno, what):
    text = line[a - 1:b]
    try:
        return int(text)
    except ValueError:
        raise WindFormatError(path, lineno, f"IGRA {what} in columns {a}-{b} is not a number: {text!r}") from None


def parse_igra2(text, path="<igra2>"):
    """All soundings of an IGRA v2 file that report wind (see module notes)."""
    lines = text.splitlines()
    out = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
            continue
        if not line.startswith("#"):
            raise WindFormatError(path, i + 1, "expected an IGRA header line starting with '#'")
        if len(line) < 71:
            raise WindFormatError(path, i + 1, f"IGRA header line too short ({len(line)} characters, need 71)")
        station = line[1:12].strip()
        year, month, day = (_int(line, a, b, path, i + 1, w) for a, b, w in ((14, 17, "year"), (19, 20, "month"), (22, 23, "day")))
        hour = _int(line, 25, 26, path, i + 1, "hour")
        reltime = line[27:31].strip()
        nlev = _int(line, 33, 36, path, i + 1, "level count")
        if nlev < 0:
            raise WindFormatError(path, i + 1, f"IGRA header announces {nlev} levels")
        lat = _int(line, 56, 62, path, i + 1, "latitude") / 1e4
        lon = _int(line, 64, 71, path, i + 1, "longitude") / 1e4
        if hour == 99:                                   # release time HHMM when the nominal hour is missing
            if not (reltime[:2].isdigit() and int(reltime[:2]) < 24):
                raise WindFormatError(path, i + 1, "IGRA header gives neither the hour nor the release time")
            hour = int(reltime[:2])
        try:
            when = datetime(year, month, day, hour)
        except ValueError as e:
            raise WindFormatError(path, i + 1, f"IGRA header date is invalid: {e}") from None
        start = i + 1
        body = lines[i + 1:i + 1 + nlev]
        if len(body) < nlev:
            raise WindFormatError(path, i + 1 + len(body), f"truncated: header announces {nlev} levels, "
                                                           f"file ends after {len(body)}")
        press, gph, wdir, wspd = [], [], [], []
        for k, row in enumerate(body):
            lineno = i + 2 + k
            if row.startswith("#") or len(row.rstrip()) < 51:
                raise WindFormatError(path, lineno, "garbled or partial IGRA data line")
            press.append(_int(row, 10, 15, path, lineno, "pressure"))
            gph.append(_int(row, 17, 21, path, lineno, "geopotential height"))
            wdir.append(_int(row, 41, 45, path, lineno, "wind direction"))
            wspd.append(_int(row, 47, 51, path, lineno, "wind speed"))
        press, gph, wdir, wspd = (np.array(x, float) for x in (press, gph, wdir, wspd))
        known = (gph > -8888) & (press > 0)
        fill = (gph <= -8888) & (press > 0)
        if known.sum() >= 2 and fill.any():
            lnp = np.log(press[known])
            order = np.argsort(lnp)
            inside = fill & (press <= press[known].max()) & (press >= press[known].min())
            gph[inside] = np.interp(np.log(press[inside]), lnp[order], gph[known][order])
        ok = (gph > -8888) & (wdir >= 0) & (wspd >= 0)
        u, v = wind_components(wspd[ok] / 10.0, wdir[ok])
        z = geopotential_to_geometric(gph[ok], lat)
        order = np.argsort(z, kind="stable")
        out.append(Profile(station, when, z[order], u[order], v[order], lat, lon, path, start, "igra2"))
        i += 1 + nlev
    return out

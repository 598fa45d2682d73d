"""A plain CSV profile with its units in the header, as a Jimsphere or wind-profiler user exports.

::

    # station: XMR
    # time_utc: 2026-12-14T11:00:00Z
    # latitude: 28.47          (optional, deg)
    # longitude: -80.57        (optional, deg)
    # altitude: geometric      (or geopotential)
    altitude_m,speed_ms,direction_deg
    0,3.1,250
    ...

The altitude column is ``altitude_<unit>`` (m, ft, km); the wind either
``speed_<unit>`` and ``direction_deg`` (meteorological: the direction it
blows FROM) or ``u_<unit>`` and ``v_<unit>`` (toward east and north), with
speed units ms, kt, fts or kmh.
"""
import csv
from datetime import datetime

import numpy as np

from dispersion.errors import WindFormatError
from dispersion.winds.profile import KNOT, Profile, geopotential_to_geometric, wind_components

LENGTH = {"m": 1.0, "ft": 0.3048, "km": 1000.0}
SPEED = {"ms": 1.0, "kt": KNOT, "fts": 0.3048, "kmh": 1 / 3.6}


def _unit(name, table, path):
    unit = name.split("_", 1)[1] if "_" in name else ""
    if unit not in table:
        raise WindFormatError(path, None, f"column {name!r}: unit must be one of {', '.join(table)}")
    return table[unit]


def parse_csv(text, path="<csv>"):
    meta, body, header_line = {}, [], None
    lines = text.splitlines()
    for i, ln in enumerate(lines, start=1):
        s = ln.strip()
        if not s:
            continue
        if s.startswith("#"):
            if ":" in s:
                key, value = s[1:].split(":", 1)
                meta[key.strip().lower()] = value.strip()
            continue
        if header_line is None:
            header_line = i
            header = [c.strip().lower() for c in next(csv.reader([s]))]
            continue
        body.append((i, s))
    if header_line is None:
        raise WindFormatError(path, 1, "no header row")
    for key in ("station", "time_utc"):
        if key not in meta:
            raise WindFormatError(path, 1, f"missing '# {key}: ...' line")
    try:
        when = datetime.fromisoformat(meta["time_utc"].replace("Z", "+00:00"))
    except ValueError:
        raise WindFormatError(path, 1, f"time_utc {meta['time_utc']!r} is not ISO 8601") from None
    try:
        lat = float(meta.get("latitude", "nan"))
        lon = float(meta.get("longitude", "nan"))
    except ValueError:
        raise WindFormatError(path, 1, "latitude/longitude must be numbers") from None
    alt = [c for c in header if c.startswith("altitude_")]
    if len(alt) != 1:
        raise WindFormatError(path, header_line, "need exactly one altitude_<unit> column")
    ia, fa = header.index(alt[0]), _unit(alt[0], LENGTH, path)
    sp = [c for c in header if c.startswith("speed_")]
    uu = [c for c in header if c.startswith("u_")]
    if sp and "direction_deg" in header:
        cols, polar, fs = (header.index(sp[0]), header.index("direction_deg")), True, _unit(sp[0], SPEED, path)
    elif uu and any(c.startswith("v_") for c in header):
        vv = next(c for c in header if c.startswith("v_"))
        cols, polar, fs = (header.index(uu[0]), header.index(vv)), False, _unit(uu[0], SPEED, path)
        if _unit(vv, SPEED, path) != fs:
            raise WindFormatError(path, header_line, f"columns {uu[0]!r} and {vv!r} must have the same unit")
    else:
        raise WindFormatError(path, header_line, "need speed_<unit> and direction_deg, or u_<unit> and v_<unit>")
    data = []
    for i, s in body:
        row = next(csv.reader([s]))
        try:
            data.append([float(row[ia]), float(row[cols[0]]), float(row[cols[1]])])
            if not np.all(np.isfinite(data[-1])):
                raise ValueError           # a plain CSV lists measured levels only: no missing values
        except (ValueError, IndexError):
            raise WindFormatError(path, i, f"garbled or partial row: {s[:60]!r}") from None
    if not data:
        raise WindFormatError(path, header_line, "no data rows")
    a = np.array(data)
    z = a[:, 0] * fa
    if meta.get("altitude", "geometric").lower().startswith("geopot"):
        z = geopotential_to_geometric(z, lat)
    u, v = wind_components(a[:, 1] * fs, a[:, 2]) if polar else (a[:, 1] * fs, a[:, 2] * fs)
    return [Profile(meta["station"], when, z, u, v, lat, lon, path, header_line, "csv")]

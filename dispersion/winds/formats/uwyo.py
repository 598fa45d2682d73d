"""University of Wyoming soundings: TEXT:LIST (the printed table) and TEXT:CSV.

TEXT:LIST, as served (HTML with ``<H2>`` titles and ``<PRE>`` tables) or
with the HTML stripped: per sounding a title ``... Observations at HHZ DD Mon
YYYY``, a header of 7-character columns (PRES, HGHT, ..., DRCT, SKNT, ...)
and a units row. HGHT is geopotential [gpm], DRCT [deg, from], SKNT [knot].
Columns are read by position, not by whitespace: blank fields are missing
values. The "Station information" block gives the latitude and longitude.
"""
import csv
import io
import re
from datetime import datetime
from pathlib import Path

import numpy as np

from dispersion.errors import WindFormatError
from dispersion.winds.profile import KNOT, Profile, geopotential_to_geometric, wind_components

TITLE = re.compile(r"(?:<H2>)?\s*(\S+)(?:\s+(.*?))?\s+Observations at (\d\d)Z (\d\d) (\w{3}) (\d{4})")
INFO = re.compile(r"^\s*Station (latitude|longitude|number|identifier):\s*(\S+)")


def _title_time(m, path, lineno):
    try:
        return datetime.strptime(f"{m.group(6)} {m.group(5)} {m.group(4)} {m.group(3)}", "%Y %b %d %H")
    except ValueError:
        raise WindFormatError(path, lineno, f"unreadable sounding time in title: {m.group(0)!r}") from None


def _field(row, k, path, lineno):
    end = len(row.rstrip())
    if 7 * k < end < 7 * k + 7:                          # the line stops inside this right-aligned field
        raise WindFormatError(path, lineno, f"partial line: column {k + 1} of the sounding table is cut off")
    text = row[7 * k:7 * k + 7].strip()
    if not text:
        return np.nan
    try:
        value = float(text)
    except ValueError:
        value = np.nan
    if not np.isfinite(value):
        raise WindFormatError(path, lineno, f"garbled value {text!r} in column {k + 1} of a sounding table")
    return value


def parse_uwyo_list(text, path="<uwyo>"):
    """Every sounding of a UWyo TEXT:LIST file or page (see module notes)."""
    lines = text.splitlines()
    titles = [(i, m) for i, line in enumerate(lines) if "Observations at" in line and (m := TITLE.search(line))]
    if not titles:
        raise WindFormatError(path, 1, "no 'Observations at' title line: not a UWyo TEXT:LIST sounding")
    out = []
    for n, (i, m) in enumerate(titles):
        end = titles[n + 1][0] if n + 1 < len(titles) else len(lines)
        block = lines[i + 1:end]
        header = next((k for k, ln in enumerate(block) if ln.split()[:2] == ["PRES", "HGHT"]), None)
        if header is None:
            raise WindFormatError(path, i + 1, "sounding without a PRES HGHT ... column header")
        names = block[header].split()
        try:
            ih, idir, ispd = names.index("HGHT"), names.index("DRCT"), names.index("SKNT")
        except ValueError:
            raise WindFormatError(path, i + header + 2, "column header lacks HGHT, DRCT or SKNT") from None
        info, rows, table_done = {}, [], False
        k = header + 2                                   # skip the units row
        while k < len(block) and block[k].lstrip().startswith("-"):
            k += 1
        for j in range(k, len(block)):
            row = block[j]
            if "Station " in row:
                mi = INFO.match(row)
                if mi:
                    info[mi.group(1)] = mi.group(2)
                    continue
            if table_done:
                continue
            stripped = row.strip()
            if not stripped:
                table_done = bool(rows)
                continue
            if stripped.startswith("-") and not re.match(r"^-?\d", stripped):
                continue
            if stripped.startswith("<") or "Station" in row:
                table_done = bool(rows)                  # the table ends; station information may follow
                continue
            if not re.match(r"^\s*-?\d", row):
                raise WindFormatError(path, i + j + 2, f"garbled line in sounding table: {stripped[:40]!r}")
            rows.append((i + j + 2, row))
        if not rows:
            raise WindFormatError(path, i + 1, "sounding with no data rows (truncated?)")
        for key in ("latitude", "longitude"):
            if key in info:
                try:
                    info[key] = float(info[key])
                except ValueError:
                    raise WindFormatError(path, i + 1, f"unreadable station {key} {info[key]!r}") from None
        lat, lon = info.get("latitude", np.nan), info.get("longitude", np.nan)
        h = np.array([_field(r, ih, path, ln) for ln, r in rows])
        d = np.array([_field(r, idir, path, ln) for ln, r in rows])
        s = np.array([_field(r, ispd, path, ln) for ln, r in rows])
        ok = np.isfinite(h) & np.isfinite(d) & np.isfinite(s)
        u, v = wind_components(s[ok] * KNOT, d[ok])
        station = info.get("number", m.group(1))
        out.append(Profile(station, _title_time(m, path, i + 1), geopotential_to_geometric(h[ok], lat), u, v,
                           lat, lon, path, i + 1, "uwyo_list",
                           truncated=not table_done and end == len(lines)))   # no blank, </PRE> or station block
    return out


NAME = re.compile(r"(?P<station>\d{5}|[A-Za-z]{3,4})\D*?(?P<time>\d{10})")


def parse_uwyo_csv(text, path="<uwyo-csv>"):
    """A UWyo TEXT:CSV sounding: the classic ``PRES,HGHT,...,DRCT,SKNT`` table (heights in gpm,
    speeds in knots, the station and time from a ``STATION.YYYYMMDDHH`` file name) or the newer
    ``time,longitude,latitude,...,geopotential height_m,...,wind direction_degree,wind speed_m/s``."""
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    header = [c.strip().lower() for c in rows[0]]
    station, when = None, None
    m = NAME.search(Path(path).name)
    if m:
        try:
            station, when = m.group("station"), datetime.strptime(m.group("time"), "%Y%m%d%H")
        except ValueError:
            raise WindFormatError(path, None, f"file name time {m.group('time')!r} is not a valid YYYYMMDDHH") from None
    if "hght" in header:
        missing = [c for c in ("drct", "sknt") if c not in header]
        if missing:
            raise WindFormatError(path, 1, f"CSV header lacks {', '.join(c.upper() for c in missing)}")
        ih, idir, ispd = header.index("hght"), header.index("drct"), header.index("sknt")
        scale, ilat, ilon, itime = KNOT, None, None, None
        body = rows[1:]
        if body and not re.match(r"^\s*-?\d", body[0][0]):
            body = body[1:]                                   # units row
    else:
        need = ("geopotential height_m", "wind direction_degree", "wind speed_m/s")
        if not all(n in header for n in need):
            raise WindFormatError(path, 1, f"CSV header lacks {', '.join(n for n in need if n not in header)}")
        ih, idir, ispd = (header.index(n) for n in need)
        scale = 1.0
        both = "latitude" in header and "longitude" in header
        ilat = header.index("latitude") if both else None
        ilon = header.index("longitude") if both else None
        itime = header.index("time") if "time" in header else None
        body = rows[1:]
    if station is None:
        raise WindFormatError(path, 1, "no station and time: name the file STATION.YYYYMMDDHH (e.g. 72210.2024010112)")
    h, d, s, lat, lon = [], [], [], np.nan, np.nan
    for k, r in enumerate(body, start=2):
        try:
            vals = [float(r[i]) if r[i].strip() else np.nan for i in (ih, idir, ispd)]
            if ilat is not None and np.isnan(lat):
                lat, lon = float(r[ilat]), float(r[ilon])
            if itime is not None and k == 2:
                when = datetime.strptime(r[itime].strip()[:19], "%Y-%m-%d %H:%M:%S")
            if not all(np.isfinite(v) or np.isnan(v) for v in vals) or any(np.isinf(vals)):
                raise ValueError
        except (ValueError, IndexError):
            raise WindFormatError(path, k, f"garbled or partial CSV row: {','.join(r)[:60]!r}") from None
        h.append(vals[0])
        d.append(vals[1])
        s.append(vals[2])
    h, d, s = (np.array(x) for x in (h, d, s))
    ok = np.isfinite(h) & np.isfinite(d) & np.isfinite(s)
    u, v = wind_components(s[ok] * scale, d[ok])
    return [Profile(station, when, geopotential_to_geometric(h[ok], lat), u, v, lat, lon, path, 1, "uwyo_csv")]

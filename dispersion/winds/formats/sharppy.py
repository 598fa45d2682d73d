"""SPC / SHARPpy ``%RAW%`` soundings.

``%TITLE%``, a line `` STN YYMMDD/HHMM``, a column header, ``%RAW%``, then rows
``LEVEL [hPa], HGHT [m MSL], TEMP, DWPT, WDIR [deg], WSPD [knot]`` to
``%END%``; -9999 is missing. HGHT is taken as geopotential (radiosonde
practice) and converted at 45 deg latitude, the files giving none.
"""
from datetime import datetime

import numpy as np

from dispersion.errors import WindFormatError
from dispersion.winds.profile import KNOT, Profile, geopotential_to_geometric, wind_components


def parse_sharppy(text, path="<sharppy>"):
    lines = text.splitlines()
    try:
        t = next(i for i, ln in enumerate(lines) if ln.strip() == "%TITLE%")
        raw = next(i for i, ln in enumerate(lines) if ln.strip() == "%RAW%")
    except StopIteration:
        raise WindFormatError(path, 1, "missing %TITLE% or %RAW% marker") from None
    title = lines[t + 1].split() if t + 1 < len(lines) else []
    if len(title) < 2:
        raise WindFormatError(path, t + 2, "title line must be 'STN YYMMDD/HHMM'")
    try:
        when = datetime.strptime(title[1], "%y%m%d/%H%M")
    except ValueError:
        raise WindFormatError(path, t + 2, f"unreadable time {title[1]!r} (expected YYMMDD/HHMM)") from None
    if when > datetime.now():                          # two-digit years: 53 is 1953, not 2053
        when = when.replace(year=when.year - 100)
    rows, end = [], None
    for i in range(raw + 1, len(lines)):
        ln = lines[i].strip()
        if ln == "%END%":
            end = i
            break
        if not ln:
            continue
        parts = [p.strip() for p in ln.split(",")]
        try:
            rows.append([float(p) for p in parts[:6]])
            if len(parts) < 6:
                raise ValueError
        except ValueError:
            raise WindFormatError(path, i + 1, f"garbled or partial %RAW% row: {ln[:60]!r}") from None
    if end is None:
        raise WindFormatError(path, len(lines), "truncated: no %END% marker")
    a = np.array(rows) if rows else np.zeros((0, 6))
    ok = np.all(np.isfinite(a[:, [1, 4, 5]]) & (a[:, [1, 4, 5]] > -9998), axis=1)     # NaN: missing
    u, v = wind_components(a[ok, 5] * KNOT, a[ok, 4])
    return [Profile(title[0], when, geopotential_to_geometric(a[ok, 1]), u, v, source_file=path,
                    source_line=t + 1, format="sharppy")]

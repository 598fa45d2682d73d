"""Range Reference Atmosphere monthly wind statistics (EarthGRAM ``T1sssyy.txt`` tables).

Thirteen tables (January ... December, Annual) of, per geometric altitude
Z [km]: MEAN U, SD U [m/s], R(U,V), MEAN V, SD V, MEAN WS, SD WS [m/s],
SKEW WS, NOBS. U is toward the east, V toward the north. Reference:
"Cape Canaveral Air Force Station Range Reference Atmosphere 2019", as
distributed with NASA MSFC EarthGRAM (GRAM Suite).
"""
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dispersion.errors import WindFormatError

MONTHS = ("January", "February", "March", "April", "May", "June", "July", "August", "September",
          "October", "November", "December", "Annual")
COLUMNS = ("altitude_km", "mean_u", "sd_u", "r_uv", "mean_v", "sd_v", "mean_ws", "sd_ws", "skew_ws", "nobs")


@dataclass(frozen=True)
class MonthlyWinds:
    """Vector-wind statistics of one month at one site, per altitude.

    Attributes
    ----------
    altitude_m : ndarray
        Geometric altitude [m].
    mean_u, sd_u, mean_v, sd_v : ndarray
        Mean and standard deviation of the east and north components [m/s].
    r_uv : ndarray
        Correlation of u and v at the same altitude.
    mean_ws, sd_ws : ndarray
        Mean and standard deviation of the scalar wind speed [m/s].
    nobs : ndarray
        Soundings behind each row.
    """

    station: str
    month: str
    altitude_m: np.ndarray
    mean_u: np.ndarray
    sd_u: np.ndarray
    r_uv: np.ndarray
    mean_v: np.ndarray
    sd_v: np.ndarray
    mean_ws: np.ndarray
    sd_ws: np.ndarray
    nobs: np.ndarray


def read_rra_winds(path):
    """All thirteen monthly tables of an RRA winds file.

    Returns
    -------
    dict of str to MonthlyWinds
        Keyed by month name (``"January"`` ... ``"December"``, ``"Annual"``).
    """
    path = Path(path)
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError as e:
        raise WindFormatError(path, None, f"cannot read file: {e.strerror}") from e
    station = next((ln.split("=")[1].split()[0] for ln in lines if ln.strip().upper().startswith("STATION =")), "")
    names = {m.upper(): m for m in MONTHS}
    tables, month, rows = {}, None, []

    def close():
        if month and rows:
            a = np.array(rows)
            a = a[~np.all(a[:, 1:9] == 0, axis=1)]        # the all-zero placeholder row at Z = 0
            tables[month] = MonthlyWinds(station, month, a[:, 0] * 1000.0, *(a[:, k] for k in (1, 2, 3, 4, 5, 6, 7)),
                                         a[:, 9])
    for i, line in enumerate(lines, start=1):
        word = line.strip().upper()
        if word in names:
            word = names[word]
            close()
            month, rows = word, []
            continue
        parts = line.split()
        if month and len(parts) == 10 and parts[0][0].isdigit():
            try:
                rows.append([float(x) for x in parts])
            except ValueError:
                raise WindFormatError(path, i, f"garbled RRA row: {line.strip()[:60]!r}") from None
    close()
    missing = [m for m in MONTHS if m not in tables]
    if missing:
        raise WindFormatError(path, None, f"no table for {', '.join(missing)} (truncated, or not an RRA T1 file?)")
    grid = tables["January"].altitude_m
    for m, t in tables.items():
        if not np.array_equal(t.altitude_m, grid):
            raise WindFormatError(path, None, f"the {m} table has {len(t.altitude_m)} altitudes, January "
                                              f"{len(grid)} (truncated file?)")
    return tables

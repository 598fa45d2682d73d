"""U.S. Standard Atmosphere 1976, 0 to 86 km geometric altitude.

Temperature is piecewise linear in geopotential altitude H = r0 z/(r0 + z)
(r0 = 6356.766 km); pressure follows hydrostatically in each layer, and
density from the ideal-gas law. Reference: U.S. Standard Atmosphere, 1976,
NOAA/NASA/USAF, NOAA-S/T 76-1562, Table 4 and eqs 18, 33a, 33b, 42.
"""
import numpy as np

R_STAR = 8.31432          # universal gas constant of the 1976 standard [N m / (mol K)]
M0 = 0.0289644            # mean molar mass of air [kg/mol]
G0 = 9.80665              # [m/s^2]
R0 = 6356766.0            # effective Earth radius of the geopotential relation [m]
GAMMA = 1.4

#: layer bases: geopotential altitude [m], lapse rate [K/m]
H_BASE = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0])
LAPSE = np.array([-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002])


def _bases():
    t = [288.15]
    p = [101325.0]
    for k in range(len(H_BASE) - 1):
        dh = H_BASE[k + 1] - H_BASE[k]
        t1 = t[k] + LAPSE[k] * dh
        if LAPSE[k] == 0:
            p1 = p[k] * np.exp(-G0 * M0 * dh / (R_STAR * t[k]))
        else:
            p1 = p[k] * (t[k] / t1) ** (G0 * M0 / (R_STAR * LAPSE[k]))
        t.append(t1)
        p.append(p1)
    return np.array(t), np.array(p)


T_BASE, P_BASE = _bases()


def standard_atmosphere(altitude_m):
    """Temperature [K], pressure [Pa], density [kg/m^3] and speed of sound [m/s].

    Parameters
    ----------
    altitude_m : array_like
        Geometric altitude above mean sea level [m], 0 to 86,000.

    Returns
    -------
    temperature, pressure, density, sound_speed : ndarray

    Examples
    --------
    >>> t, p, rho, a = standard_atmosphere(0.0)
    >>> float(t), float(p), round(float(rho), 4), round(float(a), 2)
    (288.15, 101325.0, 1.225, 340.29)
    """
    z = np.asarray(altitude_m, float)
    if np.any((z < -5000) | (z > 86000)):
        raise ValueError("the 1976 standard atmosphere here covers -5 to 86 km geometric altitude")
    h = R0 * z / (R0 + z)
    k = np.clip(np.searchsorted(H_BASE, h, side="right") - 1, 0, len(H_BASE) - 1)
    dh = h - H_BASE[k]
    lapse, tb, pb = LAPSE[k], T_BASE[k], P_BASE[k]
    t = tb + lapse * dh
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(lapse == 0, pb * np.exp(-G0 * M0 * dh / (R_STAR * tb)),
                     pb * (tb / t) ** (G0 * M0 / (R_STAR * np.where(lapse == 0, 1.0, lapse))))
    rho = p * M0 / (R_STAR * t)
    return t, p, rho, np.sqrt(GAMMA * R_STAR * t / M0)


def dynamic_pressure(altitude_m, velocity_ms):
    """q = rho V^2 / 2 [Pa] in the standard atmosphere."""
    return 0.5 * standard_atmosphere(altitude_m)[2] * np.asarray(velocity_ms, float) ** 2

"""One internal unit system (SI: m, kg, s, N, rad) and conversion from files.

Scenario files declare ``units = "SI"`` or ``units = "US"`` (ft, slug, lbf,
s, rad; the monograph's system). Both are coherent, so a quantity's
conversion factor follows from its dimension, written as exponents of
length, mass and time. Angles are always radians and carry no factor.
"""
import math
from dataclasses import dataclass

#: Exponents (length, mass, time) of the dimensions the schema uses.
DIMENSIONS = {
    "-": (0, 0, 0),
    "length": (1, 0, 0),
    "1/length": (-1, 0, 0),
    "mass": (0, 1, 0),
    "inertia": (2, 1, 0),
    "mass*length": (1, 1, 0),
    "force": (1, 1, -2),
    "force/angle": (1, 1, -2),
    "velocity": (1, 0, -1),
    "acceleration": (1, 0, -2),
    "time": (0, 0, 1),
    "1/time": (0, 0, -1),
    "1/time^2": (0, 0, -2),
    "angle/acceleration": (-1, 0, 2),
    "area": (2, 0, 0),
    "volume": (3, 0, 0),
    "pressure": (-1, 1, -2),
    "moment": (2, 1, -2),
}

UNIT_SYSTEMS = {
    "SI": {"length": 1.0, "mass": 1.0, "names": ("m", "kg", "s", "N")},
    "US": {"length": 0.3048, "mass": 14.593902937, "names": ("ft", "slug", "s", "lbf")},
}


@dataclass(frozen=True)
class UnitSystem:
    """Conversion between a file's unit system and SI.

    Parameters
    ----------
    name : {"SI", "US"}
    """

    name: str

    def factor(self, dimension):
        """Multiply a file value of ``dimension`` by this to get SI."""
        lexp, mexp, _ = DIMENSIONS[dimension]
        system = UNIT_SYSTEMS[self.name]
        return system["length"] ** lexp * system["mass"] ** mexp

    def symbol(self, dimension):
        """Human-readable unit of ``dimension`` in this system, e.g. ``ft/s^2``."""
        length, mass, time, force = UNIT_SYSTEMS[self.name]["names"]
        return {
            "-": "-",
            "length": length,
            "1/length": f"1/{length}",
            "mass": mass,
            "inertia": f"{mass}*{length}^2",
            "mass*length": f"{mass}*{length}",
            "force": force,
            "force/angle": f"{force}/rad",
            "velocity": f"{length}/s",
            "acceleration": f"{length}/s^2",
            "time": "s",
            "1/time": "1/s",
            "1/time^2": "1/s^2",
            "angle/acceleration": f"rad/({length}/s^2)",
            "area": f"{length}^2",
            "volume": f"{length}^3",
            "pressure": f"{force}/{length}^2",
            "moment": f"{force}*{length}",
        }[dimension]


#: 20 log10(e): nepers to decibels (eq 62)
DB_PER_NEPER = 20.0 / math.log(10.0)

#: systems outputs are shown in: SI, or the monograph's US customary units (angles in degrees in both)
DISPLAY_SYSTEMS = ("SI", "US")

#: the stored SI units that change with the display system, by dimension
_SI_DIMENSIONS = {"m": "length", "m/s": "velocity", "m/s^2": "acceleration", "Pa": "pressure", "N": "force",
                  "N*m": "moment", "kg": "mass", "kg*m^2": "inertia"}


def display_unit(unit, system="SI"):
    """How a quantity stored in SI ``unit`` is shown in display ``system``: ``(label, factor)``,
    the shown value being the stored one times ``factor``.

    Angles are shown in degrees (``rad`` and the q-alpha ``Pa*rad``); in SI pressures in kPa, so
    q-alpha is kPa*deg; in US customary units lengths in ft, speeds in ft/s, pressures in psf
    (lbf/ft^2), moments in lbf*ft. Any other unit (s, rad/s, dB, deg, a ratio) is shown as stored.
    """
    if system not in DISPLAY_SYSTEMS:
        raise ValueError(f"unknown display units {system!r}; expected one of {', '.join(DISPLAY_SYSTEMS)}")
    deg = math.degrees(1.0)
    if unit == "rad":
        return "deg", deg
    if unit == "Pa*rad":
        label, factor = display_unit("Pa", system)
        return f"{label}*deg", factor * deg
    if unit == "Pa" and system == "SI":
        return "kPa", 1e-3
    if system == "US" and unit in _SI_DIMENSIONS:
        us = UnitSystem("US")
        dim = _SI_DIMENSIONS[unit]
        return {"pressure": "psf"}.get(dim, us.symbol(dim)), 1.0 / us.factor(dim)
    return ("-" if unit in ("", "1") else unit), 1.0

"""The ``[campaign]`` table of a scenario: what a Monte Carlo campaign draws and runs.

Section 4.3.3.1.3 of the monograph: every sample is a dispersed vehicle (the
``[tolerances]``), a measured wind profile from a window of the store and a
discrete gust; its stability is analysed at the listed flight conditions and
it is flown up through its wind. Command-line flags override the numbers
given here.
"""
import math
from dataclasses import dataclass
from pathlib import Path

from dispersion.scenario.schema import CAMPAIGN, CAMPAIGN_WINDS, DRAW, GUST, REQUIRED


@dataclass(frozen=True)
class Draw:
    """A drawn scalar in SI: ``fixed`` (``nominal``), or a distribution of the tolerance kinds."""

    distribution: str
    nominal: float
    half_width: float = 0.0
    truncate_at: float = 3.0
    values: tuple = None
    weights: tuple = None


@dataclass(frozen=True)
class WindWindow:
    """Which profiles of which store the samples fly through, and how they are drawn."""

    store: object                 # Path, or None: the command line must give one
    stations: tuple = None
    months: tuple = None
    draw: str = "replacement"
    per_profile: int = 1
    common_vehicles: bool = False


@dataclass(frozen=True)
class Campaign:
    samples: int = 1000
    seed: int = 0
    design: str = "mc"
    chunk_size: object = None
    conditions: tuple = ()
    flythrough: bool = False
    timeout_s: float = 600.0
    retries: int = 2
    winds: object = None          # WindWindow
    gust: object = None           # dict: amplitude, half_wavelength, altitude -> Draw; plane, sign -> str
    zone_tolerance: float = None  # complex gain margin settled to this (bounds.settled_grid); None: its verdict


def parse_campaign(p, raw, path, conditions, units, has_ascent):
    """Validate ``[campaign]`` (``raw`` may be empty: every default) into a :class:`Campaign`."""
    raw = p.table({"campaign": raw}, "campaign", "campaign")
    p.only(raw, "campaign", set(CAMPAIGN))
    integer = lambda key, low: _integer(p, raw.get(key, CAMPAIGN[key].default), f"campaign.{key}", low,
                                        LIMITS.get(key))
    design = p.flag(raw.get("design", "mc"), "campaign.design", CAMPAIGN["design"].check)
    chunk = raw.get("chunk_size")
    names = raw.get("conditions", list(conditions))
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        p.fail("campaign.conditions", "must be a list of condition names")
    for n in names:
        if n not in conditions:
            p.fail("campaign.conditions", f"no condition named {n!r}; the file has {', '.join(conditions)}")
    fly = raw.get("flythrough", has_ascent)
    p.flag(fly, "campaign.flythrough", "bool")
    if fly and not has_ascent:
        p.fail("campaign.flythrough", "a fly-through needs an [ascent] table")
    if not names and not fly:
        p.fail("campaign.conditions", "the campaign runs nothing: list a condition or fly the ascent")
    winds = _winds(p, p.table(raw, "winds", "campaign.winds"), path) if fly else None
    gust = _gust(p, p.table(raw, "gust", "campaign.gust"), units) if "gust" in raw else None
    if gust and not fly:
        p.fail("campaign.gust", "a gust needs the fly-through")
    return Campaign(integer("samples", 1), integer("seed", 0), design,
                    None if chunk is None else _integer(p, chunk, "campaign.chunk_size", 1, LIMITS["chunk_size"]),
                    tuple(names), fly,
                    p.number(raw.get("timeout_s", 600.0), "campaign.timeout_s", "positive"), integer("retries", 0),
                    winds, gust, None if raw.get("zone_tolerance") is None
                    else p.number(raw["zone_tolerance"], "campaign.zone_tolerance", "positive"))


#: the largest sizes a campaign may ask for, refused beyond at validate: past them the memory or
#: the time of one machine, not the statistics, would end the run (a year-round study is 1.2 M
#: samples). ``samples`` bounds N, an exhaustive draw's profiles x per_profile included
LIMITS = {"samples": 100_000_000, "chunk_size": 1_000_000, "per_profile": 100_000, "workers": 256,
          "profiles_per_month": 100_000}


def _integer(p, value, where, low, high=None):
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        p.fail(where, f"must be an integer >= {low}, got {value!r}")
    if high is not None and value > high:
        p.fail(where, f"must be at most {high:,}, got {value:,}")
    return value


def _winds(p, raw, path):
    p.only(raw, "campaign.winds", set(CAMPAIGN_WINDS))
    store = raw.get("store")
    if store is not None:
        store = (Path(path).parent / p.string(raw, "campaign.winds.store", store)).resolve()
    stations = raw.get("stations")
    if stations is not None and (not isinstance(stations, list) or not stations
                                 or not all(isinstance(s, str) and s for s in stations)):
        p.fail("campaign.winds.stations", "must be a non-empty list of station names")
    months = raw.get("months")
    if months is not None and (not isinstance(months, list) or not months or not all(
            isinstance(m, int) and not isinstance(m, bool) and 1 <= m <= 12 for m in months)):
        p.fail("campaign.winds.months", "must be a non-empty list of months 1-12")
    draw = p.flag(raw.get("draw", "replacement"), "campaign.winds.draw", CAMPAIGN_WINDS["draw"].check)
    per = _integer(p, raw.get("per_profile", 1), "campaign.winds.per_profile", 1, LIMITS["per_profile"])
    if "per_profile" in raw and draw != "exhaustive":
        p.fail("campaign.winds.per_profile", "only an exhaustive draw flies several vehicles through every profile")
    common = p.flag(raw.get("common_vehicles", False), "campaign.winds.common_vehicles", "bool")
    if common and draw != "exhaustive":
        p.fail("campaign.winds.common_vehicles", "only an exhaustive draw flies the same vehicles through every profile")
    return WindWindow(store, None if stations is None else tuple(stations),
                      None if months is None else tuple(sorted(set(months))), draw, per, common)


def _gust(p, raw, units):
    p.only(raw, "campaign.gust", set(GUST))
    out = {}
    for key, spec in GUST.items():
        where = f"campaign.gust.{key}"
        value = raw.get(key, spec.default)
        if value is REQUIRED:
            p.fail(where, f"missing required key ({spec.doc})")
        if spec.check == "distribution":
            out[key] = _draw(p, value, where, units.factor(spec.dim))
        else:
            out[key] = p.flag(value, where, spec.check)
    for key in ("amplitude", "half_wavelength"):
        low = _lowest(out[key])
        if low < 0 or (key == "half_wavelength" and low == 0):
            p.fail(f"campaign.gust.{key}", "must stay positive over its whole distribution "
                                           "(use uniform, lognormal or a narrower truncated normal)")
    return out


def _lowest(d):
    """Smallest value a draw can take (a normal has none; a log-normal comes as close to 0 as it likes)."""
    return {"fixed": d.nominal, "uniform": d.nominal - d.half_width, "normal": -float("inf"),
            "truncated_normal": d.nominal - d.half_width * d.truncate_at / 3, "lognormal": math.nextafter(0.0, 1.0),
            }.get(d.distribution, min(d.values or (d.nominal,)))


def _draw(p, value, where, factor):
    if not isinstance(value, dict):
        return Draw("fixed", p.number(value, where, "finite") * factor)
    p.only(value, where, set(DRAW))
    kind = p.flag(value.get("distribution"), f"{where}.distribution", DRAW["distribution"].check)
    if kind == "uniform":
        lo_hi = [p.number(v, f"{where}.range", "finite") * factor for v in _list(p, value.get("range"), f"{where}.range")]
        if len(lo_hi) != 2 or lo_hi[0] >= lo_hi[1]:
            p.fail(f"{where}.range", "must be [low, high] with low < high")
        return Draw(kind, 0.5 * (lo_hi[0] + lo_hi[1]), 0.5 * (lo_hi[1] - lo_hi[0]))
    if kind == "choice":
        values = tuple(p.number(v, f"{where}.values", "finite") * factor
                       for v in _list(p, value.get("values"), f"{where}.values"))
        weights = value.get("weights")
        weights = (tuple(1 / len(values) for _ in values) if weights is None else
                   tuple(p.number(w, f"{where}.weights", "nonnegative") for w in _list(p, weights, f"{where}.weights")))
        if len(weights) != len(values) or abs(sum(weights) - 1) > 1e-9:
            p.fail(f"{where}.weights", "must be as many non-negative numbers as values, summing to 1")
        return Draw(kind, values[0], 0.0, values=values, weights=weights)
    if "nominal" not in value or "tolerance" not in value:
        p.fail(where, f"{kind} needs nominal and tolerance")
    nominal = p.number(value["nominal"], f"{where}.nominal", "positive" if kind == "lognormal" else "finite")
    tol = p.number(value["tolerance"], f"{where}.tolerance", "positive")
    return Draw(kind, nominal * factor, tol * factor, p.number(value.get("truncate_at", 3.0), f"{where}.truncate_at", "positive"))


def _list(p, value, where):
    if not isinstance(value, list) or not value:
        p.fail(where, "must be a non-empty list")
    return value

"""What changed between two campaigns: criteria, margins and availability (nightly regressions).

Each row puts a figure of campaign A beside campaign B. A probability's change is
*significant* when the two 95 % intervals do not overlap (a conservative test: two
independent samples whose intervals overlap can still differ); a margin's change is
significant when it moves by more than three standard errors of the difference of means.

Sweep points are matched by what they are (the ``point`` label, ``path=value``), not by
their index: a campaign whose sweep gained or lost a point between two nights still
compares like with like, and a point in one campaign only has NaN on the other side.
"""
import numpy as np
import pandas as pd

#: stability outputs compared by their lower one-sided 3-sigma point and mean
MARGINS = ("gain_margin_low_db", "gain_margin_high_db", "phase_margin_deg", "complex_gain_margin")


def compare_tables(a, b):
    """Rows comparing the tables ``a`` and ``b`` (dicts of DataFrames by name, as
    :func:`~dispersion.aggregate.tables.campaign_tables` returns).

    Returns
    -------
    pandas.DataFrame
        ``section`` (criterion, margin, availability), ``item``, ``point`` (the sweep point,
        ``""`` without sweeps), ``a``, ``b``, ``change`` (b - a) and ``significant``.
    """
    rows = _criteria(a["summary"], b["summary"]) + _margins(a["summary"], b["summary"])
    if "availability" in a and "availability" in b:
        rows += _availability(a["availability"], b["availability"])
    return pd.DataFrame(rows, columns=["section", "item", "point", "a", "b", "change", "significant"])


def _joined(a, b, keys):
    """Rows of ``a`` and ``b`` side by side on ``keys`` (suffixes _a, _b), as dicts."""
    return a.merge(b, on=keys, how="outer", suffixes=("_a", "_b"), sort=True).to_dict(orient="records")


def _apart(r, name):
    """The 95 % intervals of ``name`` in the two campaigns do not overlap."""
    lo_a, hi_a, lo_b, hi_b = (r[f"{name}_{e}_{s}"] for s in "ab" for e in ("low", "high"))
    return bool(np.isfinite([lo_a, hi_a, lo_b, hi_b]).all() and (hi_a < lo_b or hi_b < lo_a))


def _row(section, item, r, name, significant):
    return {"section": section, "item": item, "point": r["point"], "a": r[f"{name}_a"], "b": r[f"{name}_b"],
            "change": r[f"{name}_b"] - r[f"{name}_a"], "significant": significant}


def _criteria(sa, sb):
    return [_row("criterion", f"P({r['output']} fails)", r, "p_fail", _apart(r, "p_fail"))
            for r in _joined(sa[sa.failures >= 0], sb[sb.failures >= 0], ["point", "output"])]


def _margins(sa, sb):
    pick = lambda s: s[s.output.str.rsplit(".", n=1).str[-1].isin(MARGINS)]
    rows = []
    for r in _joined(pick(sa), pick(sb), ["point", "output"]):
        se = np.sqrt(r["std_a"] ** 2 / r["n_a"] + r["std_b"] ** 2 / r["n_b"]) if r["n_a"] and r["n_b"] else np.nan
        moved = r["mean_b"] - r["mean_a"]
        rows.append(_row("margin", f"{r['output']} mean", r, "mean", bool(np.isfinite(se) and abs(moved) > 3 * se)))
        rows.append(_row("margin", f"{r['output']} p0.135", r, "p0.135", False))
    return rows


def _availability(aa, ab):
    return [_row("availability", f"{r['station']} " + (f"month {r['month']}" if r["month"] else "all months"),
                 r, "availability", _apart(r, "availability"))
            for r in _joined(aa, ab, ["point", "station", "month"])]

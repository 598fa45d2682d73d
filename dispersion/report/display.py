"""The result tables in display units: SI or the monograph's US customary units, chosen once.

Samples and tables are stored in SI (radians, Pa*rad); what a person reads is shown in one
display system (:func:`dispersion.units.display_unit`), the same for ``show``, ``compare``, the
report and ``fly``: by default the scenario file's own (``--units`` or ``$DISPERSION_UNITS``
choose another).
"""
import numpy as np

from dispersion.units import display_unit

#: per table, the columns that hold a value in the unit of the row's output
SCALED = {
    "summary": ("nominal", "mean", "std", "min", "p0.135", "p2.275", "p50", "p97.725", "p99.865", "max", "limit"),
    "rss": ("nominal", "rss_mean", "rss_std", "worst_low", "worst_high", "mc_mean", "mc_std", "mc_min", "mc_max"),
}


def display_system(choice, scenario_units):
    """The display system: ``choice`` (``--units``, ``$DISPERSION_UNITS``) when given, else the
    scenario file's units, else SI."""
    return choice or scenario_units or "SI"


def display_table(name, frame, units, system):
    """Table ``name`` (a DataFrame of :data:`~dispersion.aggregate.tables.TABLES`) in ``system``.

    ``units`` maps each output to its stored SI unit (the summary's ``unit`` column); the rows of
    ``compare`` carry their own. The
    summary and rss rows are scaled by their output's factor and get a ``unit`` column of the
    shown unit; an ellipse's centre by its x and y output's factors, its axes when both share
    one (a pair of planes, a root cloud); the other tables hold ratios and counts only.
    """
    frame = frame.copy()
    if name == "compare":                                   # each row in its own unit (compare_campaigns)
        shown = [display_unit(u, system) for u in frame.unit]
        factor = np.array([f for _, f in shown])
        for c in ("a", "b", "change"):
            frame[c] = frame[c].to_numpy(float) * factor
        frame["unit"] = [label for label, _ in shown]
    elif name in SCALED:
        shown = [display_unit(units.get(o, ""), system) for o in frame.output]
        factor = np.array([f for _, f in shown])
        for c in SCALED[name]:
            if c in frame:
                frame[c] = frame[c].to_numpy(float) * factor
        frame["unit"] = [label for label, _ in shown]
    elif name == "ellipses" and len(frame):
        fx = np.array([display_unit(units.get(x, ""), system)[1] for x in frame.x])
        fy = np.array([display_unit(units.get(y, ""), system)[1] for y in frame.y])
        frame["centre_x"] = frame.centre_x.to_numpy(float) * fx
        frame["centre_y"] = frame.centre_y.to_numpy(float) * fy
        same = np.where(fx == fy, fx, np.nan)              # anisotropic scaling would change the axes
        for c in ("semi_major", "semi_minor"):
            frame[c] = frame[c].to_numpy(float) * same
        frame["unit"] = [display_unit(units.get(x, ""), system)[0] for x in frame.x]
    return frame

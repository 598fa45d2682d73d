"""compare_tables: two campaigns side by side, sweep points matched by what they are."""
import numpy as np
import pandas as pd

from dispersion.aggregate.compare import compare_tables


def summary(points, p_fail, margin_mean):
    """A summary table with one criterion and one margin per sweep point (the columns compare reads)."""
    rows = []
    for sweep, (point, p, m) in enumerate(zip(points, p_fail, margin_mean)):
        rows.append({"sweep": sweep, "point": point, "output": "loads.max_q_alpha", "failures": 10,
                     "p_fail": p, "p_fail_low": p - 0.01, "p_fail_high": p + 0.01,
                     "mean": np.nan, "std": np.nan, "n": 1000, "p0.135": np.nan})
        rows.append({"sweep": sweep, "point": point, "output": "maxq.gain_margin_low_db", "failures": -1,
                     "p_fail": np.nan, "p_fail_low": np.nan, "p_fail_high": np.nan,
                     "mean": m, "std": 0.5, "n": 1000, "p0.135": m - 1.5})
    return pd.DataFrame(rows)


def test_sweep_points_are_matched_by_their_definition_not_their_index():
    """B dropped A's first point and added one: B's sweep 0 is A's sweep 1 and is compared with it."""
    a = {"summary": summary(["K_A=1", "K_A=2"], [0.10, 0.20], [6.0, 5.0])}
    b = {"summary": summary(["K_A=2", "K_A=3"], [0.25, 0.40], [5.0, 4.0])}
    rows = compare_tables(a, b)
    crit = rows[rows.section == "criterion"].set_index("point")
    assert crit.loc["K_A=2", "a"] == 0.20 and crit.loc["K_A=2", "b"] == 0.25
    assert crit.loc["K_A=2", "change"] == 0.25 - 0.20
    assert crit.loc["K_A=2", "significant"]              # [0.19, 0.21] and [0.24, 0.26] do not overlap
    assert np.isnan(crit.loc["K_A=1", "b"]) and np.isnan(crit.loc["K_A=3", "a"])
    mean = rows[rows.item == "maxq.gain_margin_low_db mean"].set_index("point")
    assert mean.loc["K_A=2", "change"] == 0.0 and not mean.loc["K_A=2", "significant"]


def test_a_campaign_compared_with_itself_changes_nothing():
    a = {"summary": summary([""], [0.1], [6.0])}
    rows = compare_tables(a, a)
    assert len(rows) == 3 and (rows.change == 0).all() and not rows.significant.any()

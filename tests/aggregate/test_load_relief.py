"""Availability with and without accelerometer load relief (eqs 109-111), from one campaign.

The campaign sweeps the load-relief gain K_y over 0 (none) and a small positive value, so both
sweep points fly the same vehicles through the same profiles (common random numbers).
"""
import pytest
from atlas_variants import atlas_text  # tests/aggregate, on the path pytest gives this file

from dispersion.aggregate import availability, summary
from dispersion.campaign import run_campaign

RELIEF = '''[condition.autopilot.load_relief]
kind = "accelerometer"
K_y = 0.0
l_a = 60.0
'''
SWEEP = '''[tolerances."autopilot.load_relief.K_y"]
distribution = "sweep"
values = [0.0, 0.0015]
[campaign]'''


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("relief")
    # the accelerometer's relief in place of the scenario's own angle-of-attack relief and its schedule
    text = atlas_text(relief=RELIEF).replace("[campaign]", SWEEP)
    scenario = tmp / "atlas_load_relief.toml"
    scenario.write_text(text.replace("samples = 1024", "samples = 128"))
    res = run_campaign(scenario, results=tmp / "results", workers=1, progress=False)
    assert res.status == "complete" and res.samples == 256
    return res.results_path


def test_availability_with_and_without_load_relief(campaign):
    """Feeding lateral acceleration back turns the vehicle into the wind and so lowers the
    angle of attack it flies at (eq 110): q-alpha falls at every percentile that matters, and
    the availability limited by q-alpha rises. The scenario's own angle-of-attack relief is
    taken out, so that the sweep's first point has none. Measured on these 128 draws (98
    profiles): 66.3 % of the profiles available without, 86.7 % with; q-alpha failures 40
    against 17."""
    a = availability(campaign)
    whole = a[a.station == "*"].set_index("sweep")
    # points are labelled in SI: 0.0015 rad/(ft/s^2) is 0.0015 / 0.3048 rad/(m/s^2)
    assert list(whole.point) == ["autopilot.load_relief.K_y=0", f"autopilot.load_relief.K_y={0.0015 / 0.3048:.6g}"]
    assert whole.profiles[0] == whole.profiles[1] and whole.samples[0] == whole.samples[1] == 128
    assert whole.availability[1] > whole.availability[0]
    assert whole.limiting_failures[1] < whole.limiting_failures[0]
    s = summary(campaign).set_index(["output", "sweep"])
    qa = s.loc["loads.max_q_alpha"]
    assert qa.loc[1, "mean"] < qa.loc[0, "mean"] and qa.loc[1, "p50"] < qa.loc[0, "p50"]
    assert s.loc[("maxq.stable", 1), "mean"] == 1.0            # the relieved vehicle stays stable

"""``dispersion go-nogo``: the day-of-launch assessment of one real sounding, end to end."""
import json
import subprocess
import sys
from pathlib import Path

import pyarrow.dataset as ds
import pytest
from scipy import stats

ROOT = Path(__file__).resolve().parents[2]
ATLAS = str(ROOT / "scenarios" / "atlas_centaur_ascent.toml")
SOUNDING = ROOT.parent / "shared" / "wind_data" / "uwyo_text" / "94610.2010032200.txt"
needs_data = pytest.mark.skipif(not SOUNDING.is_file(), reason="../shared/wind_data not present")


def go_nogo(*args):
    return subprocess.run([sys.executable, "-m", "dispersion", "go-nogo", ATLAS, *args], capture_output=True,
                          text=True)


@needs_data
def test_assessment_of_a_perth_sounding(tmp_path):
    """The decision, each criterion's probability and interval, and the limiting criterion all
    follow from the campaign's own samples; a rerun reuses them bit for bit."""
    r = go_nogo("--profile", str(SOUNDING), "--samples", "300", "--workers", "1", "--results", str(tmp_path),
                "--json", "--quiet")
    assert r.returncode in (0, 1), r.stderr
    a = json.loads(r.stdout)
    samples = ds.dataset(str(Path(a["results_path"]) / "samples")).to_table().to_pandas()
    assert a["samples"] == len(samples) == 300 and samples.profile_id.nunique() == 1
    assert a["profile"]["station"] == "94610" and a["profile"]["time_utc"].startswith("2010-03-22")
    met = int(samples.passed.sum())
    assert a["joint"]["met"] == met and (a["decision"] == "GO") == (met / 300 >= 0.9973)
    assert r.returncode == (0 if a["decision"] == "GO" else 1)
    ci = stats.binomtest(met, 300).proportion_ci(0.95, method="wilson")
    assert (a["joint"]["low"], a["joint"]["high"]) == pytest.approx((ci.low, ci.high), abs=1e-12)
    # 300 samples cannot demonstrate 0.9973 at 95 % even with no failure (that takes 1,108)
    exact = stats.binomtest(met, 300, alternative="greater").proportion_ci(0.95, method="exact").low
    assert a["joint"]["lower_bound_95"] == pytest.approx(exact, rel=1e-9) and not a["joint"]["demonstrated"]
    crit = {c["criterion"]: c for c in a["criteria"]}
    assert {"loads.q_alpha", "loads.bending_moment", "loads.engine_deflection", "maxq.passed"} <= set(crit)
    assert crit["loads.q_alpha"]["met"] == int(samples["loads.passed.q_alpha"].sum())
    flags = samples[[c for c in samples.columns if c.startswith("loads.passed.") or (c.endswith(".passed") and not c.startswith("loads."))]]
    worst = flags.mean().sort_values(kind="stable")
    assert a["limiting"]["probability"] == worst.iloc[0]              # from the samples' own flags
    # q-alpha peaks near maximum dynamic pressure: the ascent table has it at 11.8 km, q above 70 % of
    # it from 6.2 to 22.9 km; a peak read off at liftoff (or none) fails the band 3-20 km
    assert 3000 < crit["loads.q_alpha"]["altitude_m"] < 20000
    again = json.loads(go_nogo("--profile", str(SOUNDING), "--samples", "300", "--workers", "1", "--results",
                               str(tmp_path), "--json", "--quiet").stdout)
    assert again["joint"] == a["joint"] and again["criteria"] == a["criteria"]


def test_bad_profile_is_one_line_and_status_2(tmp_path):
    bad = tmp_path / "sounding.txt"
    bad.write_text("this is not a sounding\n")
    r = go_nogo("--profile", str(bad), "--results", str(tmp_path / "r"))
    assert r.returncode == 2 and str(bad) in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = go_nogo("--profile", str(tmp_path / "missing.txt"), "--results", str(tmp_path / "r"))
    assert r.returncode == 2 and "no such profile file" in r.stderr

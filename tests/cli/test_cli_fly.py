"""``dispersion fly``: JSON keys and units, a plot, exit status 2 with one line on bad input."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


DATA = Path(__file__).resolve().parents[3] / "shared" / "wind_data"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="../shared/wind_data not present")
ATLAS = str(SCENARIOS / "atlas_centaur_ascent.toml")
EMBEDDED = str(SCENARIOS.parent / "wind_profiles" / "embedded")


def fly(*args):
    return subprocess.run([sys.executable, "-m", "dispersion", "fly", *args], capture_output=True, text=True)


def first_embedded_id():
    from dispersion.winds.store import WindStore
    return WindStore(EMBEDDED).profiles().sort_values("profile_id").profile_id.iloc[0]


def test_fly_json_from_store_id_with_plot(tmp_path):
    png = tmp_path / "fly.png"
    r = fly(ATLAS, "--profile", first_embedded_id(), "--store", EMBEDDED, "--json", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    for key in ("max_q_alpha", "max_q_alpha_altitude", "max_alpha", "max_engine_deflection",
                "max_bending_moment_ratio", "passed"):
        assert key in doc
        assert key == "passed" or key in doc["units"]
    assert doc["units"]["max_q_alpha"] == "lbf/ft^2-deg" and doc["units"]["max_q_alpha_altitude"] == "ft"
    assert doc["units"]["max_alpha"] == "deg" and doc["units"]["max_bending_moment_ratio"] == "-"
    assert isinstance(doc["passed"], bool)
    assert doc["passed"] == all(doc["criteria"].values())
    assert set(doc["bending_moment_ratio"]) == {"centaur_forward_adapter", "interstage", "booster_lox_tank"}
    assert doc["max_bending_moment_ratio"] == max(doc["bending_moment_ratio"].values())
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


@needs_data
def test_fly_a_sounding_file_prints_a_table():
    r = fly(ATLAS, "--profile", str(DATA / "uwyo_text" / "94866.2010030600.txt"))
    assert r.returncode == 0, r.stderr
    assert "max q-alpha" in r.stdout and "interstage" in r.stdout


@needs_data
@pytest.mark.parametrize("args, message", [
    (["--profile", "no-such-id", "--store", EMBEDDED], "neither a file nor an accepted profile id"),
    (["--profile", "{data}/uwyo_text/94975.2013070200.txt"], "fails quality control: top 16.0 km below 18.0 km"),
    (["--profile", "{data}/igra2/AUM00011035-data.txt.gz"], "choose one with --index"),
    (["--profile", "{data}/PROVENANCE.md"], "unknown wind-profile format"),
])
def test_fly_bad_profile_exits_2_with_one_line(args, message):
    r = fly(ATLAS, *[a.format(data=DATA) for a in args])
    assert r.returncode == 2
    assert message in r.stderr and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


@pytest.mark.parametrize("plot", ["/proc/no/such.png", "{tmp}"])
def test_fly_unwritable_plot_exits_2_before_flying(tmp_path, plot):
    r = fly(ATLAS, "--profile", first_embedded_id(), "--store", EMBEDDED, "--plot", plot.format(tmp=tmp_path))
    assert r.returncode == 2 and "cannot write" in r.stderr and r.stderr.count("\n") == 1


def test_fly_scenario_without_ascent_exits_2():
    r = fly(str(SCENARIOS / "seed_rigid_maxq.toml"), "--profile", "x", "--store", EMBEDDED)
    assert r.returncode == 2 and "no [ascent] table" in r.stderr

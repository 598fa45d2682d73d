"""``dispersion analyze``: the ultimate-state response (eqs 11-16), the root locus with its departure
angles (eq 41) and the D-decomposition (eqs 117-122), in the JSON document and the table.

The numbers themselves are tested against closed forms in tests/stability/test_ultimate_state.py
and test_locus_report.py; here: that the document carries them in the file's units (the page's
own numbers where it prints them: eq 16, eq 124 per rad/(ft/s^2), V in ft/s), as strict JSON.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from dispersion.cli.main import main

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def strict(text):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def analyze_json(capsys, file, condition=None):
    args = ["analyze", str(SCENARIOS / file), "--json"] + (["--condition", condition] if condition else [])
    assert main(args) == 0
    return {c["name"]: c for c in strict(capsys.readouterr().out)["conditions"]}


def test_json_ultimate_state_locus_and_d_decomposition(capsys):
    doc = analyze_json(capsys, "seed_rigid_maxq.toml")
    u = doc["maxq"]["ultimate_state"]
    assert u["reason"] is None and set(u["command"]) == {"psi", "alpha", "xi"}
    assert u["command"]["psi"]["A1"] == pytest.approx(1.0, rel=1e-12)
    assert u["command"]["psi"]["A2"] == pytest.approx(-(0.310 - 3.407 / (1.75 * 3.901 * 0.185)), rel=1e-9)   # eq 16
    assert u["wind"]["psi"]["A1"] == 0.0 and u["units"]["psi"] == {"A1": "rad per rad", "A2": "rad s per rad"}
    drift = doc["maxq_drift"]["ultimate_state"]
    assert drift["wind"]["drift_rate"]["A1"] == pytest.approx(1709.0, rel=1e-9)    # v = V alpha_w, in ft/s
    assert drift["units"]["drift_rate"] == {"A1": "ft/s per rad", "A2": "ft per rad"}
    r = doc["maxq"]["root_locus"]
    assert r["parameter"] == "autopilot.K_A" and len(r["values"]) == len(r["roots"]) == len(r["modes"])
    assert all(len(row) == 4 for row in r["roots"])
    (cross,) = [x for x in r["crossings"] if x["value"] > 0]
    assert cross["factor_db"] == pytest.approx(-doc["maxq"]["margins"]["gain_margin_low_db"], abs=1e-6)
    assert r["stable_range"][0] == pytest.approx(cross["value"]) and r["stable_range"][1] is None
    assert r["departure_angles"] == []                     # the rigid vehicle has no lightly damped pole
    d = doc["maxq_accelerometer"]["d_decomposition"]
    assert d["parameters"] == ["autopilot.K_psi", "autopilot.load_relief.K_y"] and d["units"][1] == "rad/(ft/s^2)"
    lines = [ln for ln in d["lines"] if ln["omega"] > 0]
    # eq 124 (test_monograph_maxq.py): K_psi = 0.4444 - 99.92 K_y and 7.718 + 1797.8 K_y, K_y per rad/(ft/s^2)
    np.testing.assert_allclose([ln["intercept"] for ln in lines], [0.4444, 7.718], rtol=1e-3)
    np.testing.assert_allclose([ln["slope"] for ln in lines], [-99.92, 1797.8], rtol=2e-3)
    assert d["stable_range"]["autopilot.K_psi"] == pytest.approx([0.4444, 7.718], rel=1e-3)
    assert d["k1"] == [] and d["omega"] == []             # eq 120: N1, N2 proportional, lines only
    d = doc["maxq"]["d_decomposition"]
    assert d["parameters"] == ["autopilot.K_psi", "autopilot.K_R"] and len(d["k1"]) == len(d["omega"]) == 400


def test_json_departure_angles_of_the_bending_modes(capsys):
    c = analyze_json(capsys, "seed_bending_liftoff.toml")["liftoff"]
    deps = {d["mode"]: d for d in c["root_locus"]["departure_angles"]}
    assert set(deps) == {"bending:first", "bending:second"}
    assert all(d["damping"] < c["root_locus"]["lightly_damped"] for d in deps.values())
    assert deps["bending:first"]["angle_deg"] == pytest.approx(-161.77, abs=0.01)
    assert c["ultimate_state"]["reason"] == "closed loop unstable: no final value (eq 11)"
    assert c["root_locus"]["stable_range"] is None and c["d_decomposition"]["stable_range"]["autopilot.K_R"] is None


def test_table_lines(capsys):
    assert main(["analyze", str(SCENARIOS / "seed_rigid_maxq.toml"), "--condition", "maxq_drift"]) == 0
    out = capsys.readouterr().out
    assert "ultimate state (eqs 11-16) per rad of input" in out and "drift_rate [ft/s]" in out
    assert "root locus in K_A (nominal 1.75): stable for K_A 1.081 to inf" in out
    assert "D-decomposition in (K_psi, K_R) (eqs 117-122): stable for K_psi 0.5101 to 5.005" in out
    assert max(len(line) for line in out.splitlines()) <= 100
    assert main(["analyze", str(SCENARIOS / "seed_bending_liftoff.toml")]) == 0
    out = capsys.readouterr().out
    assert "departure angles (eq 41) from the open-loop poles with damping < 0.1:" in out
    assert "bending:first" in out and "-161.8 deg, into the left half-plane" in out
    assert "ultimate state (eqs 11-16): closed loop unstable: no final value (eq 11)" in out
    assert max(len(line) for line in out.splitlines()) <= 100

"""Bad scenarios are refused before any computation, naming file, key path and problem."""
import textwrap

import pytest

from dispersion.errors import ScenarioError
from dispersion.scenario import read_scenario

GOOD = """
[scenario]
name = "t"
units = "US"
[[condition]]
name = "c"
[condition.rigid_body]
mu_alpha = 3.407
mu_c = 3.901
infinite_velocity = true
M = 5720.0
I = 3.164e6
T_c = 362000.0
l_c = 34.1
l_alpha = 36.3
[condition.actuator]
model = "first_order"
tau_c = 0.054
[condition.autopilot]
K_A = 1.75
K_R = 0.31
[[condition.slosh]]
name = "lox"
M = 100.0
omega = 5.0
zeta = 0.01
L = 2.0
l = 10.0
[tolerances."autopilot.K_A"]
distribution = "normal"
tolerance_percent = 15
"""


def write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_good_scenario_loads(tmp_path):
    sc = read_scenario(write(tmp_path, GOOD))
    c = sc.condition("c")
    assert c.structure.slosh == ("lox",)
    # US -> SI: a slug is 14.593903 kg
    assert c.params["rigid_body.M"] == pytest.approx(5720.0 * 14.593902937)


@pytest.mark.parametrize("old, new, key, message", [
    ("K_A = 1.75", "K_A = 1.75 =", "", "TOML syntax error"),
    ("K_R = 0.31", "", "condition.c.autopilot.K_R", "missing required key"),
    ("K_R = 0.31", "K_R = 0.31\nK_Q = 1.0", "condition.c.autopilot.K_Q", "unknown key"),
    ("tau_c = 0.054", 'tau_c = "fast"', "condition.c.actuator.tau_c", "must be a number"),
    ("tau_c = 0.054", "tau_c = nan", "condition.c.actuator.tau_c", "must be finite"),
    ("M = 5720.0", "M = -5720.0", "condition.c.rigid_body.M", "must be > 0"),
    ("I = 3.164e6", "I = 0.0", "condition.c.rigid_body.I", "must be > 0"),
    ("zeta = 0.01", "zeta = -0.01", "condition.c.slosh.lox.zeta", "must be >= 0"),
    ('distribution = "normal"', 'distribution = "gaussian"', "tolerances.autopilot.K_A.distribution", "must be one of"),
    ('model = "first_order"', 'model = "second_order"', "condition.c.actuator.model", "must be one of"),
    ('[tolerances."autopilot.K_A"]', '[tolerances."autopilot.K_X"]', "tolerances.autopilot.K_X", "no condition has parameter"),
    ('units = "US"', 'units = "furlongs"', "scenario.units", "must be one of"),
])
def test_bad_scenario_names_key_and_problem(tmp_path, old, new, key, message):
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ScenarioError, match=message) as info:
        read_scenario(path)
    assert info.value.key == key
    assert str(path) in str(info.value)


def test_syntax_error_gives_line(tmp_path):
    path = write(tmp_path, GOOD.replace("K_A = 1.75", "K_A = = 1.75"))
    with pytest.raises(ScenarioError, match=r"line \d+"):
        read_scenario(path)


def test_not_text_and_missing_file(tmp_path):
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(ScenarioError, match="not a UTF-8"):
        read_scenario(binary)
    with pytest.raises(ScenarioError, match="cannot read file"):
        read_scenario(tmp_path / "absent.toml")


def test_eq99_needs_larger_product_tolerance(tmp_path):
    text = GOOD + """
[tolerances."autopilot.K_R"]
distribution = "normal"
end_to_end_with = "autopilot.K_A"
end_to_end_tolerance_percent = 10
"""
    with pytest.raises(ScenarioError, match="eq 99 needs"):
        read_scenario(write(tmp_path, text))


def test_tail_wags_dog_needs_engine_inertia(tmp_path):
    text = GOOD.replace('model = "first_order"\ntau_c = 0.054',
                        'model = "servo3"\nK_c = 23.6\nK_0 = 67.5\nomega_c = 70.0\nzeta_c = 0.48\nM_R = 30.8\nl_R = 2.52')
    with pytest.raises(ScenarioError, match="I_R"):
        read_scenario(write(tmp_path, text))


def test_every_shipped_scenario_loads():
    from pathlib import Path
    for path in sorted((Path(__file__).parents[2] / "scenarios").glob("*.toml")):
        assert read_scenario(path).conditions


@pytest.mark.parametrize("edit, key, message", [
    ({"based_on": ["c"]}, "condition.d.based_on", "no earlier condition"),
    ({"autopilot": {"filter": {"num": 5.0, "den": [1.0, 1.0]}}}, "condition.d.autopilot.filter.num", "non-empty list"),
    ({"autopilot": {"filter": {"num": [0.0], "den": [1.0, 1.0]}}}, "condition.d.autopilot.filter.num", "open the loop"),
    ({"autopilot": {"filter": {"zeros": 1.0, "poles": [-1.0]}}}, "condition.d.autopilot.filter.zeros", "must be a list"),
    ({"autopilot": {"filter": {"poles": [1.0]}}}, "condition.d.autopilot.filter.poles", "left half-plane"),
])
def test_bad_conditions_are_refused(tmp_path, edit, key, message):
    import tomllib
    doc = tomllib.loads(GOOD)
    cond = {"name": "d", "based_on": "c"}
    cond.update(edit)
    if isinstance(edit.get("based_on"), list):
        cond["based_on"] = edit["based_on"]
    doc["condition"].append(cond)
    from dispersion.scenario import parse_scenario
    with pytest.raises(ScenarioError, match=message) as info:
        parse_scenario(doc, "x.toml")
    assert info.value.key == key


@pytest.mark.parametrize("tolerances, key, message", [
    ({"autopilot.K_A": {"distribution": "normal", "tolerance_percent": 15, "end_to_end_with": "autopilot.K_A"}},
     "tolerances.autopilot.K_A.end_to_end_with", "not another parameter"),
    ({"autopilot.K_A": {"distribution": "normal", "tolerance_percent": 15},
      "autopilot.K_R": {"distribution": "choice", "values": [0.3, 0.32], "end_to_end_with": "autopilot.K_A"}},
     "tolerances.autopilot.K_R.end_to_end_with", "must be continuous"),
    ({"actuator.tau_c": {"distribution": "sweep", "range": [0.05]}}, "tolerances.actuator.tau_c.range", "low < high"),
])
def test_bad_tolerances_are_refused(tmp_path, tolerances, key, message):
    import tomllib
    from dispersion.scenario import parse_scenario
    doc = tomllib.loads(GOOD)
    doc["tolerances"] = tolerances
    with pytest.raises(ScenarioError, match=message) as info:
        parse_scenario(doc, "x.toml")
    assert info.value.key == key


@pytest.mark.parametrize("tolerances, message", [
    ({"rigid_body.M": {"distribution": "normal", "tolerance_percent": 10}}, "has no effect"),
    ({"autopilot.K_A": {"distribution": "normal", "tolerance_percent": 120}}, "reaches zero"),
    ({"actuator.tau_c": {"distribution": "uniform", "tolerance": 0.06}}, "reaches zero"),
])
def test_tolerances_without_effect_or_past_zero_are_refused(tolerances, message):
    """V -> infinity without slosh or accelerometer: the mass enters nothing; bands must keep tau_c > 0."""
    import tomllib
    from dispersion.errors import ModelError
    from dispersion.scenario import parse_scenario
    from dispersion.stability.nominal import analyze_scenario
    doc = tomllib.loads(GOOD)
    del doc["condition"][0]["slosh"]
    doc["tolerances"] = tolerances
    with pytest.raises(ModelError, match=message):
        analyze_scenario(parse_scenario(doc, "x.toml"))


@pytest.mark.parametrize("old, new, key, values", [
    # T1's mu_beta = 3.407 with F_beta l_beta / I = 3.4189: 0.35 % apart, loads; 3.2 is 6.4 % off
    ("mu_alpha = 3.407", "mu_alpha = 3.2\nF_alpha = 298000.0", "condition.c.rigid_body.mu_alpha",
     ("3.2 1/s^2", "F_alpha l_alpha / I = 3.4189 1/s^2", "condition.c.rigid_body.F_alpha = 298000 lbf/rad",
      "condition.c.rigid_body.l_alpha = 36.3 ft", "condition.c.rigid_body.I = 3.164e+06 slug*ft^2", "6.4 %")),
    # an inertia in the wrong unit (kg m^2 for slug ft^2)
    ("I = 3.164e6", "I = 4.29e6", "condition.c.rigid_body.mu_c",
     ("3.901 1/s^2", "T_c l_c / I = 2.87744 1/s^2", "condition.c.rigid_body.T_c = 362000 lbf",
      "condition.c.rigid_body.l_c = 34.1 ft", "condition.c.rigid_body.I = 4.29e+06 slug*ft^2", "26 %")),
])
def test_stated_moment_coefficient_must_agree_with_force_arm_and_inertia(tmp_path, old, new, key, values):
    """Eq 4: mu_alpha = F_alpha l_alpha / I and mu_c = T_c l_c / I. A condition giving both a coefficient
    and the three it follows from is refused where they differ by more than 1 %, naming both keys
    and both values (the monograph's own tables differ by up to 0.35 %)."""
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ScenarioError) as info:
        read_scenario(path)
    assert info.value.key == key
    for text in values:
        assert text in str(info.value)


def test_a_stated_coefficient_within_the_tolerance_wins(tmp_path):
    """Table 1 as the shipped max-q scenarios state it (mu_beta 3.407, F_beta l_beta / I = 3.4189) loads,
    and the stated value is the stability analysis' coefficient."""
    from dispersion.vehicle import batch_parameters
    from dispersion.vehicle.parameters import rigid_body_coefficients
    c = read_scenario(write(tmp_path, GOOD.replace("mu_alpha = 3.407", "mu_alpha = 3.407\nF_alpha = 298000.0"))).condition()
    rb = rigid_body_coefficients(batch_parameters(c, 1))
    assert (rb.mu_alpha[0], rb.mu_c[0]) == (3.407, 3.901)


def test_validate_refuses_a_disagreeing_coefficient_with_one_line(tmp_path, capsys):
    """``dispersion validate``: exit status 2, one line naming both keys and both values, no traceback."""
    from dispersion.cli.main import main
    text = GOOD + '[[condition]]\nname = "d"\nbased_on = "c"\n[condition.rigid_body]\nmu_c = 3.6\n'
    assert main(["validate", str(write(tmp_path, text))]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert "condition.d.rigid_body.mu_c: 3.6 1/s^2 disagrees with T_c l_c / I = 3.90145 1/s^2" in err
    assert "condition.d.rigid_body.T_c = 362000 lbf" in err


@pytest.mark.parametrize("value, message", [(0.0, "must be > 0"), ("1e-3", "must be a number"),
                                            (float("inf"), "must be finite")])
def test_bad_zone_tolerance_is_refused(value, message):
    import tomllib
    from dispersion.scenario import parse_scenario
    doc = tomllib.loads(GOOD)
    doc["campaign"] = {"zone_tolerance": value}
    with pytest.raises(ScenarioError, match=message) as info:
        parse_scenario(doc, "x.toml")
    assert info.value.key == "campaign.zone_tolerance"
    assert parse_scenario(dict(doc, campaign={"zone_tolerance": 1e-3}), "x.toml").campaign.zone_tolerance == 1e-3


@pytest.mark.parametrize("criteria, key, message", [
    ({"gain_margin": 6.0}, "criteria.gain_margin", "unknown key"),
    ({"complex_gain_margin": {"zone": "eq81"}}, "criteria.complex_gain_margin.zone", "must be one of eq79, eq80"),
    ({"complex_gain_margin": {"zone": "eq80", "gain_margin_db": 4.0}}, "criteria.complex_gain_margin.zone",
     "fixed in the GH plane"),
    ({"complex_gain_margin": {"min": -1.0}}, "criteria.complex_gain_margin.min", "must be > 0"),
    ({"phase_margin_deg": "30"}, "criteria.phase_margin_deg", "must be a number"),
])
def test_bad_criteria_are_refused(criteria, key, message):
    import tomllib
    from dispersion.scenario import parse_scenario
    doc = tomllib.loads(GOOD)
    doc["criteria"] = criteria
    with pytest.raises(ScenarioError, match=message) as info:
        parse_scenario(doc, "x.toml")
    assert info.value.key == key

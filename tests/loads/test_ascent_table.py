"""The [ascent] table: schedules, step changes and errors that name the key."""
import tomllib

import numpy as np
import pytest

from dispersion.errors import ScenarioError
from dispersion.loads.trajectory import interpolate_rows, nominal_parameters, start_time
from dispersion.scenario.load import parse_scenario

BASE = """
[scenario]
name = "t"
units = "SI"
[[condition]]
name = "c"
[condition.rigid_body]
F_alpha = 1.0e6
l_alpha = 10.0
l_c = 10.0
M = 1.0e5
I = 2.0e7
T_c = 2.0e6
V = 500.0
A_x = 20.0
[condition.actuator]
model = "first_order"
tau_c = 0.05
[condition.autopilot]
K_A = 1.5
K_R = 0.4
[ascent]
condition = "c"
engine_deflection_limit_deg = 5.0
min_velocity = 30.0
reference_area = 10.0
[ascent.table]
t = [0.0, 10.0, 20.0, 20.0, 30.0]
altitude = [0.0, 500.0, 2000.0, 2000.0, 4500.0]
flight_path_angle_deg = 90.0
"rigid_body.V" = [0.0, 100.0, 200.0, 200.0, 300.0]
dynamic_pressure = [0.0, 6000.0, 21000.0, 21000.0, 35000.0]
C_N_alpha = [2.0, 2.0, 3.0, 3.0, 3.0]
"autopilot.K_A" = [1.5, 1.5, 1.5, 0.7, 0.7]
"""


def scenario(text=BASE):
    return parse_scenario(tomllib.loads(text), "t.toml")


def test_schedule_interpolates_and_switches_at_a_repeated_time():
    sc = scenario()
    a, c = sc.ascent, sc.condition()
    p = nominal_parameters(a, c, 15.0)
    assert p["autopilot.K_A"] == 1.5
    assert p["rigid_body.V"] == 150.0
    # F_alpha = q S C_N_alpha, mu_alpha = F_alpha l_alpha / I, mu_c = T_c l_c / I (eq 4's definitions)
    assert p["rigid_body.F_alpha"] == pytest.approx(13500.0 * 10.0 * 2.5)
    assert p["rigid_body.mu_alpha"] == pytest.approx(13500.0 * 10.0 * 2.5 * 10.0 / 2.0e7)
    assert p["rigid_body.mu_c"] == pytest.approx(2.0e6 * 10.0 / 2.0e7)
    assert nominal_parameters(a, c, 20.0 + 1e-9)["autopilot.K_A"] == pytest.approx(0.7)
    assert nominal_parameters(a, c, 20.0 - 1e-9)["autopilot.K_A"] == pytest.approx(1.5, abs=1e-9)
    k = interpolate_rows(a.time, a.columns["autopilot.K_A"], np.array([20.0, 25.0]))
    assert list(k) == [0.7, 0.7]
    assert start_time(a) == pytest.approx(3.0)          # V reaches 30 m/s


@pytest.mark.parametrize("edit, key", [
    (('t = [0.0, 10.0, 20.0, 20.0, 30.0]', 't = [0.0, 20.0, 20.0, 20.0, 30.0]'), "ascent.table.t[3]"),
    (('t = [0.0, 10.0, 20.0, 20.0, 30.0]', 't = [0.0, 10.0, 9.0, 20.0, 30.0]'), "ascent.table.t[2]"),
    (('C_N_alpha = [2.0, 2.0, 3.0, 3.0, 3.0]', 'C_N_alpha = [2.0, 2.0, 3.0]'), "ascent.table.C_N_alpha"),
    (('C_N_alpha =', 'C_N_alfa ='), "ascent.table.C_N_alfa"),
    (('dynamic_pressure = [0.0,', 'dynamic_pressure = [-1.0,'), "ascent.table.dynamic_pressure[0]"),
    (('condition = "c"\nengine', 'condition = "d"\nengine'), "ascent.condition"),
    (('engine_deflection_limit_deg = 5.0\n', ''), "ascent.engine_deflection_limit_deg"),
    (('reference_area = 10.0\n', ''), "ascent.reference_area"),
    (('"autopilot.K_A" = [', '"rigid_body.mu_alpha" = ['), "ascent.table.rigid_body.mu_alpha"),
    (('min_velocity = 30.0\n', ''), "ascent.min_velocity"),
    (('[0.0, 100.0, 200.0, 200.0, 300.0]', '[0.0, 100.0, 0.0, 0.0, 300.0]'), "ascent.table.rigid_body.V[2]"),
    (('min_velocity = 30.0', 'min_velocity = 300.0'), "ascent.min_velocity"),
    (('"autopilot.K_A" = [', '"autopilot.K_I" = [0.0, 0.0, 0.0, 0.2, 0.2]\n"autopilot.K_A" = ['), "ascent.table.autopilot.K_I"),
    # a stated mu_alpha without the condition's F_alpha: the scheduled C_N_alpha could not shape it
    (('F_alpha = 1.0e6\n', 'mu_alpha = 0.5\n'), "ascent.table.C_N_alpha"),
])
def test_bad_ascent_names_the_key(edit, key):
    old, new = edit
    assert old in BASE
    with pytest.raises(ScenarioError) as e:
        scenario(BASE.replace(old, new))
    assert f": {key}:" in str(e.value)


def test_a_stated_coefficient_scales_its_derived_history():
    """The condition states mu_alpha = 0.497 where its F_alpha l_alpha / I is 0.5: every row's
    F_alpha l_alpha / I is scaled by 0.994, so the fly-through frozen at the condition flies the
    stated value, the stability analysis' (moment_coefficients); mu_c, not stated, is T_c l_c / I."""
    sc = scenario(BASE.replace("F_alpha = 1.0e6\n", "F_alpha = 1.0e6\nmu_alpha = 0.497\n"))
    a, c = sc.ascent, sc.condition()
    p = nominal_parameters(a, c, 15.0)
    assert p["rigid_body.mu_alpha"] == pytest.approx(0.497 / 0.5 * 13500.0 * 10.0 * 2.5 * 10.0 / 2.0e7, rel=1e-14)
    assert p["rigid_body.mu_c"] == 2.0e6 * 10.0 / 2.0e7


def test_filter_schedule_must_keep_the_order():
    text = BASE.replace("K_R = 0.4\n", "K_R = 0.4\n[condition.autopilot.filter]\npoles = [-40.0]\ngain = 40.0\n")
    ok = text + "[[ascent.filter]]\nfrom_time = 12.0\npoles = [-60.0]\ngain = 60.0\n"
    assert scenario(ok).ascent.filters[0][0] == 12.0
    bad = text + "[[ascent.filter]]\nfrom_time = 12.0\npoles = [-60.0, -70.0]\ngain = 4200.0\n"
    with pytest.raises(ScenarioError, match="ascent.filter\\[0\\]: a scheduled filter must have"):
        scenario(bad)

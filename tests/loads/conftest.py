"""Constant-coefficient ascents built around the monograph's max-q vehicle (Tables 1-2)."""
import tomllib

import numpy as np
import pytest

from dispersion.loads.flythrough import Winds
from dispersion.scenario.load import parse_scenario

FT = 0.3048

RIGID = """
[scenario]
name = "constant"
units = "US"
[[condition]]
name = "c"
[condition.rigid_body]
infinite_velocity = {infinite}
F_alpha = 298000.0
l_alpha = 36.3
l_c = 34.1
M = 5720.0
I = 3164000.0
T_c = 362000.0
V = 1709.0
A_x = 69.3
{rigid}
[condition.actuator]
{actuator}
[condition.autopilot]
K_A = 1.75
K_R = {K_R}
K_I = {K_I}
{extra}
[ascent]
condition = "c"
engine_deflection_limit_deg = {limit}
{ascent_extra}
[ascent.table]
t = [0.0, {t_end}]
altitude = [0.0, {h_end}]
flight_path_angle_deg = [90.0, 90.0]
"rigid_body.V" = [1709.0, 1709.0]
dynamic_pressure = [800.0, 800.0]
{stations}
"""

FILTER = """[condition.autopilot.filter]
num = [7840.0]
den = [1.0, 54.0, 756.0, 7840.0]
[[condition.slosh]]
name = "one"
model = "spring_mass"
M = 286.4
omega = 4.17
zeta = 0.01
l_s = -43.97
"""


def _constant_scenario(infinite="false", tau_c=0.054, K_R=0.45, K_I=0.185, extra="", limit=20.0,
                      ascent_extra="", t_end=60.0, stations="", actuator=None, rigid=""):
    """A scenario whose ascent holds Table 1's vehicle at q = 800 psf, climbing vertically at V;
    a first-order actuator of lag ``tau_c``, or the ``actuator`` table given (its TOML lines);
    ``rigid``: more lines of the rigid-body table (e.g. Table 1's stated mu_alpha and mu_c)."""
    actuator = actuator or f'model = "first_order"\ntau_c = {tau_c}'
    text = RIGID.format(infinite=infinite, actuator=actuator, K_R=K_R, K_I=K_I, extra=extra, limit=limit,
                        ascent_extra=ascent_extra, t_end=t_end, h_end=1709.0 * t_end, stations=stations,
                        rigid=rigid)
    return parse_scenario(tomllib.loads(text), "constant.toml")


def _step_wind(altitude_m, n=1, along=0.0, cross=0.0, top=200e3, dz=1.0):
    """Winds stepping from 0 to ``along``/``cross`` [m/s] at ``altitude_m``, on a fine grid."""
    z = np.arange(0.0, top, dz)
    up = (z >= altitude_m).astype(float)
    return Winds(z, np.tile(along * up, (n, 1)), np.tile(cross * up, (n, 1)))


@pytest.fixture
def constant_scenario():
    return _constant_scenario


@pytest.fixture
def step_wind():
    return _step_wind


@pytest.fixture
def full_constant():
    """Drift, one spring-mass slosh mode, integrator and the eq 146 filter, held constant."""
    return _constant_scenario(extra=FILTER)


#: Table 1's stated moment coefficients: its forces, arms and inertia give 3.4189 and 3.9015
STATED = "mu_alpha = 3.407\nmu_c = 3.901"


@pytest.fixture
def full_constant_stated():
    """:func:`full_constant` stating Table 1's mu_alpha and mu_c as well (:data:`STATED`)."""
    return _constant_scenario(extra=FILTER, rigid=STATED)

"""Checks that catch a wrong model (issue: Loads, item 4) and the nonlinearities of section 3.2."""
import numpy as np
import pytest

from dispersion.loads.flythrough import Winds, add_gusts, fly_through

DEG = np.pi / 180
RELIEF = "[condition.autopilot.load_relief]\nkind = \"angle_of_attack\"\nK_beta = 0.5\n"


def test_calm_atmosphere_stays_at_rest(full_constant):
    z = np.arange(0.0, 30e3, 50.0)
    r = fly_through(full_constant.ascent, full_constant.condition(), Winds(z, np.zeros((2, z.size)), np.zeros((2, z.size))))
    for name in ("max_q_alpha", "max_alpha", "max_engine_deflection", "bending_moment_ratio", "drift"):
        assert np.all(getattr(r, name) == 0.0), name
    assert r.all_passed.all()


def test_shear_gives_weathercocking_engine_and_attitude(constant_scenario):
    """A cross wind growing with height (alpha_w > 0): the engine trims the aerodynamic moment
    (xi < 0, since mu_c xi = -mu_alpha alpha), the load-relieved vehicle turns its nose into the
    relative wind (psi < 0, section 4.2.4), and the wind blows it downstream (y > 0)."""
    sc = constant_scenario(extra=RELIEF)
    z = np.arange(0.0, 40e3, 50.0)
    cross = np.clip((z - 2000.0) / 8000.0, 0, 1) * 30.0          # 0 -> 30 m/s between 2 and 10 km
    r = fly_through(sc.ascent, sc.condition(), Winds(z, np.zeros((1, z.size)), cross[None, :]), histories=[0])
    h = r.histories
    inside = (h["altitude"] > 6000) & (h["altitude"] < 10000)
    assert np.all(h["wind_angle_of_attack"][inside, 0, 1] > 0)
    assert np.all(h["engine_deflection"][inside, 0, 1] < 0)
    assert np.all(h["psi"][inside, 0, 1] < 0)
    assert np.all(h["alpha"][inside, 0, 1] < h["wind_angle_of_attack"][inside, 0, 1])
    assert r.drift[0, 1] > 0
    assert np.all(h["engine_deflection"][:, 0, 0] == 0)           # nothing in the calm pitch plane


@pytest.mark.parametrize("K_R, divergent", [(0.03, True), (0.08, False)])
def test_rate_gain_below_routh_limit_is_flagged_divergent(constant_scenario, step_wind, K_R, divergent):
    """Eq 10 without integrator: K_R > tau_c = 0.054 s is needed. Below it the sample diverges and
    is reported with finite peaks and a flag, above it it flies."""
    stations = "[[ascent.station]]\nname = \"s\"\nallowable = 1.0e7\nA = 2000.0\nB = 1.0e6\n"
    sc = constant_scenario(infinite="true", K_R=K_R, K_I=0.0, stations=stations)
    r = fly_through(sc.ascent, sc.condition(), step_wind(3000.0, n=2, cross=5.0))
    assert np.all(r.loss_of_control == divergent)
    assert np.all(r.passed["control"] != divergent)
    for name in ("max_q_alpha", "max_alpha", "max_engine_deflection", "drift", "max_q_alpha_altitude"):
        assert np.all(np.isfinite(getattr(r, name))), name
    assert np.isfinite(r.loss_of_control_time).all() == divergent
    if divergent:                                   # peaks are those up to the divergence
        assert np.all(r.max_q_alpha_time <= r.loss_of_control_time)
        assert np.all(r.bending_moment_ratio_time <= r.loss_of_control_time[:, None])


def test_integrator_limit_releases_when_its_input_changes_sign(constant_scenario):
    """Section 3.2.2: the limited integrator must start back as soon as its input changes sign.

    A 20 m/s cross wind between 4 and 20 km holds the integrator at its 0.5 deg limit; when the
    wind stops the error reverses, and the integrator leaves the limit on the very next step.
    """
    sc = constant_scenario(ascent_extra="integrator_limit_deg = 0.5", t_end=60.0)
    z = np.arange(0.0, 40e3, 10.0)
    cross = np.where((z > 4000) & (z < 20000), 20.0, 0.0)
    r = fly_through(sc.ascent, sc.condition(), Winds(z, np.zeros((1, z.size)), cross[None, :]), histories=[0])
    h = r.histories
    zk, e = h["integrator"][:, 0, 1], h["error"][:, 0, 1]
    K_A, K_I = 1.75, 0.185
    bound = 0.5 * DEG / (K_A * K_I)
    assert r.integrator_limited[0]
    assert np.abs(zk).max() <= bound * (1 + 1e-12)
    at_limit = np.isclose(np.abs(zk), bound, rtol=1e-12)
    assert at_limit.sum() > 100                                   # held for a while
    # while at the limit the input pushes outward; the step the input reverses, it leaves
    held = at_limit[:-1] & at_limit[1:]
    assert np.all(np.sign(e[:-1][held]) == np.sign(zk[:-1][held]))
    leave = np.flatnonzero(at_limit[:-1] & ~at_limit[1:])
    assert leave.size
    for k in leave:
        assert np.sign(e[k]) != np.sign(zk[k]) or np.sign(e[k + 1]) != np.sign(zk[k])


def test_engine_deflection_limit_holds(constant_scenario, step_wind):
    """A 20 m/s step at 800 psf: the free transient asks for 3.90 deg, the trim
    (xi = -mu_alpha alpha / mu_c = 0.87 alpha_w = 1.9 deg) much less. With a 3.8 deg limit the
    engine stops there, the vehicle recovers to the trim (V -> infinity: no drift carries it with
    the wind), and the peaks converge with the step: while held at the limit the loop is stepped
    exactly, so only the entry and exit instants cost accuracy."""
    sc = constant_scenario(limit=3.8, infinite="true")
    r = fly_through(sc.ascent, sc.condition(), step_wind(3000.0, along=20.0), histories=[0])
    assert r.engine_limited[0] and not r.passed["engine_deflection"][0]
    assert r.max_engine_deflection_plane[0, 0] <= 3.8 * DEG * (1 + 1e-12)
    assert np.abs(r.histories["command"][:, 0, 0]).max() > 3.8 * DEG
    assert not r.loss_of_control[0]
    trim = -(298000.0 * 36.3) / (362000.0 * 34.1) * r.histories["wind_angle_of_attack"][-1, 0, 0]
    assert r.histories["engine_deflection"][-1, 0, 0] == pytest.approx(trim, rel=1e-3)
    fine = fly_through(sc.ascent, sc.condition(), step_wind(3000.0, along=20.0), step=r.step / 8)
    assert r.max_q_alpha[0] == pytest.approx(fine.max_q_alpha[0], rel=1e-3)
    assert r.max_alpha[0] == pytest.approx(fine.max_alpha[0], rel=1e-3)


def test_loss_of_control_does_not_depend_on_the_step(constant_scenario, step_wind):
    """With 3.5 deg the same gust leaves the unstable vehicle without enough authority to come
    back: it diverges at the same time (to a step) whatever the step."""
    sc = constant_scenario(limit=3.5, infinite="true")
    t = [fly_through(sc.ascent, sc.condition(), step_wind(3000.0, along=20.0), step=h).loss_of_control_time[0]
         for h in (0.025, 0.003125)]
    assert np.isfinite(t).all() and abs(t[0] - t[1]) <= 0.025 + 1e-9


def test_too_little_control_authority_loses_the_vehicle(constant_scenario, step_wind):
    """A 40 m/s step needs a 3.8 deg trim (mu_c xi = -mu_alpha alpha, alpha = alpha_w); a 2 deg
    engine cannot hold the unstable vehicle (section 4.2.1.2): it diverges, reported as such."""
    sc = constant_scenario(limit=2.0, infinite="true")
    r = fly_through(sc.ascent, sc.condition(), step_wind(3000.0, along=40.0))
    assert r.engine_limited[0] and r.loss_of_control[0] and not r.all_passed[0]
    assert np.isfinite(r.max_alpha[0]) and 10 * DEG < r.max_alpha[0] < 40 * DEG   # before its own angle passed 30 deg


def test_bending_moment_with_inertial_term_at_trim(constant_scenario, step_wind):
    """At trim (V -> infinity, integrator: psi = 0, alpha = alpha_w, mu_c xi = -mu_alpha alpha,
    psi'' = 0) the station moment is A q alpha + B xi - C_y y'' with the lateral acceleration
    y'' = (F_alpha alpha - T_c xi)/M (eq 196 reduced to load indicators and the rigid-body inertia)."""
    A, B, C_y = 3000.0, 2.0e6, 5.0e4                               # ft^3, lbf ft/rad, slug ft
    stations = f"[[ascent.station]]\nname = \"s\"\nallowable = 1.0e6\nA = {A}\nB = {B}\nC_y = {C_y}\n"
    sc = constant_scenario(infinite="true", t_end=80.0, stations=stations)
    r = fly_through(sc.ascent, sc.condition(), step_wind(3000.0, cross=10.0), histories=[0])
    aw = r.histories["wind_angle_of_attack"][-1, 0, 1]
    xi = -(298000.0 * 36.3) / (362000.0 * 34.1) * aw
    ydd = (298000.0 * aw - 362000.0 * xi) / 5720.0                 # ft/s^2
    bm = A * 800.0 * aw + B * xi - C_y * ydd                        # lbf ft
    assert r.histories["bending_moment_ratio"][-1, 0, 0] == pytest.approx(abs(bm) / 1.0e6, rel=1e-6)


def test_combined_q_alpha_is_the_vector_sum(constant_scenario):
    """Section 3.3.3: a wind 45 deg off the track loads both planes alike; neither plane alone
    reaches the limit, their vector sum (sqrt 2 times either) does, and the criterion fails."""
    z = np.arange(0.0, 40e3, 50.0)
    w = np.clip((z - 2000.0) / 6000.0, 0, 1) * 20.0 / np.sqrt(2)
    probe = constant_scenario()
    r = fly_through(probe.ascent, probe.condition(), Winds(z, w[None, :], w[None, :]))
    pitch, yaw = r.max_q_alpha_plane[0]
    assert pitch == pytest.approx(yaw, rel=1e-9)
    assert r.max_q_alpha[0] == pytest.approx(np.sqrt(2) * pitch, rel=1e-9)
    limit_deg = 1.2 * pitch / DEG / 47.880259                       # psf-deg between a plane and the sum
    sc = constant_scenario(ascent_extra=f"q_alpha_limit_deg = {limit_deg}")
    r = fly_through(sc.ascent, sc.condition(), Winds(z, w[None, :], w[None, :]))
    assert not r.passed["q_alpha"][0]


def test_non_finite_wind_is_refused_with_the_sample(full_constant):
    from dispersion.errors import ModelError
    z = np.arange(0.0, 30e3, 50.0)
    cross = np.zeros((3, z.size))
    cross[2, 100] = np.nan
    with pytest.raises(ModelError, match="sample 2 has a non-finite cross-track wind at 5000 m"):
        fly_through(full_constant.ascent, full_constant.condition(), Winds(z, np.zeros((3, z.size)), cross))


def test_a_gust_without_a_length_is_refused_with_the_sample(full_constant):
    from dispersion.errors import ModelError
    z = np.arange(0.0, 30e3, 50.0)
    winds = add_gusts(Winds(z, np.zeros((3, z.size)), np.zeros((3, z.size))), 8000.0, 9.0, [60.0, 0.0, 30.0], True)
    with pytest.raises(ModelError, match="gust 0 of sample 1 needs .* a positive half-wavelength"):
        fly_through(full_constant.ascent, full_constant.condition(), winds)


def test_a_divergent_sample_keeps_its_flags_and_peaks_from_before(constant_scenario):
    """Sample 1 loses control early in a 60 m/s cross wind; afterwards it is flown on from rest and
    reaches a strong along-track shear that saturates the engine: neither that saturation nor the
    later peaks may be reported for it."""
    sc = constant_scenario(infinite="true", limit=3.8)
    z = np.arange(0.0, 60e3, 10.0)
    along = np.tile(np.where(z > 30e3, 20.0, 0.0), (2, 1))
    cross = np.zeros((2, z.size))
    cross[1] = np.where((z > 3000) & (z < 6000), 60.0, 0.0)
    r = fly_through(sc.ascent, sc.condition(), Winds(z, along, cross))
    assert list(r.loss_of_control) == [False, True]
    assert r.engine_limited[0] and not r.passed["engine_deflection"][0]
    assert r.max_q_alpha_time[1] <= r.loss_of_control_time[1] < 30e3 / (1709 * 0.3048)
    assert r.max_engine_deflection_plane[1, 0] == 0.0                 # the pitch shear came after


@pytest.mark.parametrize("speed, lost", [(21.0, False), (26.0, True)])
def test_time_at_the_engine_stop(constant_scenario, step_wind, speed, lost):
    """Issue 21 point 3, a 4 deg engine and a step wind just past its trim authority: the time the
    pitch command spends beyond the stop is the sum of the steps with |command| > limit in the
    kept history (a second path through the kernel), is the same to within two steps at an
    eighth of the step, and the plane records the limit as its peak (the lagged engine only
    approaches its stop: 4e-9 short of it after 0.8 s at 21 m/s); the yaw plane never reaches it."""
    sc = constant_scenario(limit=4.0, infinite="true")
    r = fly_through(sc.ascent, sc.condition(), step_wind(3000.0, along=speed), histories=[0])
    fine = fly_through(sc.ascent, sc.condition(), step_wind(3000.0, along=speed), step=r.step / 8)
    h = r.histories
    over = np.abs(h["command"][:-1, 0, 0]) > 4.0 * DEG
    assert r.engine_stop_time[0, 0] == pytest.approx(np.sum(np.diff(h["time"])[over]), abs=1e-9)
    assert r.engine_stop_time[0, 0] > 0.5 and r.engine_stop_time[0, 1] == 0.0
    assert abs(r.engine_stop_time[0, 0] - fine.engine_stop_time[0, 0]) <= 2 * r.step
    assert r.max_engine_deflection_plane[0, 0] == 4.0 * DEG and r.max_engine_deflection[0] >= 4.0 * DEG
    assert r.engine_limited[0] and r.loss_of_control[0] == lost and not r.passed["engine_deflection"][0]

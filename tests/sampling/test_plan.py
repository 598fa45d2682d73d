"""Designs and the sample plan: seeds per chunk, Sobol slices, LHS strata, sweeps, profile draws."""
import dataclasses

import numpy as np
import pytest
from scipy import stats
from scipy.stats import qmc

from dispersion.errors import ModelError
from dispersion.sampling.design import design_uniforms, rng
from dispersion.sampling.plan import draw_chunk, draw_samples, sample_plan, vehicle_index
from dispersion.scenario import parse_scenario

BASE = {"scenario": {"name": "t", "units": "SI"},
        "condition": [{"name": "a",
                       "rigid_body": {"mu_alpha": 3.407, "mu_c": 3.901, "infinite_velocity": True},
                       "actuator": {"model": "first_order", "tau_c": 0.054},
                       "autopilot": {"K_A": 1.75, "K_R": 0.31, "K_I": 0.185}},
                      {"name": "b", "based_on": "a", "rigid_body": {"mu_alpha": 0.5, "mu_c": 9.5}}],
        "tolerances": {"autopilot.K_A": {"distribution": "normal", "tolerance_percent": 15},
                       "rigid_body.mu_alpha": {"distribution": "uniform", "tolerance_percent": 10},
                       "actuator.tau_c": {"distribution": "truncated_normal", "tolerance_percent": 60,
                                          "truncate_at": 1.5},
                       "autopilot.K_R": {"distribution": "sweep", "values": [0.25, 0.31, 0.40]}}}


def plan_of(campaign=None, samples=5000, chunk=1000, profiles=0, **kw):
    sc = parse_scenario({**BASE, "campaign": campaign or {}, **kw})
    return sc, sample_plan(sc, sc.campaign, samples, chunk, profiles)


def test_mc_draws_depend_on_seed_and_sample_index_only():
    """Sample i's uniforms are row i % 1024 of SeedSequence(seed, spawn_key=key + (i // 1024,)),
    whatever the chunks around it."""
    u = design_uniforms("mc", 7, (1,), 3000, 1000, 4)
    blocks = [np.random.default_rng(np.random.SeedSequence(7, spawn_key=(1, b))).random((1024, 4)) for b in (2, 3)]
    assert np.array_equal(u, np.concatenate(blocks)[3000 - 2048:4000 - 2048])
    assert not np.array_equal(u, design_uniforms("mc", 7, (1,), 2000, 1000, 4))


@pytest.mark.parametrize("design", ["mc", "lhs", "sobol"])
def test_any_chunking_gives_the_same_draws(design):
    whole = design_uniforms(design, 11, (1,), 0, 5000, 5, 5000)
    for size in (1, 7, 256, 1000, 1024, 3000):
        parts = np.concatenate([design_uniforms(design, 11, (1,), s, min(size, 5000 - s), 5, 5000)
                                for s in range(0, 5000, size)])
        assert np.array_equal(whole, parts), size


def test_sobol_chunks_are_slices_of_one_sequence():
    whole = design_uniforms("sobol", 11, (1,), 0, 1024, 5)
    parts = np.concatenate([design_uniforms("sobol", 11, (1,), 256 * c, 256, 5) for c in range(4)])
    assert np.array_equal(whole, parts)
    # scrambled Sobol' points beat plain random points on discrepancy (scipy's own measure): for
    # these 1,024 points in 5-d, 2.4e-5 against 1.1e-3 for random ones (error ~ N^-1 against
    # N^-1/2), so the factor 0.2 leaves room and a plain random draw fails it
    random = np.random.default_rng(0).random((1024, 5))
    assert qmc.discrepancy(whole) < 0.2 * qmc.discrepancy(random)


def test_lhs_has_one_point_per_stratum_in_each_block():
    u = design_uniforms("lhs", 5, (1,), 0, 200, 3, 200)          # a campaign of 200: one hypercube
    for j in range(3):
        assert np.array_equal(np.sort(np.floor(u[:, j] * 200)), np.arange(200))
    u = design_uniforms("lhs", 5, (1,), 0, 3000, 3, 3000)        # blocks of 1024
    for j in range(3):
        assert np.array_equal(np.sort(np.floor(u[1024:2048, j] * 1024)), np.arange(1024))


def test_same_vehicle_at_every_condition_and_declared_laws():
    """One uniform per tolerance: a sample's relative deviation is the same at both conditions."""
    sc, plan = plan_of(samples=20000, chunk=20000)
    d = draw_chunk(plan, 0, sc.conditions)
    a, b = d.params["a"], d.params["b"]
    assert np.allclose(a["rigid_body.mu_alpha"] / 3.407, b["rigid_body.mu_alpha"] / 0.5, rtol=1e-12)
    assert np.array_equal(a["autopilot.K_A"], b["autopilot.K_A"])
    # normal, tolerance = 3 sigma: Kolmogorov-Smirnov against scipy's law (p > 0.001 fails 1 time in 1000)
    assert stats.kstest(a["autopilot.K_A"], stats.norm(1.75, 1.75 * 0.15 / 3).cdf).pvalue > 1e-3
    # truncated normal at 1.5 sigma: the exact truncated law, nothing piled up at the bounds (no clamping)
    tau = a["actuator.tau_c"]
    s = 0.054 * 0.6 / 3
    assert stats.kstest(tau, stats.truncnorm(-1.5, 1.5, 0.054, s).cdf).pvalue > 1e-3
    # within 0.001 sigma of a bound: 2 phi(1.5) 0.001 / (2 Phi(1.5) - 1) = 0.0003 of 20,000 draws, 6
    # expected (Poisson sd 2.4); a clamp would pile hundreds there
    assert np.abs(tau - 0.054).max() < 1.5 * s and np.sum(np.abs(tau - 0.054) > 1.499 * s) < 20
    # every drawn value is kept; the swept K_R is no draw
    assert np.array_equal(d.inputs["a.autopilot.K_A"], a["autopilot.K_A"]) and "a.autopilot.K_R" not in d.inputs


def test_sweeps_are_sub_campaigns_with_common_random_numbers():
    """Section 3.4.2: each sweep value is a sub-campaign of N; every sub-campaign reuses the same draws."""
    sc, plan = plan_of(samples=2500, chunk=1000)
    assert plan.chunks_per_sweep == 3 and plan.chunks == 9 and len(plan.sweeps) == 3
    assert plan.chunk_range(4) == (1, 1000, 1000) and plan.chunk_range(5) == (1, 2000, 500)
    first, second = draw_chunk(plan, 1, sc.conditions), draw_chunk(plan, 4, sc.conditions)
    assert np.array_equal(first.sample_id, second.sample_id)
    assert np.array_equal(first.params["a"]["autopilot.K_A"], second.params["a"]["autopilot.K_A"])
    assert np.all(first.params["a"]["autopilot.K_R"] == 0.25) and np.all(second.params["a"]["autopilot.K_R"] == 0.31)
    assert np.all(second.inputs["sweep.autopilot.K_R"] == 0.31)


def test_profile_draws():
    sc, plan = plan_of({"flythrough": False}, samples=40, chunk=16)
    fly = dataclasses.replace(plan, profiles=50, profile_draw="without_replacement")
    idx = np.concatenate([draw_chunk(fly, c, sc.conditions).profile_index for c in range(3)])
    assert len(set(idx)) == 40 and idx.max() < 50
    assert np.array_equal(idx, rng(plan.seed, (0, 2)).permutation(50)[:40])
    rep = dataclasses.replace(plan, profiles=5, profile_draw="replacement")
    idx = np.concatenate([draw_chunk(rep, c, sc.conditions).profile_index for c in range(3)])
    assert set(idx) == set(range(5))
    # exhaustive: every profile with per_profile vehicles, each sample a vehicle of its own unless
    # common vehicles are asked for; the same whatever the chunking
    ex = dataclasses.replace(plan, samples=15, chunk_size=4, profiles=5, profile_draw="exhaustive", per_profile=3,
                             profile_keys=tuple(range(100, 105)))
    for common in (False, True):
        run = dataclasses.replace(ex, common_vehicles=common)
        draws = [draw_chunk(run, c, sc.conditions) for c in range(run.chunks_per_sweep)]
        idx = np.concatenate([d.profile_index for d in draws])
        ka = np.concatenate([d.params["a"]["autopilot.K_A"] for d in draws])
        assert np.array_equal(idx, np.repeat(np.arange(5), 3))
        assert np.array_equal(ka, draw_chunk(dataclasses.replace(run, chunk_size=15), 0, sc.conditions)
                              .params["a"]["autopilot.K_A"])
        if common:
            assert np.array_equal(ka.reshape(5, 3), np.tile(ka[:3], (5, 1)))
            assert np.array_equal(vehicle_index(run, np.arange(15)), np.tile(np.arange(3), 5))
        else:
            assert np.unique(ka).size == 15
            assert np.array_equal(vehicle_index(run, np.arange(15)), np.arange(15))


def test_window_too_small_without_replacement(atlas):
    camp = dataclasses.replace(atlas.campaign, winds=dataclasses.replace(atlas.campaign.winds,
                                                                          draw="without_replacement"))
    with pytest.raises(ModelError, match="100 samples without replacement from a window of 10"):
        sample_plan(atlas, camp, 100, 10, 10)


def test_gust_draws(atlas):
    plan = sample_plan(atlas, atlas.campaign, 4000, 4000, 7)
    g = draw_chunk(plan, 0, atlas.conditions).gust
    ft = 0.3048
    assert g["amplitude"].min() >= 0 and g["amplitude"].max() <= 30 * ft
    assert stats.kstest(g["altitude"], stats.uniform(20000 * ft, 40000 * ft).cdf).pvalue > 1e-3
    # a fair plane choice: sd of the mean of 4,000 is 0.008, the band is 6 of them
    assert 0.45 < g["yaw"].mean() < 0.55 and set(np.unique(g["sign"])) == {-1.0, 1.0}


@pytest.mark.parametrize("campaign, message", [
    ({"design": "grid"}, "campaign.design: must be one of mc, lhs, sobol"),
    ({"samples": 0}, "campaign.samples: must be an integer >= 1"),
    ({"conditions": ["c"]}, "campaign.conditions: no condition named 'c'"),
    ({"flythrough": True}, "campaign.flythrough: a fly-through needs an [ascent] table"),
    ({"colour": 1}, "campaign.colour: unknown key"),
])
def test_bad_campaign_tables(campaign, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        plan_of(campaign)


def test_bad_gust(atlas):
    raw = dict(atlas.raw)
    raw["campaign"] = {**raw["campaign"], "gust": {**raw["campaign"]["gust"],
                                                   "half_wavelength": {"distribution": "normal", "nominal": 300,
                                                                       "tolerance": 100}}}
    with pytest.raises(ValueError, match="campaign.gust.half_wavelength: must stay positive"):
        parse_scenario(raw, "atlas.toml")


def test_an_exhaustive_profile_draws_its_gusts_whatever_the_window(atlas):
    """An exhaustive draw's gusts come from a stream per profile key: the same profile's
    (vehicle, gust) rows are the same when the window holds other profiles around it."""
    camp = dataclasses.replace(atlas.campaign, winds=dataclasses.replace(atlas.campaign.winds, draw="exhaustive",
                                                                         per_profile=4))
    small = sample_plan(atlas, camp, None, 100, 2, ["p-b", "p-c"])
    large = sample_plan(atlas, camp, None, 100, 4, ["p-a", "p-b", "p-x", "p-c"])
    rows = lambda plan, p: draw_samples(plan, 0, p * 4 + np.arange(4), atlas.conditions).inputs
    for p_small, p_large in ((0, 1), (1, 3)):
        a, b = rows(small, p_small), rows(large, p_large)
        assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not np.array_equal(rows(large, 0)["gust.altitude"], rows(large, 1)["gust.altitude"])
    with pytest.raises(ValueError, match="profile keys"):
        draw_samples(dataclasses.replace(large, profile_keys=()), 0, np.arange(4), atlas.conditions)

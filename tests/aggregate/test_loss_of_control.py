"""Loss of control as its own outcome (issue 21 point 2), on the main job's winds.

600 samples of ``scenarios/atlas_centaur_ascent.toml`` without its load relief (seed 7) through
the embedded winds, of which a few percent lose control in the winter and spring jet streams.
Every figure below is re-derived from the samples with pandas, numpy and scipy.stats.
"""
import numpy as np
import pyarrow.dataset as ds
import pytest
from scipy import stats

from atlas_variants import atlas_text  # tests/aggregate, on the path pytest gives this file

from dispersion.aggregate import availability, ellipses, summary
from dispersion.campaign import run_campaign

LOST = "loads.loss_of_control"


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("loc")
    scenario = tmp / "atlas.toml"
    scenario.write_text(atlas_text(relief="").replace('conditions = ["maxq", "maxq_bending"]', 'conditions = ["maxq"]'))
    res = run_campaign(scenario, samples=600, seed=7, results=tmp / "results", workers=1, progress=False)
    assert res.status == "complete"
    t = ds.dataset(str(res.results_path / "samples")).to_table().to_pandas()
    assert 0 < t[LOST].sum() < len(t)                     # the test needs both outcomes
    return res.results_path, t


def test_loss_of_control_has_its_own_row(campaign):
    """Its probability with the 95 % Wilson interval of scipy.stats.binomtest."""
    path, t = campaign
    row = summary(path).set_index("output").loc[LOST]
    k, n = int(t[LOST].sum()), len(t)
    ci = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
    assert row.n_true == k and row.n == n and row.p_true == k / n
    assert row.p_true_low == pytest.approx(ci.low, abs=1e-12) and row.p_true_high == pytest.approx(ci.high, abs=1e-12)
    lost = t[LOST]
    assert (t.loc[lost, "loads.loss_of_control_time"].notna()).all() and t.loc[~lost, "loads.loss_of_control_time"].isna().all()
    assert not t.loc[lost, "passed"].any() and not t.loc[lost, "loads.passed.control"].any()


@pytest.mark.parametrize("output", ["loads.max_q_alpha", "loads.max_engine_deflection_pitch", "loads.drift_yaw"])
def test_loads_are_over_controlled_flights(campaign, output):
    """Mean, std, percentiles (numpy's linear interpolation), max and p_fail over the flights that
    kept control, with n and the samples left out stated; p99.865 no higher than the largest
    controlled flight (with the runaways mixed in it was above every one of them)."""
    path, t = campaign
    s = summary(path).set_index("output").loc[output]
    flown = t.loc[~t[LOST], output]
    assert s.n == flown.notna().sum() and s.lost_control == t[LOST].sum()
    assert s["mean"] == pytest.approx(flown.mean(), rel=1e-12) and s["std"] == pytest.approx(flown.std(), rel=1e-12)
    assert s["p99.865"] == pytest.approx(np.percentile(flown, 99.865), rel=1e-12) and s["max"] == flown.max()
    assert s["p99.865"] <= flown.max()
    if np.isfinite(s.limit):
        fails = (flown > s.limit) if s.limit_kind == "max" else (flown >= s.limit * (1 - 1e-9))
        assert s.failures == fails.sum()


def test_ellipses_are_over_controlled_flights(campaign):
    """The q-alpha pitch/yaw ellipse: n controlled flights, their coverage re-derived."""
    path, t = campaign
    e = ellipses(path).set_index("x").loc["loads.max_q_alpha_pitch"]
    flown = t.loc[~t[LOST], ["loads.max_q_alpha_pitch", "loads.max_q_alpha_yaw"]].to_numpy()
    d = flown - flown.mean(axis=0)
    m = np.einsum("ni,ij,nj->n", d, np.linalg.inv(np.cov(flown.T)), d)
    assert e.n == len(flown) and e.lost_control == t[LOST].sum()
    assert e.coverage == pytest.approx(np.mean(m <= stats.chi2.ppf(0.9973, 2)), abs=1e-12)


def test_availability_counts_loss_of_control(campaign):
    """Per station and month, the samples that lost control (pandas groupby) are NO-GO samples."""
    path, t = campaign
    a = availability(path)
    a = a[a.month > 0].set_index(["station", "month"])
    want = t.groupby(["profile_station", "profile_month"])[LOST].agg(["sum", "size"])
    for (station, month), (k, n) in want.iterrows():
        row = a.loc[(station, month)]
        assert row.loss_of_control == k and row.p_loss_of_control == k / n


def test_a_sensitivity_run_that_loses_control_is_not_an_rss(campaign):
    """Through a profile where every sample lost control the nominal's runs lose it too: no RSS,
    no worst case, said so; through one where none did the levels stand."""
    path, t = campaign
    by = t.groupby("profile_id")[LOST].agg(["mean", "size"])
    worst, calm = by[by["mean"] == 1].index[0], by[(by["mean"] == 0) & (by["size"] >= 3)].index[0]
    from dispersion.campaign.levels import campaign_scenario, flythrough_levels
    from dispersion.results import part_files, read_manifest
    from dispersion.winds.store import WindStore
    manifest = read_manifest(path)
    rss, _ = flythrough_levels(campaign_scenario(path, manifest), WindStore(manifest["wind_store"]), 0, {},
                               part_files(path), profiles=[worst, calm])
    q = rss[rss.output == "loads.max_q_alpha"].set_index("profile_id")
    assert q.loc[worst, "rss_lost_control"] > 0 and np.isnan(q.loc[worst, "rss_std"])
    assert q.loc[worst, "mc_n"] == 0 and q.loc[worst, "mc_lost_control"] == by.loc[worst, "size"]
    assert q.loc[calm, "rss_lost_control"] == 0 and np.isfinite(q.loc[calm, "rss_std"])
    assert q.loc[calm, "mc_lost_control"] == 0 and q.loc[calm, "mc_n"] == by.loc[calm, "size"]


def test_an_engine_at_its_stop_fails_its_limit(campaign):
    """Issue 21 point 3: a plane whose engine was held at its stop (``engine_stop_time`` > 0)
    fails the deflection limit; ``engine_limited`` is the fraction of samples that hit a stop."""
    path, t = campaign
    s = summary(path).set_index("output")
    flown = t[~t[LOST]]
    for plane in ("pitch", "yaw"):
        at_stop = flown[f"loads.engine_stop_time_{plane}"] > 0
        row = s.loc[f"loads.max_engine_deflection_{plane}"]
        assert row.failures == (at_stop | (flown[f"loads.max_engine_deflection_{plane}"] >= row.limit)).sum()
        assert (flown.loc[at_stop, f"loads.max_engine_deflection_{plane}"] == row.limit).all()
    hit = (t["loads.engine_stop_time_pitch"] > 0) | (t["loads.engine_stop_time_yaw"] > 0)
    assert hit[~t[LOST]].sum() > 0 and (hit == t["loads.engine_limited"]).all() and s.loc["loads.engine_limited", "p_true"] == hit.mean()


def test_availability_from_the_samples_alone(campaign):
    """Issue 21 point 8: the README's pandas recipe (station, month from the launch time, the
    fraction of each profile's vehicles that pass) gives the availability table's numbers."""
    path, _ = campaign
    # the README's example, verbatim but for the path
    t = ds.dataset(str(path / "samples")).to_table(
        columns=["profile_id", "profile_station", "profile_time_utc", "passed"]).to_pandas()
    t["month"] = t.profile_time_utc.dt.month
    per_profile = t.groupby(["profile_station", "month", "profile_id"]).passed.mean()
    by_month = (per_profile >= 0.9973).groupby(["profile_station", "month"]).mean()
    # against the table
    a = availability(path)
    a = a[(a.month > 0) & (a.station != "*")].set_index(["station", "month"]).availability
    assert str(t.profile_time_utc.dtype) == "datetime64[ns, UTC]"
    assert by_month.index.tolist() == a.index.tolist() and np.array_equal(by_month.to_numpy(), a.to_numpy())


def test_one_display_system_and_units_in_the_parquet_fields(campaign, capsys):
    """Issue 21 point 7. Every sample column carries its SI unit in its own Parquet field
    metadata (read back with pyarrow); show, compare and the report display one system: the
    scenario file's (US for this one: psf*deg, ft; its limit the 3600 psf deg written there) unless
    --units says otherwise. q-alpha's
    factors from the definitions: 1 psf = 47.880259 Pa (lbf 4.4482216 N over ft^2 0.09290304 m^2),
    1 rad = 180/pi deg (to 1e-9: the code's slug, 14.593902937 kg, has 11 digits)."""
    import json
    import pyarrow.parquet as pq
    from dispersion.cli.main import main
    path, t = campaign
    part = sorted((path / "samples").glob("*.parquet"))[0]
    fields = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in pq.read_schema(part)}
    assert fields["loads.max_q_alpha"] == "Pa*rad" and fields["loads.engine_stop_time_pitch"] == "s"
    assert fields["loads.drift_yaw"] == "m" and fields["maxq.phase_margin_deg"] == "deg"
    assert fields["input.maxq.autopilot.K_A"] == "-" and fields["maxq.rigid_body.frequency"] == "rad/s"
    s = summary(path).set_index("output").loc["loads.max_q_alpha"]
    psf_deg = 180 / np.pi / (4.4482216152605 / 0.09290304)
    shown = {}
    for units in (None, "SI", "US"):
        argv = ["show", path.name, "--results", str(path.parent), "--format", "json"] + (["--units", units] if units else [])
        assert main(argv) == 0
        shown[units] = {r["output"]: r for r in json.loads(capsys.readouterr().out)}["loads.max_q_alpha"]
    assert shown["US"]["unit"] == "psf*deg" and shown["US"]["mean"] == pytest.approx(s["mean"] * psf_deg, rel=1e-9)
    assert shown["SI"]["unit"] == "kPa*deg" and shown["SI"]["mean"] == pytest.approx(s["mean"] * 0.18 / np.pi, rel=1e-12)
    assert shown[None] == shown["US"]                                     # the scenario file's units
    assert shown["US"]["limit"] == pytest.approx(3600.0, rel=1e-9)        # the file's q_alpha_limit_deg, as written


def test_time_at_the_stop_of_every_sample_at_a_stop(campaign):
    """Issue 21 point 3: each dispersed sample that reached a stop, flown again with its history
    kept: each plane's time at the stop is the sum of the steps its command was past the limit
    (to 1e-9 s), among them samples with both planes at their stops, where a step is redone once
    the second plane's limited matrices are made (it was counted twice before: 2 steps too many
    for 1 plane of 44 in a review)."""
    from dispersion.campaign import prepare_campaign
    from dispersion.loads import add_gusts, condition_reference, dispersion_factors, fly_through, in_plane_winds
    from dispersion.loads.trajectory import relative_paths
    from dispersion.results import read_manifest
    from dispersion.sampling.plan import draw_samples
    path, t = campaign
    job, _ = prepare_campaign(path / "scenario.toml", samples=600, seed=7, results=path.parent,
                              name=read_manifest(path)["campaign_id"])
    sel = np.sort(t[(t["loads.engine_stop_time_pitch"] > 0) | (t["loads.engine_stop_time_yaw"] > 0)].sample_id.to_numpy())
    sc, a = job.scenario, job.scenario.ascent
    d = draw_samples(job.plan, 0, np.arange(len(t)), job.scenario.conditions)     # in order: t is sorted by id
    ids = np.asarray(job.profiles, dtype=object)[d.profile_index[sel]]
    z, u, v = job.store.grid_arrays(ids, extent=(0.0, float(np.max(a.columns["altitude"]))))
    g = {k: x[sel] for k, x in d.gust.items()}
    winds = add_gusts(in_plane_winds(z, u, v, a.azimuth_deg), g["altitude"], g["amplitude"], g["half_wavelength"],
                      g["yaw"], g["sign"])
    c = sc.condition(a.condition)
    p = {k: x[sel] for k, x in d.params[a.condition].items()}
    r = fly_through(a, c, winds, dispersion_factors(p, condition_reference(c), relative_paths(sc.tolerances)),
                    histories=range(sel.size))
    stored = t.set_index("sample_id").loc[sel, ["loads.engine_stop_time_pitch", "loads.engine_stop_time_yaw"]]
    np.testing.assert_array_equal(r.engine_stop_time, stored.to_numpy())     # the campaign's own numbers
    h, dt = r.histories, np.diff(r.histories["time"])
    over = np.abs(np.nan_to_num(h["command"][:-1])) > a.engine_limit          # (steps, samples, planes)
    np.testing.assert_allclose(r.engine_stop_time, np.einsum("k,kip->ip", dt, over), atol=1e-9)
    assert sel.size > 10 and ((r.engine_stop_time > 0).sum(axis=1) == 2).any()

"""Campaign tables from Parquet parts: known answers on a constructed campaign, byte-identical re-runs."""
import numpy as np
import pyarrow as pa
import pytest
from scipy import stats

from dispersion.aggregate import aggregate_campaign, availability, ellipses, summary
from dispersion.results import write_manifest, write_part


@pytest.fixture
def campaign(tmp_path):
    """10 profiles x 400 vehicles in 8 parts; profile j fails exactly j of its vehicles.

    The output ``loads.max_q_alpha`` is normal (mean 1e4, sd 1e3) and ``x``/``y`` a correlated
    normal pair; the q-alpha limit is 1.3e4 (3 sigma above the mean).
    """
    rng = np.random.default_rng(0)
    n = 4000
    profile = np.repeat(np.arange(10), 400)
    fail = np.zeros(n, bool)
    for j in range(10):
        fail[j * 400:j * 400 + j] = True
    order = rng.permutation(n)
    qa = rng.normal(1e4, 1e3, n)
    xy = rng.multivariate_normal([0.0, 1.0], [[1.0, 0.8], [0.8, 2.0]], n)
    cols = {"sample_id": np.arange(n), "chunk": np.arange(n) // 500, "sweep": np.zeros(n, np.int32),
            "profile_id": np.array([f"p{j}" for j in profile[order]], object),
            "profile_station": np.array(["A" if j < 5 else "B" for j in profile[order]], object),
            "profile_month": (1 + profile[order] % 2).astype(np.int8),
            "input.c.autopilot.K_A": rng.normal(size=n),
            "loads.max_q_alpha": qa, "loads.max_q_alpha_pitch": xy[:, 0], "loads.max_q_alpha_yaw": xy[:, 1],
            "loads.passed.q_alpha": ~fail[order], "loads.passed": ~fail[order], "c.stable": np.ones(n, bool),
            "passed": ~fail[order]}
    table = pa.table(cols)
    for c in range(8):
        write_part(tmp_path, c, table.slice(c * 500, 500), {"chunk": c, "rows": 500, "definition_hash": "h",
                                                            "units": {"loads.max_q_alpha": "Pa*rad"}})
    write_manifest(tmp_path, {"campaign_id": "t", "definition_hash": "h", "definition": {"conditions": [], "sweeps": [{}], "flythrough": False},
                              "limits": {"loads.max_q_alpha": {"max": 1.3e4}}})
    return tmp_path, cols


def test_summary_statistics(campaign):
    path, cols = campaign
    s = summary(path).set_index("output")
    assert "input.c.autopilot.K_A" not in s.index and "sample_id" not in s.index
    row = s.loc["loads.max_q_alpha"]
    x = cols["loads.max_q_alpha"]
    assert row.unit == "Pa*rad" and row.n == 4000
    assert row["mean"] == pytest.approx(x.mean(), rel=1e-12) and row["std"] == pytest.approx(x.std(ddof=1), rel=1e-12)
    assert row["p99.865"] == pytest.approx(np.percentile(x, 99.865), rel=1e-12)
    k = int((x > 1.3e4).sum())
    ci = stats.binomtest(k, 4000).proportion_ci(0.95, method="wilson")
    assert (row.failures, row.p_fail) == (k, k / 4000)
    assert (row.p_fail_low, row.p_fail_high) == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert row.n_required == 2218 and row.sufficient
    assert s.loc["passed", "mean"] == pytest.approx(1 - 45 / 4000)          # 0 + 1 + ... + 9 failures


def test_availability_known_answer(campaign):
    """Profile j passes (400 - j)/400: at 99.73 % only profiles 0 (1.0) and 1 (0.9975) are available."""
    path, _ = campaign
    a = availability(path).set_index(["station", "month"])
    everything = a.loc[("*", 0)]
    assert (everything.profiles, everything.available_profiles) == (10, 2)
    assert everything.availability == 0.2 and everything.vehicles_per_profile == 400
    assert everything.joint_success == pytest.approx(1 - 45 / 4000)
    assert everything.limiting_criterion == "loads.passed.q_alpha" and everything.limiting_failures == 45
    # station A holds profiles 0-4; its month 1 the even ones (0, 2, 4), month 2 the odd ones (1, 3)
    assert a.loc[("A", 0)].available_profiles == 2 and a.loc[("A", 1)].available_profiles == 1
    assert a.loc[("A", 2)].profiles == 2 and a.loc[("B", 0)].available_profiles == 0
    lo, hi = a.loc[("*", 0), ["availability_low", "availability_high"]]
    ci = stats.binomtest(2, 10).proportion_ci(0.95, method="wilson")
    assert (lo, hi) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_ellipse_table(campaign):
    path, cols = campaign
    e = ellipses(path).iloc[0]
    assert (e.x, e.y) == ("loads.max_q_alpha_pitch", "loads.max_q_alpha_yaw")
    assert e.scale == pytest.approx(3.44, abs=0.005)                  # eq 96 prints 3.44
    # 4,000 bivariate normal samples: coverage 0.9973 with a binomial sd of 0.08 %; 0.995 is 3 sd below
    assert 0.995 < e.coverage <= 1.0 and e.n == 4000


def test_reaggregation_is_byte_identical(campaign):
    path, _ = campaign
    aggregate_campaign(path)
    first = {n: (path / f"{n}.parquet").read_bytes() for n in ("summary", "ellipses", "availability")}
    aggregate_campaign(path)
    assert all((path / f"{n}.parquet").read_bytes() == b for n, b in first.items())

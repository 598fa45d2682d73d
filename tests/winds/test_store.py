"""The profile store: dedup, queries by station and month, atomic imports, QC, CLI."""
import json
import subprocess
import sys
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest

from dispersion.winds.profile import Profile
from dispersion.winds.qc import QCConfig, quality_control, to_grid
from dispersion.winds.store import WindStore, import_files

DATA = Path(__file__).resolve().parents[3] / "shared" / "wind_data"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="../shared/wind_data not present")


def synthetic(z, station="TST", speed=10.0, when=datetime(2026, 1, 5, 12)):
    z = np.asarray(z, float)
    return Profile(station, when, z, np.full(z.shape, speed), np.zeros(z.shape))


def test_quality_control_reasons():
    good = synthetic(np.arange(0, 20001, 500))
    assert quality_control(good).accepted
    cases = [
        (synthetic(np.arange(0, 15001, 500)), "top 15.0 km below 18.0 km"),
        (synthetic(np.r_[np.arange(0, 8001, 500), np.arange(12000, 20001, 500)]), "gap of 4.0 km"),
        (synthetic(np.arange(0, 20001, 500), speed=200.0), "unphysical speed 200 m/s"),
        (synthetic([0, 5000, 10000, 19000]), "only 4 wind levels"),
        (synthetic(np.r_[np.arange(0, 10001, 500), [9000.0], np.arange(10500, 20001, 500)]), "heights not increasing"),
    ]
    for profile, reason in cases:
        qc = quality_control(profile)
        assert not qc.accepted and reason in qc.reason
    assert not quality_control(good, QCConfig(min_top_m=25000)).accepted


def test_grid_interpolation_marks_spans():
    p = Profile("T", datetime(2026, 1, 1), np.array([0.0, 100.0, 1000.0]), np.array([0.0, 1.0, 10.0]),
                np.array([0.0, 0.0, 0.0]))
    z, u, v, interp = to_grid(p, 50.0)
    np.testing.assert_allclose(z, np.arange(0, 1001, 50))
    np.testing.assert_allclose(u, np.interp(z, [0, 100, 1000], [0, 1, 10]))
    # within 25 m of a measurement only at 0, 100 and 1000 m
    assert not interp[[0, 2, -1]].any() and interp[1] and interp[3:-1].all()


def test_import_is_idempotent_and_queryable(tmp_path):
    store = WindStore(tmp_path / "s")
    a = synthetic(np.arange(0, 20001, 250), station="AAA", when=datetime(2026, 1, 5, 12))
    b = synthetic(np.arange(0, 20001, 250), station="BBB", when=datetime(2026, 7, 5, 12), speed=20.0)
    first = store.import_profiles([a, b])
    assert [r["new"] for r in first] == [True, True]
    snap = store.snapshot()
    again = store.import_profiles([a, b])
    assert [r["new"] for r in again] == [False, False] and store.snapshot() == snap
    assert len(store.profiles()) == 2
    assert list(store.profiles(station="BBB").station) == ["BBB"]
    assert list(store.profiles(month=1).station) == ["AAA"]
    assert len(store._files("levels", "AAA", 1)) == 1          # a query opens only its partition
    lv = store.levels(b.profile_id)
    np.testing.assert_allclose(lv.u_ms, 20.0)
    assert store.levels("nope") is None


def test_failed_import_leaves_the_store_unchanged(tmp_path, monkeypatch):
    store = WindStore(tmp_path / "s")
    store.import_profiles([synthetic(np.arange(0, 20001, 250))])
    before = sorted(p.relative_to(tmp_path) for p in (tmp_path / "s").rglob("*"))
    import dispersion.winds.store as mod
    calls = []

    def boom(table, path):
        calls.append(path)
        if len(calls) > 1:
            raise OSError("disk full")
        return real(table, path)
    real = mod.pq.write_table
    monkeypatch.setattr(mod.pq, "write_table", boom)
    with pytest.raises(OSError, match="disk full"):
        store.import_profiles([synthetic(np.arange(0, 20001, 250), station="NEW")])
    after = sorted(p.relative_to(tmp_path) for p in (tmp_path / "s").rglob("*") if ".staging" not in str(p))
    assert after == [p for p in before if ".staging" not in str(p)]
    assert not any((tmp_path / "s" / ".staging").glob("*"))


@needs_data
def test_directory_import_keeps_good_files_and_reports_bad(tmp_path):
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    (inbox / "good.txt").write_bytes((DATA / "uwyo_text" / "94610.2010032200.txt").read_bytes())
    (inbox / "empty.txt").write_bytes(b"")
    store = tmp_path / "s"
    r = subprocess.run([sys.executable, "-m", "dispersion", "winds", "import", str(inbox), "--store", str(store),
                        "--json"], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert f"{inbox / 'empty.txt'}: empty file" in r.stderr
    report = json.loads(r.stdout)
    assert [f.get("profiles") for f in report["files"]] == [None, 1]
    listed = json.loads(subprocess.run([sys.executable, "-m", "dispersion", "winds", "list", "--store", str(store),
                                        "--json"], capture_output=True, text=True, check=True).stdout)
    assert [set(x) for x in listed] == [{"profile_id", "station", "time_utc", "accepted", "reason"}]
    shown = json.loads(subprocess.run([sys.executable, "-m", "dispersion", "winds", "show", listed[0]["profile_id"],
                                       "--store", str(store), "--json"], capture_output=True, text=True,
                                      check=True).stdout)
    assert {"profile_id", "station", "time_utc", "levels"} <= set(shown)
    assert set(shown["levels"][0]) == {"altitude_m", "u_ms", "v_ms"}


@needs_data
@pytest.mark.slow
def test_import_everything_in_shared_wind_data(tmp_path):
    store = WindStore(tmp_path / "s")
    report = import_files([DATA], store)
    read = [f for f in report["files"] if "error" not in f]
    assert sum(f["profiles"] for f in read) == 14 + 321 + 242 + 2850 + 3629 + 6 + 1245
    # every file that is not a sounding is refused as an unknown format, and nothing else is
    failed = {Path(f["path"]).relative_to(DATA).as_posix() for f in report["files"] if "error" in f}
    assert all(f.endswith(".md") or f == "SHA256SUMS" or f.startswith("rra_earthgram/") for f in failed)
    assert all("unknown wind-profile format" in f["error"] for f in report["files"] if "error" in f)


@needs_data
def test_accepted_profiles_are_stored_on_the_grid(tmp_path):
    store = WindStore(tmp_path / "s")
    import_files([DATA / "uwyo_text"], store)
    prof = store.profiles()
    ok = prof[prof.accepted]
    g = store.grid(ok.profile_id)
    assert set(g.profile_id) == set(ok.profile_id)
    one = g[g.profile_id == ok.profile_id.iloc[0]].sort_values("altitude_m")
    assert np.allclose(np.diff(one.altitude_m), 50.0)
    lv = store.levels(ok.profile_id.iloc[0])
    np.testing.assert_allclose(one.u_ms, np.interp(one.altitude_m, lv.altitude_m, lv.u_ms))
    assert one.interpolated.any() and not one.interpolated.all()
    assert store.grid(station="none").empty


def test_show_plot_and_generate_cli(tmp_path):
    store = tmp_path / "s"
    r = subprocess.run([sys.executable, "-m", "dispersion", "winds", "generate", "--climatology", "embedded",
                        "--month", "7", "--count", "3", "--seed", "5", "--store", str(store)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    listed = json.loads(subprocess.run([sys.executable, "-m", "dispersion", "winds", "list", "--store", str(store),
                                        "--month", "7", "--json"], capture_output=True, text=True,
                                       check=True).stdout)
    assert len(listed) == 3 and all(p["accepted"] for p in listed)
    png = tmp_path / "p.png"
    subprocess.run([sys.executable, "-m", "dispersion", "winds", "show", listed[0]["profile_id"], "--store",
                    str(store), "--plot", str(png)], check=True, capture_output=True)
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    bad = subprocess.run([sys.executable, "-m", "dispersion", "winds", "show", "nope", "--store", str(store)],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "no profile 'nope'" in bad.stderr and "Traceback" not in bad.stderr


def test_station_names_that_clean_to_the_same_folder(tmp_path):
    store = WindStore(tmp_path / "s")
    z = np.arange(0, 20001, 250)
    store.import_profiles([synthetic(z, station="A/B"), synthetic(z, station="A_B")])
    assert list(store.profiles(station="A/B").station) == ["A/B"]
    assert list(store.profiles(station="A_B").station) == ["A_B"]


def test_stale_staging_of_a_killed_import_is_replaced(tmp_path):
    store = WindStore(tmp_path / "s")
    p = synthetic(np.arange(0, 20001, 250))
    import hashlib
    stale = tmp_path / "s" / ".staging" / hashlib.sha256(p.profile_id.encode()).hexdigest()[:12]
    stale.mkdir(parents=True)
    (stale / "junk").write_text("half-written")
    store.import_profiles([p])
    assert len(store.profiles()) == 1 and not (tmp_path / "s" / ".staging").exists()


def test_cli_bad_arguments_exit_2(tmp_path):
    for args in (["winds", "generate", "--climatology", "embedded", "--count", "0", "--seed", "1"],
                 ["winds", "show", "x", "--store", str(tmp_path), "--plot", "/nonexistent/dir/p.png"]):
        r = subprocess.run([sys.executable, "-m", "dispersion", *args], capture_output=True, text=True)
        assert r.returncode == 2 and "Traceback" not in r.stderr

"""Wind-store throughput: importing the real soundings, and querying a 100,000-profile store.

    python benchmarks/winds_import.py [--data ../shared/wind_data] [--profiles 100000]

1. Imports every file under ``--data`` into an empty store: profiles per second and the peak
   resident memory of the process.
2. Builds a store of ``--profiles`` synthetic profiles (60 levels each, 20 stations x 12 months,
   in imports of 5,000) and times a query of one station and month against reading the whole
   level table, with the bytes each reads.
"""
import argparse
import json
import resource
import sys
import tempfile
import time
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dispersion.winds.profile import Profile  # noqa: E402
from dispersion.winds.store import WindStore, import_files  # noqa: E402


def peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def bench_import(data):
    store = WindStore(tempfile.mkdtemp())
    t0 = time.perf_counter()
    report = import_files([data], store)
    dt = time.perf_counter() - t0
    n = len(report["profiles"])
    return {"profiles_imported": n, "import_seconds": dt, "profiles_per_s": n / dt,
            "files_refused_not_soundings": sum("error" in f for f in report["files"]),
            "peak_rss_mb_after_import": peak_mb()}


def bench_query(count, batch=5000):
    root = Path(tempfile.mkdtemp())
    store = WindStore(root)
    z = np.linspace(0.0, 30000.0, 60)
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for start in range(0, count, batch):
        profiles = []
        for k in range(start, min(count, start + batch)):
            station, month = f"S{k % 20:02d}", 1 + (k // 20) % 12
            when = datetime(2000 + k // 240 // 28 % 20, month, 1 + (k // 240) % 28, 0) + timedelta(minutes=k % 240)
            profiles.append(Profile(station, when, z, rng.normal(10, 5, z.size), rng.normal(0, 5, z.size)))
        store.import_profiles(profiles)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    one = store.profiles(station="S07", month=3)
    lv = store.grid(one.profile_id, station="S07", month=3)
    t_one = time.perf_counter() - t0
    all_files = store._files("grid")
    size = lambda fs: sum(Path(f).stat().st_size for f in fs)
    return {"store_profiles": count, "build_seconds": build, "query_station_month_seconds": t_one,
            "query_profiles": len(one), "query_rows": len(lv),
            "query_bytes_on_disk": size(store._files("grid", "S07", 3)) + size(store._files("profiles", "S07", 3)),
            "store_bytes_on_disk": size(all_files) + size(store._files("profiles")) + size(store._files("levels")),
            "peak_rss_mb": peak_mb()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "wind_data"))
    ap.add_argument("--profiles", type=int, default=100_000)
    args = ap.parse_args(argv)
    out = {**bench_import(args.data), **bench_query(args.profiles)}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

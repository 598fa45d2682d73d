"""Aggregation throughput and peak memory on a large campaign.

    python benchmarks/aggregate_throughput.py RESULTS/<campaign-id>
    python benchmarks/aggregate_throughput.py --make 2000000 --results /tmp/agg-bench

The campaign is any campaign directory; ``--make N`` first runs a stability-only campaign of N
samples (the ascent scenario's two max-q conditions, on the embedded cluster). Measured: the
wall time of :func:`dispersion.aggregate.summary`, :func:`~dispersion.aggregate.ellipses`,
the zones of exclusion, :func:`~dispersion.aggregate.levels` (and
:func:`~dispersion.aggregate.availability` when the campaign flew winds), samples per
second, and this process's peak resident memory (VmHWM) against the size of the samples on disk
and in memory.
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pyarrow.parquet as pq  # noqa: E402

from dispersion.aggregate import availability, ellipses, levels, summary  # noqa: E402
from dispersion.aggregate.tables import zones  # noqa: E402


def peak_rss_mb():
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def make_campaign(n, results):
    from dispersion.campaign import run_campaign
    text = (ROOT / "scenarios" / "atlas_centaur_ascent.toml").read_text()
    text = text[:text.index("[campaign.winds]")].replace('design = "mc"', 'design = "mc"\nflythrough = false')
    path = Path(results) / "stability_only.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return run_campaign(path, samples=n, results=results, progress=False).results_path


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("campaign", nargs="?")
    ap.add_argument("--make", type=int, metavar="N")
    ap.add_argument("--results", default="/tmp/aggregate-bench")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    path = Path(args.campaign) if args.campaign else make_campaign(args.make, args.results)
    parts = sorted((path / "samples").glob("part-*.parquet"))
    rows = sum(pq.read_metadata(p).num_rows for p in parts)
    columns = len(pq.read_schema(parts[0]).names)
    start = peak_rss_mb()
    out = {"samples": rows, "columns": columns, "parts": len(parts),
           "disk_mb": sum(p.stat().st_size for p in parts) / 2**20,
           "in_memory_mb_all_columns": rows * columns * 8 / 2**20, "rss_before_mb": start}
    t = time.perf_counter()
    s = summary(path)
    out["summary_s"] = time.perf_counter() - t
    t = time.perf_counter()
    ellipses(path)
    out["ellipses_s"] = time.perf_counter() - t
    t = time.perf_counter()
    zones(path)
    out["zones_s"] = time.perf_counter() - t
    t = time.perf_counter()
    levels(path)
    out["levels_s"] = time.perf_counter() - t
    if "profile_id" in pq.read_schema(parts[0]).names:
        t = time.perf_counter()
        availability(path)
        out["availability_s"] = time.perf_counter() - t
    total = sum(v for k, v in out.items() if k.endswith("_s"))
    out.update(outputs_summarised=int(s.output.nunique()), samples_per_s=rows / total, peak_rss_mb=peak_rss_mb())
    print(json.dumps(out, indent=2) if args.json else "\n".join(f"{k:28s} {v}" for k, v in out.items()))


if __name__ == "__main__":
    main()

"""Campaign throughput on a two-worker local cluster against the single-process kernel, and memory.

    python benchmarks/campaign_throughput.py [--samples 200000] [--memory-samples 2000000] [--json]

Work per sample: stability at three flight conditions plus one fly-through
(``scenarios/atlas_centaur_ascent.toml`` with its campaign's two max-q
conditions and a third, ``maxq_soft``, the bending condition with a 10 % lower
first-mode frequency), its wind from the embedded store and a gust. Measured
in one run:

* the kernel: :func:`dispersion.campaign.chunk.chunk_table` on ``--kernel-chunks``
  chunks of the default size in this process, one core, just before and just
  after the campaign (this shared machine's speed drifts by tens of percent over
  minutes, so the two are averaged and both reported);
* the campaign: :func:`dispersion.campaign.run_campaign` of ``--samples`` on
  an embedded cluster of two single-threaded worker processes (two cores);
  parallel efficiency = campaign samples/s / (2 x kernel samples/s);
* where an efficiency below 1 comes from: utilisation = the chunk tasks' own
  time / (2 x wall time), and the workers' compute rate (samples / task time)
  against the kernel's: two processes share caches and memory bandwidth;
* scheduler overhead per chunk: (2 x wall time - the chunk tasks' own time) / chunks;
* the machine's own ceiling: a register-only compiled loop (twelve independent multiply-add
  chains, no memory traffic) in two processes at once against one alone, just before and just
  after the campaign. Perfectly parallel code cannot beat it, whatever the software;
* the host's share of each phase: the CPU time the hypervisor gave to others while this machine's
  processes wanted to run (``steal`` in ``/proc/stat``) over that time plus the time they ran;
* peak resident memory of each worker after the ``--samples`` campaign and
  after a ``--memory-samples`` one (stability at the three conditions only: a
  fly-through of that many samples would take hours here), each on a fresh
  cluster: bounded by the chunk, not by N.
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")      # the kernel on one core, as each worker runs it
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dispersion.campaign import prepare_campaign, run_campaign  # noqa: E402
from dispersion.campaign.cluster import connect  # noqa: E402
from dispersion.campaign.chunk import chunk_table, tune_allocator  # noqa: E402

THIRD = """
[[condition]]
name = "maxq_soft"
based_on = "maxq_bending"
[[condition.bending]]
name = "first"
omega = {omega}
"""


def scenario_file(directory, flythrough):
    """The ascent scenario with a third condition (module notes), written beside the original's store."""
    text = (ROOT / "scenarios" / "atlas_centaur_ascent.toml").read_text()
    import tomllib
    raw = tomllib.loads(text)
    first = next(c for c in raw["condition"] if c["name"] == "maxq_bending")["bending"][0]
    block = "".join(f"{k} = {json.dumps(v)}\n" for k, v in first.items() if k not in ("name", "omega"))
    text = text.replace('conditions = ["maxq", "maxq_bending"]', 'conditions = ["maxq", "maxq_bending", "maxq_soft"]'
                        + ("" if flythrough else "\nflythrough = false"))
    text = text.replace('store = "../wind_profiles/embedded"', f'store = "{ROOT / "wind_profiles" / "embedded"}"')
    if not flythrough:
        text = text[:text.index("[campaign.gust]")]
    path = Path(directory) / ("three_conditions.toml" if flythrough else "three_conditions_stability.toml")
    path.write_text(text + THIRD.format(omega=0.9 * first["omega"]) + block)
    return path


class HostSteal:
    """Share of wanted CPU time the hypervisor withheld between ``start`` and ``share`` (/proc/stat)."""

    def __init__(self):
        self.start()

    @staticmethod
    def _ticks():
        fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
        busy = sum(fields[:3]) + sum(fields[5:7])          # user, nice, system, irq, softirq
        return busy, fields[7]                             # steal

    def start(self):
        self.t0 = self._ticks()

    def share(self):
        (b0, s0), (b1, s1) = self.t0, self._ticks()
        return (s1 - s0) / max(1, (b1 - b0) + (s1 - s0))


def kernel_rate(scenario, chunks=8):
    """Samples per second of chunk_table in this process (after one warm-up chunk), allocator as on the workers."""
    tune_allocator()
    job, _ = prepare_campaign(scenario, samples=(chunks + 1) * 256, results=tempfile.mkdtemp())
    chunk_table(job, 0)
    t = time.perf_counter()
    n = sum(chunk_table(job, c)[0].num_rows for c in range(1, chunks + 1))
    return n / (time.perf_counter() - t)


def _register_loop(n):
    """Twelve independent multiply-add chains: arithmetic only, in registers."""
    import numba
    import numpy as np

    @numba.njit(cache=False)
    def chains(n, rate):
        s = np.ones(rate.size)
        for _ in range(n):
            for k in range(rate.size):
                s[k] = s[k] * rate[k] + 1e-7
        return s.sum()

    rate = 1.0 - 1e-7 * np.arange(1, 13)
    chains(10, rate)
    t = time.perf_counter()
    chains(n, rate)
    return time.perf_counter() - t


def host_pair_efficiency(n=600_000_000):
    """Time of the register loop alone over its time in each of two processes at once."""
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        alone = pool.submit(_register_loop, n).result()
        pair = [f.result() for f in [pool.submit(_register_loop, n) for _ in range(2)]]
    return alone / max(pair)


def campaign_run(scenario, samples, results):
    """One campaign on a fresh two-worker cluster; the result and each worker's peak RSS [MB]."""
    with connect(workers=2) as client:             # the embedded cluster itself
        res = run_campaign(scenario, samples=samples, results=results, scheduler=client.scheduler.address,
                           progress=False)
        peak = client.run(peak_rss_mb)
    return res, sorted(peak.values())


def peak_rss_mb():
    """This process's peak resident memory (VmHWM: unlike ru_maxrss, not inherited across fork and exec)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=200_000)
    ap.add_argument("--memory-samples", type=int, default=2_000_000)
    ap.add_argument("--kernel-chunks", type=int, default=24, help="chunks of the reference, before and after")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="campaign-bench-"))
    fly, stab = scenario_file(tmp, True), scenario_file(tmp, False)
    steal = HostSteal()
    before = kernel_rate(fly, args.kernel_chunks)
    steal_before = steal.share()
    ceiling_before = host_pair_efficiency()
    steal.start()
    res, peak = campaign_run(fly, args.samples, tmp / "results")
    steal_campaign = steal.share()
    ceiling_after = host_pair_efficiency()
    steal.start()
    after = kernel_rate(fly, args.kernel_chunks)
    steal_after = steal.share()
    kernel = 0.5 * (before + after)
    rate = res.samples / res.seconds
    out = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        "samples": res.samples, "chunks": -(-res.samples // 256), "status": res.status,
        "kernel_samples_per_s_one_core_before": before, "kernel_samples_per_s_one_core_after": after,
        "campaign_samples_per_s_two_workers": rate,
        "parallel_efficiency": rate / (2 * kernel), "host_pair_efficiency_register_loop_before": ceiling_before,
        "host_pair_efficiency_register_loop_after": ceiling_after,
        "host_steal_kernel_before": steal_before, "host_steal_campaign": steal_campaign,
        "host_steal_kernel_after": steal_after,
        "campaign_wall_s": res.seconds,
        "utilisation": res.compute_seconds / (2 * res.seconds),
        "worker_compute_samples_per_s": res.samples / res.compute_seconds,
        "overhead_per_chunk_s": (2 * res.seconds - res.compute_seconds) / res.computed_chunks,
        "worker_peak_rss_mb": peak,
    }
    if args.memory_samples:
        mem, mem_peak = campaign_run(stab, args.memory_samples, tmp / "results")
        out.update(memory_campaign_samples=mem.samples, memory_campaign_status=mem.status,
                   memory_campaign_chunks=mem.computed_chunks, memory_campaign_wall_s=mem.seconds,
                   memory_campaign_worker_peak_rss_mb=mem_peak,
                   client_peak_rss_mb=peak_rss_mb())
    print(json.dumps(out, indent=2) if args.json else "\n".join(f"{k:40s} {v}" for k, v in out.items()))


if __name__ == "__main__":
    main()

"""Peak resident memory of a whole ``dispersion submit``: the client and each worker, against N.

    nice -n 10 .venv/bin/python benchmarks/peak_memory.py [--samples 20000 200000 1000000] [--json]

For each N of ``--samples`` the main job runs as a subprocess, as a user runs it::

    dispersion submit scenarios/atlas_centaur_ascent.toml --samples N --results TMPDIR --quiet --workers 2

(the embedded wind store, an embedded LocalCluster of two single-threaded worker processes; the
scheduler and the two nannies live in the client's process, the workers are its children, as is
multiprocessing's resource tracker). ``TMPDIR`` is a fresh directory under ``--tmp`` (``/tmp``),
removed afterwards unless ``--keep``.

Every ``--interval`` seconds (0.2) the benchmark reads ``/proc/<pid>/status`` of the client and of
every process below it: ``VmHWM``, the kernel's high-water mark of resident memory (not inherited
across fork and exec, unlike ``ru_maxrss``), and ``VmRSS``. A process's peak is its last ``VmHWM``
read before it exited; it misses only what the process may have grown in its last 0.2 s, its
shutdown. As a cross-check the client's ``ru_maxrss`` from ``wait4`` is reported too: the maximum
of the client and of the children it reaped (the workers), so it is an upper bound of the client's.

Phases, told apart from the campaign's directory at each poll:

* ``startup``: until the manifest is written (reading the scenario, the wind window, the plan);
* ``chunks``: until every chunk's part is in ``samples/`` (the sample chunks on the workers);
* ``levels``: until the worker processes exit (the level tasks, sensitivities and zones, on the
  workers; then the cluster closes);
* ``aggregate``: until the command exits (the summary tables, read from the parts by the client).

Per phase and process: the peak in the phase, exact (the ``VmHWM`` at the phase's end) when the
high-water mark rose during the phase, else the largest ``VmRSS`` seen in it (a lower bound, to the
0.2 s of the polling). The client's ``VmRSS`` at each tenth of the chunks done shows whether it grows
with the chunks within a run. Wall time is the command's; samples/s is N over it, and over the
``chunks`` phase alone.
"""
import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "atlas_centaur_ascent.toml"
PHASES = ("startup", "chunks", "levels", "aggregate")


def cpu_model():
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def memory_mb(pid):
    """``(VmRSS, VmHWM)`` of process ``pid`` [MB], or None once it is gone (or a zombie)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    out = {}
    for line in text.splitlines():
        if line.startswith(("VmRSS:", "VmHWM:")):
            out[line[:5]] = int(line.split()[1]) / 1024
    return (out["VmRSS"], out["VmHWM"]) if len(out) == 2 else None


def descendants(pid):
    """The pids below ``pid`` (from /proc/<pid>/task/*/children), depth first."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            tasks = os.listdir(f"/proc/{p}/task")
        except OSError:
            continue
        for t in tasks:
            try:
                kids = Path(f"/proc/{p}/task/{t}/children").read_text().split()
            except OSError:
                continue
            for k in map(int, kids):
                out.append(k)
                todo.append(k)
    return out


def role(pid):
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return None
    if "resource_tracker" in cmd:
        return "resource_tracker"
    if "spawn_main" in cmd or "forkserver" in cmd:
        return "worker"
    return "other"


class Tracked:
    """One process's memory through the phases."""

    def __init__(self, pid, kind):
        self.pid, self.kind = pid, kind
        self.hwm = 0.0
        self.phase_max_rss = {}
        self.phase_end_hwm = {}
        self.alive = True

    def sample(self, phase, rss, hwm):
        self.hwm = max(self.hwm, hwm)
        self.phase_max_rss[phase] = max(self.phase_max_rss.get(phase, 0.0), rss)
        self.phase_end_hwm[phase] = self.hwm

    def phase_peaks(self):
        """Per phase, ``(peak MB, exact)``: exact when the high-water mark rose during the phase."""
        out, before = {}, 0.0
        for ph in PHASES:
            if ph not in self.phase_end_hwm:
                continue
            end = self.phase_end_hwm[ph]
            out[ph] = (round(end, 1), True) if end > before else (round(self.phase_max_rss[ph], 1), False)
            before = end
        return out


def campaign_state(results, known):
    """``(chunks planned, parts written)`` of the one campaign under ``results`` (None before its manifest)."""
    if "dir" not in known:
        dirs = [d for d in results.glob("*") if (d / "manifest.json").is_file()]
        if not dirs:
            return None, 0
        try:
            manifest = json.loads((dirs[0] / "manifest.json").read_text())
        except ValueError:                         # being replaced at this very moment
            return None, 0
        known.update(dir=dirs[0], chunks=int(manifest["chunks"]))
    try:
        parts = sum(1 for e in os.scandir(known["dir"] / "samples") if e.name.startswith("part-"))
    except OSError:
        parts = 0
    return known["chunks"], parts


def run_one(samples, args):
    tmp = Path(tempfile.mkdtemp(prefix=f"peak-memory-{samples}-", dir=args.tmp))
    results = tmp / "results"
    cmd = [sys.executable, "-m", "dispersion", "submit", str(SCENARIO), "--samples", str(samples),
           "--results", str(results), "--quiet", "--workers", str(args.workers)]
    t0 = time.monotonic()
    with open(tmp / "stdout.txt", "w") as so, open(tmp / "stderr.txt", "w") as se:   # files: a pipe could fill
        child = subprocess.Popen(cmd, cwd=ROOT, stdout=so, stderr=se)
    client = Tracked(child.pid, "client")
    procs = {child.pid: client}
    known, phase, since = {}, "startup", {"startup": 0.0}
    deciles, next_decile = [], 1
    seen_workers = False
    status = rusage = None
    while True:
        # reap first without blocking: a zombie's /proc status has no memory figures left
        pid, status, rusage = os.wait4(child.pid, os.WNOHANG)
        if pid:
            break
        now = time.monotonic() - t0
        chunks, parts = campaign_state(results, known)
        for p in descendants(child.pid):
            if p not in procs:
                kind = role(p)
                if kind is not None:
                    procs[p] = Tracked(p, kind)
        mem = {}
        for p, tr in procs.items():
            if tr.alive:
                mem[p] = memory_mb(p)
                tr.alive = mem[p] is not None
        workers_alive = any(procs[p].kind == "worker" for p, m in mem.items() if m is not None)
        seen_workers |= workers_alive
        if phase == "startup" and chunks is not None:
            phase = "chunks"
        if phase == "chunks" and parts >= chunks:
            phase = "levels"
        if phase == "levels" and seen_workers and not workers_alive:
            phase = "aggregate"
        since.setdefault(phase, now)
        for p, m in mem.items():
            if m is not None:
                procs[p].sample(phase, *m)
        if chunks and phase in ("chunks", "levels") and mem.get(child.pid):
            while next_decile <= 10 and parts >= next_decile * chunks / 10:
                deciles.append(round(mem[child.pid][0], 1))
                next_decile += 1
        time.sleep(args.interval)
    wall = time.monotonic() - t0
    out, err = (tmp / "stdout.txt").read_text(), (tmp / "stderr.txt").read_text()
    code = os.waitstatus_to_exitcode(status)
    starts = sorted(since.items(), key=lambda kv: kv[1]) + [("end", wall)]
    durations = {ph: round(t1 - t, 1) for (ph, t), (_, t1) in zip(starts, starts[1:])}
    workers = [tr for tr in procs.values() if tr.kind == "worker"]
    rec = {
        "samples": samples, "exit_code": code, "wall_s": round(wall, 1),
        "samples_per_s": round(samples / wall, 1),
        "chunks": known.get("chunks"),
        "chunk_phase_samples_per_s": round(samples / durations["chunks"], 1) if durations.get("chunks") else None,
        "phase_s": durations,
        "client_peak_rss_mb": round(client.hwm, 1),
        "client_ru_maxrss_mb_upper_bound": round(rusage.ru_maxrss / 1024, 1),
        "worker_peak_rss_mb": sorted(round(w.hwm, 1) for w in workers),
        "largest_worker_peak_rss_mb": round(max((w.hwm for w in workers), default=float("nan")), 1),
        "resource_tracker_peak_rss_mb": [round(t.hwm, 1) for t in procs.values() if t.kind == "resource_tracker"],
        "other_processes_peak_rss_mb": [round(t.hwm, 1) for t in procs.values()
                                        if t.kind == "other" and t is not client],
        "client_phase_peak_mb": {ph: {"mb": v, "exact": e} for ph, (v, e) in client.phase_peaks().items()},
        "largest_worker_phase_peak_mb": {
            ph: {"mb": max(w.phase_peaks()[ph][0] for w in workers if ph in w.phase_peaks()),
                 "exact": all(w.phase_peaks()[ph][1] for w in workers if ph in w.phase_peaks())}
            for ph in PHASES if any(ph in w.phase_peaks() for w in workers)},
        "client_rss_mb_at_each_tenth_of_chunks": deciles,
        "stdout_last_line": out.strip().splitlines()[-1] if out.strip() else "",
        "results": str(tmp),
    }
    if code != 0:
        rec["stderr_tail"] = err.strip().splitlines()[-20:]
    if not args.keep:
        shutil.rmtree(tmp, ignore_errors=True)
    return rec


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, nargs="+", default=[20_000, 200_000, 1_000_000])
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the embedded cluster")
    ap.add_argument("--interval", type=float, default=0.2, help="seconds between reads of /proc")
    ap.add_argument("--tmp", default="/tmp", help="where each run's results directory is made")
    ap.add_argument("--keep", action="store_true", help="keep each run's results directory")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    runs = []
    for n in args.samples:
        runs.append(run_one(n, args))
        if not args.json:
            r = runs[-1]
            print(f"N={n:>9,}  client {r['client_peak_rss_mb']:7.1f} MB  largest worker "
                  f"{r['largest_worker_peak_rss_mb']:7.1f} MB  wall {r['wall_s']:7.1f} s  "
                  f"{r['samples_per_s']:7.1f} samples/s  exit {r['exit_code']}", file=sys.stderr, flush=True)
    machine = f"{platform.machine()}, {os.cpu_count()} cores, {cpu_model()}, Python {platform.python_version()}"
    out = {"machine": machine,
           "command": "dispersion submit scenarios/atlas_centaur_ascent.toml --samples N --results TMPDIR --quiet "
                      f"--workers {args.workers}",
           "interval_s": args.interval, "runs": runs}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(out["machine"])
        print("| N | client peak RSS MB | largest worker peak RSS MB | wall s | samples/s |")
        print("|---|---|---|---|---|")
        for r in runs:
            print(f"| {r['samples']:,} | {r['client_peak_rss_mb']:.0f} | {r['largest_worker_peak_rss_mb']:.0f} | "
                  f"{r['wall_s']:.0f} | {r['samples_per_s']:.0f} |")
        for r in runs:
            print(f"N={r['samples']:,}: client by phase {r['client_phase_peak_mb']}; largest worker by phase "
                  f"{r['largest_worker_phase_peak_mb']}; phases {r['phase_s']} s; client RSS at each tenth of "
                  f"the chunks {r['client_rss_mb_at_each_tenth_of_chunks']}")


if __name__ == "__main__":
    main()

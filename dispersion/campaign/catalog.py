"""The campaigns of a results directory, read from their manifests (nothing else is kept).

A campaign's state is its ``manifest.json`` (written atomically by the runner, every few
seconds while it runs) and its part files; a campaign whose manifest says ``running`` but
whose submitting process is gone from this host was stopped (killed, or the machine went
down) and resumes when submitted again.
"""
import datetime
import os
import platform
from pathlib import Path

from dispersion.results import CampaignError, campaign_dir, expected_tables, part_files, read_manifest


def campaign_manifests(results):
    """Every campaign under ``results`` as (directory, manifest), oldest first; a directory whose
    manifest cannot be read is left out (``status ID`` on it says why)."""
    root = Path(results)
    if not root.is_dir():
        return []
    found = []
    for d in sorted(p for p in root.iterdir() if p.is_dir()):
        try:
            m = read_manifest(d)
        except CampaignError:
            continue
        if isinstance(m, dict) and "campaign_id" in m:
            found.append((d, m))
    return sorted(found, key=lambda dm: (dm[1].get("created") or "", dm[1]["campaign_id"]))


def find_campaign(results, campaign_id):
    """The directory of campaign ``campaign_id`` (or of the one campaign whose id starts so)."""
    exact = campaign_dir(results, campaign_id)
    if read_manifest(exact) is not None:
        return exact
    matches = [d for d, m in campaign_manifests(results) if m["campaign_id"].startswith(campaign_id)]
    if len(matches) == 1:
        return matches[0]
    if not matches:
        raise CampaignError(f"no campaign {campaign_id!r} in {Path(results).resolve()} ('dispersion list' shows them)")
    raise CampaignError(f"{campaign_id!r} names {len(matches)} campaigns: "
                        + ", ".join(d.name for d in matches[:4]) + ("..." if len(matches) > 4 else ""))


def state(manifest):
    """The campaign's status; ``stopped`` for one marked running whose process is gone from this host."""
    status = manifest.get("status", "unknown")
    pid = manifest.get("pid")
    if status in ("running", "queued") and pid and manifest.get("host") == platform.node() and not _alive(pid):
        return "stopped"
    return status


def _alive(pid):
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def campaign_row(directory, manifest):
    """One line of ``dispersion list``: id, scenario, samples, design, status, progress and times."""
    definition = manifest.get("definition", {})
    chunks = manifest.get("chunk_status") or []
    done = sum(1 for c in chunks if c == "done")
    parts = len(part_files(directory))
    return {"campaign_id": manifest["campaign_id"], "scenario": definition.get("scenario", ""),
            "scenario_file": Path(manifest.get("scenario_file", "")).name, "samples": manifest.get("total_samples"),
            "design": definition.get("design", ""), "status": state(manifest),
            "chunks": manifest.get("chunks"), "chunks_done": max(done, min(parts, manifest.get("chunks") or 0)),
            "failed": sum(1 for c in chunks if c == "failed"), "started": manifest.get("started") or "",
            "duration_s": duration_s(manifest),
            "aggregated": all((Path(directory) / f"{t}.parquet").exists() for t in expected_tables(manifest))}


def duration_s(manifest):
    """Seconds from the last start to the end (to now while it runs), or None."""
    start, end = manifest.get("started"), manifest.get("ended")
    if not start:
        return None
    t0 = datetime.datetime.fromisoformat(start)
    t1 = datetime.datetime.fromisoformat(end) if end else datetime.datetime.now(datetime.timezone.utc)
    return round((t1 - t0).total_seconds(), 1)

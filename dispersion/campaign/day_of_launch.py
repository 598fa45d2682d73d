"""Day-of-launch assessment: the dispersed vehicle flown through one freshly measured profile.

The balloon profile is imported (with the store's quality control) into a store of its own
under ``RESULTS/day-of-launch/``, and a campaign of the scenario's dispersed vehicles, with
its gusts, flies through it: the assessment is an ordinary campaign, kept with its
provenance. The launch is GO when the fraction of dispersed vehicles that meet every
criterion is at least the required probability (0.9973 by default), the rule the
availability of :func:`~dispersion.aggregate.tables.availability` applies to each measured
profile. Whether the samples also *demonstrate* it (the exact one-sided 95 % lower bound at
or above it) is reported beside: with no failure that takes ln 0.05 / ln 0.9973 = 1,108
samples.
"""
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.dataset as ds

from dispersion.aggregate.statistics import THREE_SIGMA, binomial_interval
from dispersion.aggregate.tables import criteria_columns
from dispersion.results import CampaignError
from dispersion.campaign.runner import prepare_campaign, run_prepared
from dispersion.scenario import read_scenario
from dispersion.scenario.campaign import WindWindow
from dispersion.winds.store import WindStore, import_files

#: dispersed vehicles flown through the profile by default
SAMPLES = 1000


@dataclass
class Assessment:
    """The GO / NO-GO of one profile; probabilities are of meeting each criterion."""

    decision: str
    probability_required: float
    profile: dict
    samples: int
    joint: dict
    criteria: list
    limiting: dict
    campaign_id: str
    results_path: str
    seconds: float

    def to_dict(self):
        return dataclasses.asdict(self)


def assess_profile(scenario_path, profile_file, samples=SAMPLES, results="results", probability=THREE_SIGMA,
                   workers=None, scheduler=None, progress=False):
    """Fly the scenario's dispersed vehicles through the profile in ``profile_file``.

    Returns
    -------
    Assessment
    """
    sc = read_scenario(scenario_path)
    if sc.campaign is None or not sc.campaign.flythrough:
        raise CampaignError(f"{scenario_path}: the scenario has no fly-through campaign ([ascent] and [campaign])")
    profile = import_profile(profile_file, Path(results) / "day-of-launch")
    window = WindWindow(store=profile["store"])              # this profile alone, whatever the scenario's window
    # the id names the sounding and the definition: the same assessment again is read back, another
    # (more samples, a changed scenario) runs beside it
    job, manifest = prepare_campaign(scenario_path, samples=samples, results=results, winds=window,
                                     name=lambda definition: f"go-nogo-{profile['profile_id']}-{definition[:8]}")
    res = run_prepared(job, manifest, workers=workers, scheduler=scheduler, progress=progress)
    if res.status != "complete":
        raise CampaignError(f"the assessment campaign {res.campaign_id} {res.status}: {res.failed}")
    return assessment(res, sc, profile, probability)


def import_profile(path, root):
    """Import the one profile of ``path`` into a store of its own; its id, station, time and store."""
    path = Path(path)
    if not path.is_file():
        raise CampaignError(f"{path}: no such profile file")
    scratch = WindStore(root / "incoming")
    report = import_files([path], scratch)
    bad = [f for f in report["files"] if "error" in f]
    if bad:
        raise CampaignError(f"{path}: {bad[0]['error']}")
    accepted = [p for p in report["profiles"] if p["accepted"]]
    if not accepted:
        reasons = "; ".join(p["reason"] for p in report["profiles"]) or "no profile in the file"
        raise CampaignError(f"{path}: rejected by quality control: {reasons}")
    if len(accepted) > 1:
        raise CampaignError(f"{path}: {len(accepted)} profiles in the file; give a file with the one to assess")
    p = accepted[0]
    store = WindStore(root / f"profile-{p['profile_id']}")
    if not (store.root / "imports").is_dir():                 # the same sounding again: its store is there
        import_files([path], store)
    return {"profile_id": p["profile_id"], "station": p["station"], "time_utc": str(p["time_utc"]),
            "source_file": str(path.resolve()), "store": str(store.root.resolve())}


def assessment(res, sc, profile, probability):
    """The decision from a finished assessment campaign's samples."""
    table = ds.dataset(str(res.results_path / "samples")).to_table().to_pandas()
    criteria = criteria_columns(list(table.columns))
    n = len(table)
    rows = [_criterion(table, c, n, sc) for c in criteria]
    passed = int(table.passed.sum())
    low, high = binomial_interval(passed, n)
    # one-sided 95 % (exact) lower bound: does the sample show the required probability?
    bound = float(binomial_interval(passed, n, confidence=0.90, method="clopper_pearson")[0])
    joint = {"met": passed, "samples": n, "probability": passed / n, "low": float(low), "high": float(high),
             "lower_bound_95": bound, "demonstrated": bound >= probability}
    limiting = min(rows, key=lambda r: (r["probability"], r["criterion"])) if rows else {}
    decision = "GO" if passed / n >= probability else "NO-GO"
    return Assessment(decision, probability, profile, n, joint, rows, limiting, res.campaign_id,
                      str(res.results_path), res.seconds)


def _criterion(table, column, n, sc):
    ok = table[column].to_numpy(bool)
    low, high = binomial_interval(int(ok.sum()), n)
    name = column.replace(".passed.", ".")                   # loads.q_alpha, maxq.passed, ...
    where = _altitudes(table, name.removeprefix("loads."), sc)
    failing = where[~ok] if where is not None else None
    at = None
    if where is not None and np.isfinite(where).any():
        at = float(np.nanmedian(failing if failing is not None and np.isfinite(failing).any() else where))
    return {"criterion": name, "met": int(ok.sum()), "probability": float(ok.mean()), "low": float(low),
            "high": float(high), "altitude_m": at}


def _altitudes(table, name, sc):
    """Altitude [m] of each sample's peak of criterion ``name``, where the fly-through records it."""
    if name == "q_alpha":
        return table["loads.max_q_alpha_altitude"].to_numpy(float)
    if name == "bending_moment":
        cols = [c for c in table.columns if c.startswith("loads.bending_moment_ratio.")]
        if not cols:
            return None
        ratio = table[cols].to_numpy(float)
        worst = np.argmax(np.nan_to_num(ratio, nan=-np.inf), axis=1)
        times = table[[c.replace("ratio.", "ratio_time.", 1) for c in cols]].to_numpy(float)
        t = times[np.arange(len(table)), worst]
        a = sc.ascent
        return np.interp(t, a.time, a.columns["altitude"])
    return None

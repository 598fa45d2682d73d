"""A campaign's samples summarised into tables, streamed from its Parquet parts.

Parts are read in chunk order, a group of columns at a time, so that memory is
bounded by ``memory_mb`` (one group of columns of the whole campaign) and not
by the number of columns, and the numbers never depend on how the chunks were
scheduled. Tables are written next to the samples, atomically, and are
byte-identical when the same campaign is aggregated again.
"""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from dispersion.aggregate.statistics import (
    PERCENTILES, THREE_SIGMA, binomial_interval, ellipse, moments, percentiles, samples_for_percentile,
)
from dispersion.campaign.results import CampaignError, read_manifest, write_parquet

#: columns that identify a sample rather than describe it
IDENTITY = {"sample_id", "chunk", "sweep", "profile_id", "profile_station", "profile_month"}

#: the percentile claim whose sample size the summary reports: the 99.865 % point, 95 % confidence
CLAIM = (0.99865, 0.95)


def campaign_parts(path):
    """The campaign's manifest and its part files in chunk order."""
    path = Path(path)
    manifest = read_manifest(path)
    if manifest is None:
        raise CampaignError(f"{path}: no campaign here (no manifest.json)")
    parts = sorted((path / "samples").glob("part-*.parquet"))
    if not parts:
        raise CampaignError(f"{path}: the campaign has no samples yet")
    return manifest, parts


def output_columns(schemas):
    """Numeric and boolean outputs of the parts' schemas (inputs and identities excluded), in order."""
    fields = {f.name: f for schema in schemas for f in schema}
    return [f.name for f in fields.values() if f.name not in IDENTITY and not f.name.startswith("input.")
            and (pa.types.is_floating(f.type) or pa.types.is_integer(f.type) or pa.types.is_boolean(f.type))]


def _units(part):
    return json.loads(pq.read_schema(part).metadata[b"dispersion"]).get("units", {})


def read_columns(parts, columns):
    """``columns`` of every part, concatenated in chunk order, with the sweep index.

    A column a part lacks (a mode no sample of that chunk had, in campaigns written before
    every chunk carried every mode) reads as missing values.
    """
    frames = []
    for p in parts:
        have = set(pq.read_schema(p).names)
        frame = pq.read_table(p, columns=["sweep", *[c for c in columns if c in have]]).to_pandas()
        frames.append(frame.reindex(columns=["sweep", *columns]))
    return pd.concat(frames, ignore_index=True)


def summary(path, memory_mb=128):
    """Statistics of every output of a campaign, per sweep point (``summary.parquet``'s rows).

    Returns
    -------
    pandas.DataFrame
        One row per (sweep, output): ``n`` finite samples, ``mean``, ``std``, ``min``,
        ``p0.135`` ... ``p99.865``, ``max``; where the campaign has a limit for the output,
        ``limit`` and ``limit_kind`` (``max``: exceeding fails, ``min``: falling below fails),
        the ``failures`` count (-1 without a limit) and their probability ``p_fail`` with its 95 % Wilson interval
        ``p_fail_low``, ``p_fail_high``; and ``n_required``, the samples the 99.865 % point
        needs at 95 % confidence (order statistics), with ``sufficient``.
    """
    manifest, parts = campaign_parts(path)
    outputs = output_columns(pq.read_schema(p) for p in parts)
    units = _units(parts[0])
    limits = manifest.get("limits", {})
    n_rows = sum(pq.read_metadata(p).num_rows for p in parts)
    per_group = max(1, int(memory_mb * 2**20 // (8 * max(n_rows, 1))))
    n_required = samples_for_percentile(*CLAIM)
    rows = []
    for g in range(0, len(outputs), per_group):
        cols = outputs[g:g + per_group]
        frame = read_columns(parts, cols)
        for sweep, sub in frame.groupby("sweep", sort=True):
            for col in cols:
                rows.append(_row(int(sweep), col, sub[col].to_numpy(), units.get(col, ""), limits.get(col),
                                 n_required))
    out = pd.DataFrame(rows)
    order = {c: i for i, c in enumerate(outputs)}
    return out.sort_values(["sweep", "output"], key=lambda s: s.map(order) if s.name == "output" else s,
                           kind="stable").reset_index(drop=True)


def _row(sweep, col, x, unit, limit, n_required):
    x = x.astype(float)
    n, mean, std, lo, hi = moments(x)
    row = {"sweep": sweep, "output": col, "unit": unit, "n": n, "mean": mean, "std": std, "min": lo,
           **{f"p{p:g}": v for p, v in zip(PERCENTILES, percentiles(x))}, "max": hi}
    if limit:
        kind, value = next(iter(limit.items()))
        finite = np.isfinite(x)
        fail = int(np.sum((x[finite] > value) if kind == "max" else (x[finite] < value)))
        low, high = binomial_interval(fail, n)
        row.update(limit=float(value), limit_kind=kind, failures=fail, p_fail=fail / n if n else np.nan,
                   p_fail_low=float(low), p_fail_high=float(high))
    else:
        row.update(limit=np.nan, limit_kind="", failures=-1, p_fail=np.nan, p_fail_low=np.nan, p_fail_high=np.nan)
    row.update(n_required=n_required, sufficient=n >= n_required)
    return row


def write_table(frame, path, name, doc):
    """Write ``frame`` as ``path/name`` atomically, with ``doc`` in its metadata."""
    return write_parquet(Path(path) / name, pa.Table.from_pandas(frame, preserve_index=False), doc)


def criteria_columns(columns):
    """Pass flags that make up a sample's ``passed``: each loads criterion and stability at each condition."""
    return [c for c in columns if c.startswith("loads.passed.")] + [c for c in columns if c.endswith(".stable")
                                                                    and not c.startswith("loads.")]


def availability(path, probability=THREE_SIGMA):
    """Launch availability by station and month (monograph section 4.3.3.3), per sweep point.

    A profile is *available* when the fraction of the dispersed vehicles flown through it that
    meet every criterion is at least ``probability``; availability is the fraction of the
    window's profiles that are. With K vehicles per profile that fraction moves in steps of
    1/K: below K = 1 / (1 - probability) (371 at 99.73 %) a profile is available only when
    every one of its vehicles passes.

    Returns
    -------
    pandas.DataFrame
        One row per (sweep, station, month), plus month 0 for all months of a station and
        station ``"*"`` for the whole window: ``profiles``, ``samples``,
        ``vehicles_per_profile`` (smallest), ``available_profiles``, ``availability`` with its
        95 % Wilson interval, ``joint_success`` (the fraction of all samples, winds and
        dispersions together, that pass) with its interval, and ``limiting_criterion``, the
        criterion failed by the most samples, with ``limiting_failures``.
    """
    manifest, parts = campaign_parts(path)
    schema = pq.read_schema(parts[0])
    if "profile_id" not in schema.names:
        raise CampaignError(f"{path}: the campaign flew no winds; availability needs a fly-through campaign")
    criteria = criteria_columns(schema.names)
    frame = pa.concat_tables([pq.read_table(p, columns=["sweep", "profile_id", "profile_station", "profile_month",
                                                         "passed", *criteria]) for p in parts]).to_pandas()
    rows = []
    groups = [(["sweep", "profile_station", "profile_month"], None), (["sweep", "profile_station"], 0),
              (["sweep"], 0)]
    for keys, month in groups:
        for key, sub in frame.groupby(keys, sort=True):
            key = key if isinstance(key, tuple) else (key,)
            station = key[1] if len(key) > 1 else "*"
            rows.append(_availability_row(int(key[0]), station, int(key[2]) if month is None else 0, sub, criteria,
                                          probability))
    out = pd.DataFrame(rows)
    return out.sort_values(["sweep", "station", "month"], kind="stable").reset_index(drop=True)


def _availability_row(sweep, station, month, sub, criteria, probability):
    per_profile = sub.groupby("profile_id", sort=True).passed.agg(["mean", "size"])
    available = int((per_profile["mean"] >= probability).sum())
    profiles, samples, passed = len(per_profile), len(sub), int(sub.passed.sum())
    a_low, a_high = binomial_interval(available, profiles)
    j_low, j_high = binomial_interval(passed, samples)
    fails = {c: int((~sub[c].astype(bool)).sum()) for c in criteria}
    worst = max(fails, key=lambda c: (fails[c], c)) if fails and max(fails.values()) > 0 else ""
    return {"sweep": sweep, "station": station, "month": month, "profiles": profiles, "samples": samples,
            "vehicles_per_profile": int(per_profile["size"].min()), "available_profiles": available,
            "availability": available / profiles, "availability_low": float(a_low),
            "availability_high": float(a_high), "joint_success": passed / samples,
            "joint_success_low": float(j_low), "joint_success_high": float(j_high),
            "limiting_criterion": worst, "limiting_failures": fails.get(worst, 0)}


def ellipses(path, pairs=None, probability=THREE_SIGMA, memory_mb=128):
    """99.73 % ellipses of pairs of outputs, per sweep point (``ellipses.parquet``'s rows).

    ``pairs`` of column names; by default q-alpha and engine deflection pitch against yaw, and
    for every analysed mode its closed-loop root cloud in the s-plane (real part -zeta omega
    against imaginary part omega sqrt(1 - zeta^2), from the ``frequency`` and ``damping``
    columns; written ``<condition>.<mode>.root``).
    """
    _, parts = campaign_parts(path)
    names = pq.read_schema(parts[0]).names
    if pairs is None:
        pairs = [(f"loads.{k}_pitch", f"loads.{k}_yaw") for k in ("max_q_alpha", "max_engine_deflection")
                 if f"loads.{k}_pitch" in names]
        pairs += [(c.removesuffix(".frequency") + ".root", None) for c in names if c.endswith(".frequency")]
    mode = lambda x: x.removesuffix(".root")
    needed = lambda x, y: [f"{mode(x)}.frequency", f"{mode(x)}.damping"] if y is None else [x, y]
    missing = [c for x, y in pairs for c in needed(x, y) if c not in names]
    if missing:
        raise CampaignError(f"{path}: no output column {missing[0]!r}")
    rows = []
    n_rows = sum(pq.read_metadata(p).num_rows for p in parts)
    per_group = max(1, int(memory_mb * 2**20 // (16 * max(n_rows, 1))))       # pairs of columns per read
    frames = None
    for i, (x, y) in enumerate(pairs):
        cols = needed(x, y)
        if i % per_group == 0:                 # the next group of pairs in one pass over the parts
            group = sorted({c for p in pairs[i:i + per_group] for c in needed(*p)})
            frames = read_columns(parts, group)
        frame = frames[["sweep", *cols]]
        for sweep, sub in frame.groupby("sweep", sort=True):
            if y is None:                      # a mode's root: s = -zeta w +- j w sqrt(1 - zeta^2), upper half
                w, z = sub[cols[0]].to_numpy(), sub[cols[1]].to_numpy()
                with np.errstate(invalid="ignore"):
                    a, b = -z * w, w * np.sqrt(1 - z * z)
                if not np.any(np.isfinite(b) & (z < 1)):
                    continue                   # a real root: no cloud in the upper half-plane
                keep = z < 1
                a, b = a[keep], b[keep]
                row = {"sweep": int(sweep), "x": f"{mode(x)}.real", "y": f"{mode(x)}.imag"}
            else:
                a, b = sub[x].to_numpy(), sub[y].to_numpy()
                row = {"sweep": int(sweep), "x": x, "y": y}
            rows.append({**row, **ellipse(a, b, probability)})
    return pd.DataFrame(rows)


def aggregate_campaign(path, probability=THREE_SIGMA):
    """Write a campaign's tables next to its samples; return them as pandas DataFrames by name."""
    manifest, parts = campaign_parts(path)
    tables = {"summary": summary(path), "ellipses": ellipses(path, probability=probability)}
    if "profile_id" in pq.read_schema(parts[0]).names:
        tables["availability"] = availability(path, probability)
    if manifest["definition"]["conditions"]:
        tables["rss"], tables["contributors"] = levels(path)
    meta = {"campaign_id": manifest["campaign_id"], "definition_hash": manifest["definition_hash"],
            "probability": probability}
    for name, frame in tables.items():
        write_table(frame, path, f"{name}.parquet", meta)
    return tables


def levels(path):
    """Worst case, RSS and Monte Carlo side by side for every stability output (section 4.3.3.1).

    Sensitivities come from the same batched stability kernel the campaign ran, at the nominal
    of each condition (and sweep point), by central differences (:mod:`~dispersion.aggregate.techniques`).
    The fly-through's outputs depend on the wind as much as on the vehicle, so they have no
    single nominal and are left to the Monte Carlo statistics of :func:`summary`.

    Returns
    -------
    rss : pandas.DataFrame
        Per (sweep, output): ``nominal``, ``rss_mean`` (eq 198), ``rss_std`` (eq 200),
        ``worst_low``, ``worst_high``, ``mc_mean``, ``mc_std``, ``mc_min``, ``mc_max`` and
        ``rss_over_mc`` = rss_std / mc_std.
    contributors : pandas.DataFrame
        Per (sweep, output, parameter): ``rss_share`` of the eq 200 variance and ``mc_share``,
        the squared standardised regression coefficient on the samples (with the fit's ``r2``).
    """
    from dispersion.aggregate.techniques import regression_shares, rss, sensitivities, worst_case
    from dispersion.campaign.chunk import stability_columns
    from dispersion.sampling.distributions import variates, variates_to_parameters
    from dispersion.scenario import read_scenario
    from dispersion.stability.analysis import stability_analysis

    manifest, parts = campaign_parts(path)
    sc = read_scenario(manifest["scenario_file"])
    if sc.content_hash != manifest["scenario_hash"]:
        raise CampaignError(f"{manifest['scenario_file']} changed since the campaign ran (its hash differs); "
                            "the sensitivities would not be of the campaign's vehicle")
    definition = manifest["definition"]
    sampled = [t for t in sc.tolerances if not t.is_sweep]
    rss_rows, share_rows = [], []
    for name in definition["conditions"]:
        cond = sc.condition(name)
        var = variates(sampled, cond, sc.units)
        nominal, sigma = np.array([v.nominal for v in var]), np.array([v.sigma for v in var])
        half = np.array([v.half_width for v in var])
        inputs = [f"input.{name}.{v.name}" for v in var]
        for sweep, point in enumerate(definition["sweeps"]):
            outputs = []

            def phi(x):
                p = variates_to_parameters(cond, var, x)
                p.update({k: np.full(x.shape[0], v) for k, v in point.items() if k in p})
                cols, _ = stability_columns(name, stability_analysis(cond.structure, p))
                if not outputs:
                    outputs.extend(k for k, v in cols.items() if np.asarray(v).dtype.kind == "f")
                return np.stack([cols[k] for k in outputs], axis=1)

            value, d1, d2 = sensitivities(phi, nominal, sigma)
            mean, std, shares = rss(value, d1, d2, sigma)
            low, high = worst_case(phi, nominal, half, d1)
            frame = read_columns(parts, [*inputs, *outputs])
            sub = frame[frame.sweep == sweep]
            x = sub[inputs].to_numpy(float)
            for j, out in enumerate(outputs):
                y = sub[out].to_numpy(float)
                n, mc_mean, mc_std, mc_min, mc_max = moments(y)
                rss_rows.append({"sweep": sweep, "output": out, "nominal": value[j], "rss_mean": mean[j],
                                 "rss_std": std[j], "worst_low": low[j], "worst_high": high[j], "mc_n": n,
                                 "mc_mean": mc_mean, "mc_std": mc_std, "mc_min": mc_min, "mc_max": mc_max,
                                 "rss_over_mc": std[j] / mc_std if mc_std else np.nan})
                mc_shares, r2 = regression_shares(x, y)
                share_rows += [{"sweep": sweep, "output": out, "parameter": v.name, "rss_share": shares[i, j],
                                "mc_share": mc_shares[i], "r2": r2} for i, v in enumerate(var)]
    return pd.DataFrame(rss_rows), pd.DataFrame(share_rows)

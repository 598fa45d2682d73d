"""A campaign's samples summarised into tables, streamed from its Parquet parts.

Parts are read in chunk order, a group of columns at a time, so that memory is
bounded by ``memory_mb`` (one group of columns of the whole campaign) and not
by the number of columns, and the numbers never depend on how the chunks were
scheduled. Tables are written next to the samples, atomically, and are
byte-identical when the same campaign is aggregated again.

The kernels (stability, fly-through) are imported by the functions that run them, so
that reading tables (``dispersion show``) does not wait seconds for their imports.
"""
import functools
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from dispersion.aggregate.statistics import (
    PERCENTILES, THREE_SIGMA, binomial_interval, ellipse, moments, percentiles, samples_for_percentile,
)
from dispersion.aggregate.techniques import regression_shares, rss, sensitivities, worst_case
from dispersion.campaign.catalog import expected_tables
from dispersion.campaign.results import META_KEY, CampaignError, part_files, read_manifest, write_parquet
from dispersion.scenario.ascent import STOP_TOLERANCE

#: the tables of a campaign
TABLES = ("summary", "rss", "contributors", "ellipses", "availability")

#: how a value fails its limit, by the limit's kind (the campaign manifest's ``limits``): ``below``
#: is a hard limit (a stop), reached within STOP_TOLERANCE
FAILS = {"max": np.greater, "below": lambda x, limit: x >= limit * (1.0 - STOP_TOLERANCE), "min": np.less}

#: columns that identify a sample rather than describe it
IDENTITY = {"sample_id", "chunk", "sweep", "vehicle", "profile_id", "profile_station", "profile_month",
            "profile_time_utc"}

#: the percentile claim whose sample size the summary reports: the 99.865 % point, 95 % confidence
CLAIM = (0.99865, 0.95)


def campaign_parts(path):
    """The campaign's manifest and its part files in chunk order."""
    path = Path(path)
    manifest = read_manifest(path)
    if manifest is None:
        raise CampaignError(f"{path}: no campaign here (no manifest.json)")
    parts = part_files(path)
    if not parts:
        raise CampaignError(f"{path}: the campaign has no samples yet")
    return manifest, parts


def output_columns(schemas):
    """Numeric and boolean outputs of the parts' schemas (inputs and identities excluded), in order."""
    fields = {f.name: f for schema in schemas for f in schema}
    return [f.name for f in fields.values() if f.name not in IDENTITY and not f.name.startswith("input.")
            and (pa.types.is_floating(f.type) or pa.types.is_integer(f.type) or pa.types.is_boolean(f.type))]


def sweep_points(manifest):
    """A label per sweep point, ``path=value`` (SI) joined by commas; ``""`` without sweeps."""
    return [", ".join(f"{k}={v:.6g}" for k, v in point.items()) for point in manifest["definition"]["sweeps"]]


def _units(part):
    return json.loads(pq.read_schema(part).metadata[META_KEY]).get("units", {})


def samples_dataset(parts):
    """The parts as one ``pyarrow.dataset``, fragments in chunk order, on their unified schema:
    a column a part lacks (a mode no sample of that chunk had, in campaigns written before
    every chunk carried every mode) reads as missing values."""
    return _dataset(tuple((str(p), Path(p).stat().st_mtime_ns) for p in parts))


@functools.lru_cache(maxsize=8)
def _dataset(files):
    # keyed by path and modification time: a part rewritten since is read again
    schema = pa.unify_schemas([pq.read_schema(p) for p, _ in files])
    return ds.dataset([p for p, _ in files], schema=schema, format="parquet")


def read_columns(parts, columns):
    """``columns`` of every part, with the sweep index, a pandas DataFrame in chunk order
    (the fragments are read in the order given, whatever the threads)."""
    return samples_dataset(parts).to_table(columns=["sweep", *columns]).to_pandas()


def summary(path, memory_mb=128, nominal=None):
    """Statistics of every output of a campaign, per sweep point (``summary.parquet``'s rows).

    Returns
    -------
    pandas.DataFrame
        One row per (sweep, output): the sweep ``point`` (:func:`sweep_points`), ``n`` finite
        samples and ``n_missing`` samples without a value (NaN: a margin with no crossing, a
        mode with no root), ``n_true`` for a flag (stable, a mode's ``label_ambiguous``: in
        how many samples it holds; -1 for a number) with its fraction ``p_true`` and 95 % Wilson
        interval ``p_true_low``, ``p_true_high`` (the loss-of-control row,
        ``loads.loss_of_control``, gives its probability so), ``lost_control``, the samples
        left out of a load measured on a flight because they lost control
        (:func:`controlled_flights`: such rows are over controlled flights, their ``n`` says
        how many), ``vehicles`` and ``profiles``, the
        independent vehicles and wind profiles behind the row (profiles 0 for a stability
        output, which no wind enters; with common vehicles a stability output is taken once
        per vehicle), ``note`` (why a statistic is undefined, "" otherwise), ``mean``, ``std``, ``min``,
        ``p0.135`` ... ``p99.865``, ``max``; where the campaign has a limit for the output,
        ``limit`` and ``limit_kind`` (``max``: exceeding fails, ``below``: reaching it fails, as an
        engine held at its stop does, ``min``: falling below fails),
        the ``failures`` count (-1 without a limit) and their probability ``p_fail`` with its 95 % Wilson interval
        (a margin missing because the closed loop is unstable fails; one with no crossing passes
        a ``min`` criterion; both count among the samples judged)
        ``p_fail_low``, ``p_fail_high``; and ``n_required``, the samples the 99.865 % point
        needs at 95 % confidence (order statistics), with ``sufficient``; and ``nominal``
        from ``nominal``, a mapping (sweep, output) -> the nominal vehicle's value (the
        ``rss`` table of :func:`levels` for stability outputs), NaN where it has none.
    """
    manifest, parts = campaign_parts(path)
    outputs = output_columns(pq.read_schema(p) for p in parts)
    units = _units(parts[0])
    limits = manifest.get("limits", {})
    n_rows = sum(pq.read_metadata(p).num_rows for p in parts)
    per_group = max(1, int(memory_mb * 2**20 // (8 * max(n_rows, 1))))
    n_required = samples_for_percentile(*CLAIM)
    rows = []
    names = set(samples_dataset(parts).schema.names)
    ids = [c for c in ("vehicle", "profile_id", LOST) if c in names]
    common = bool((manifest["definition"].get("winds") or {}).get("common_vehicles"))
    for g in range(0, len(outputs), per_group):
        cols = outputs[g:g + per_group]
        reasons = [f"{c}_reason" for c in cols if f"{c}_reason" in names]
        frame = read_columns(parts, list(dict.fromkeys(cols + reasons + ids)))
        for sweep, sub in frame.groupby("sweep", sort=True):
            for col in cols:
                winds = depends_on_winds(col)
                one = sub if winds or not common else sub.drop_duplicates("vehicle")
                one, lost = controlled_flights(one, col)
                why = one[f"{col}_reason"].to_numpy() if f"{col}_reason" in names else None
                rows.append(_row(int(sweep), col, one[col].to_numpy(), units.get(col, ""), limits.get(col),
                                 n_required, why, _independent(one, winds), lost))
    out = pd.DataFrame(rows)
    out.insert(1, "point", [sweep_points(manifest)[i] for i in out.sweep])
    out.insert(5, "nominal", [(nominal or {}).get((s, o), np.nan) for s, o in zip(out.sweep, out.output)])
    order = {c: i for i, c in enumerate(outputs)}
    return out.sort_values(["sweep", "output"], key=lambda s: s.map(order) if s.name == "output" else s,
                           kind="stable").reset_index(drop=True)


#: the fly-through's loss-of-control flag (:class:`~dispersion.loads.flythrough.FlyResult`)
LOST = "loads.loss_of_control"


def controlled_flights(frame, column):
    """The rows of ``frame`` a statistic of ``column`` is taken over, and how many were left out:
    a load measured on a flight (a peak, its time, a drift) only over the flights that kept
    control, since a runaway's peaks measure the runaway, not the vehicle's loads; flags (the
    loss of control itself, saturation, pass/fail) and stability outputs over every sample."""
    if LOST not in frame or not column.startswith("loads.") or column == f"{LOST}_time" \
            or frame[column].dtype == bool or frame[column].dtype == object:
        return frame, 0
    lost = frame[LOST].astype(bool).to_numpy()
    return frame[~lost], int(lost.sum())


def depends_on_winds(column):
    """Whether an output column depends on the sample's wind (the fly-through's), or on its vehicle alone."""
    return column.startswith("loads.") or column == "passed"


def _independent(frame, winds):
    """(independent vehicles, wind profiles) behind the rows of ``frame``; profiles 0 for an output
    the winds do not enter. Parts written before the ``vehicle`` column: a vehicle per row."""
    vehicles = frame["vehicle"].nunique() if "vehicle" in frame else len(frame)
    profiles = frame["profile_id"].nunique() if winds and "profile_id" in frame else 0
    return int(vehicles), int(profiles)


def _row(sweep, col, x, unit, limit, n_required, reason=None, independent=None, lost=0):
    flag = x.dtype == bool or x.dtype == object
    n_true = int(np.sum(x == True)) if flag else -1   # noqa: E712 (pandas' nullable)
    x = x.astype(float)
    n, mean, std, lo, hi = moments(x)
    vehicles, profiles = independent if independent is not None else (x.size, 0)
    p_low, p_high = binomial_interval(n_true, n) if flag else (np.nan, np.nan)
    row = {"sweep": sweep, "output": col, "unit": unit, "n": n, "n_missing": int(x.size - n), "n_true": n_true,
           "p_true": n_true / n if flag and n else np.nan, "p_true_low": float(p_low), "p_true_high": float(p_high),
           "lost_control": lost, "vehicles": vehicles, "profiles": profiles,
           "note": "" if vehicles > 1 else "one independent vehicle: spread, percentiles and RSS undefined",
           "mean": mean, "std": std, "min": lo,
           **{f"p{p:g}": v for p, v in zip(PERCENTILES, percentiles(x) if vehicles > 1 else [np.nan] * len(PERCENTILES))},
           "max": hi}
    if limit:
        kind, value = next(iter(limit.items()))
        finite = np.isfinite(x)
        fail = int(np.sum(FAILS[kind](x[finite], value)))
        judged = n
        if reason is not None:        # a missing margin counts by what it means (MARGIN_REASONS)
            unstable = int(np.sum(reason == "unstable"))
            unlimited = int(np.sum(reason == "no_crossing")) if kind == "min" else 0
            fail, judged = fail + unstable, judged + unstable + unlimited
        low, high = binomial_interval(fail, judged)
        row.update(limit=float(value), limit_kind=kind, failures=fail, p_fail=fail / judged if judged else np.nan,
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
        station ``"*"`` for the whole window: the sweep ``point`` (so that a campaign sweeping
        a load-relief gain gives the availability with and without it, on the same winds and
        vehicles), ``profiles``, ``samples``,
        ``vehicles_per_profile`` (smallest), ``vehicles`` (distinct: fewer than ``samples`` with
        common vehicles), ``available_profiles``, ``availability`` with its
        95 % Wilson interval, ``joint_success`` (the fraction of all samples, winds and
        dispersions together, that pass) with its interval, ``limiting_criterion``, the
        criterion failed by the most samples, with ``limiting_failures``, and the samples that
        lost control (``loss_of_control``: NO-GO samples, the ``control`` criterion) with their
        fraction ``p_loss_of_control`` and its interval.
    """
    manifest, parts = campaign_parts(path)
    schema = pq.read_schema(parts[0])
    if "profile_id" not in schema.names:
        raise CampaignError(f"{path}: the campaign flew no winds; availability needs a fly-through campaign")
    criteria = criteria_columns(schema.names)
    ids = [c for c in ("vehicle", LOST) if c in schema.names]
    frame = read_columns(parts, ["profile_id", "profile_station", "profile_month", "passed", *criteria, *ids])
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
    out.insert(1, "point", [sweep_points(manifest)[i] for i in out.sweep])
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
            "vehicles_per_profile": int(per_profile["size"].min()),
            "vehicles": int(sub["vehicle"].nunique()) if "vehicle" in sub else samples, "available_profiles": available,
            "availability": available / profiles, "availability_low": float(a_low),
            "availability_high": float(a_high), "joint_success": passed / samples,
            "joint_success_low": float(j_low), "joint_success_high": float(j_high),
            "limiting_criterion": worst, "limiting_failures": fails.get(worst, 0), **_loss_of_control(sub)}


def _loss_of_control(sub):
    """The samples of ``sub`` that lost control, their fraction and its 95 % Wilson interval."""
    lost = int(sub[LOST].astype(bool).sum()) if LOST in sub else 0
    low, high = binomial_interval(lost, len(sub))
    return {"loss_of_control": lost, "p_loss_of_control": lost / len(sub), "p_loss_of_control_low": float(low),
            "p_loss_of_control_high": float(high)}


def root_points(frequency, damping):
    """The upper-half-plane roots s = -zeta w + j w sqrt(1 - zeta^2) of the samples whose root is
    oscillatory (|zeta| < 1): real and imaginary parts."""
    w, z = np.asarray(frequency, float), np.asarray(damping, float)
    keep = np.abs(z) < 1
    return -z[keep] * w[keep], w[keep] * np.sqrt(1 - z[keep] ** 2)


def ellipses(path, pairs=None, probability=THREE_SIGMA, memory_mb=128):
    """99.73 % ellipses of pairs of outputs, per sweep point (``ellipses.parquet``'s rows).

    ``pairs`` of column names; by default q-alpha and engine deflection pitch against yaw, and
    for every analysed mode its closed-loop root cloud in the s-plane (real part -zeta omega
    against imaginary part omega sqrt(1 - zeta^2), from the ``frequency`` and ``damping``
    columns; written ``<condition>.<mode>.root``).

    Returns
    -------
    pandas.DataFrame
        One row per (sweep, pair): ``kind`` (``outputs`` or ``roots``), ``x``, ``y`` and the
        ellipse's ``centre_x``, ``centre_y``, ``semi_major``, ``semi_minor``, ``angle_deg`` (of
        the major axis from x), ``scale`` (3.44 at 99.73 %), ``n`` and ``coverage``, and the
        independent ``vehicles`` and ``profiles`` behind it and the ``lost_control`` samples
        left out of a pair of loads (as in :func:`summary`).
    """
    manifest, parts = campaign_parts(path)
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
    ids = [c for c in ("vehicle", "profile_id", LOST) if c in names]
    common = bool((manifest["definition"].get("winds") or {}).get("common_vehicles"))
    frames = None
    for i, (x, y) in enumerate(pairs):
        cols = needed(x, y)
        if i % per_group == 0:                 # the next group of pairs in one pass over the parts
            group = sorted({c for p in pairs[i:i + per_group] for c in needed(*p)})
            frames = read_columns(parts, list(dict.fromkeys(group + ids)))
        winds = y is not None and depends_on_winds(x)
        frame = frames[list(dict.fromkeys(["sweep", *cols, *ids]))]
        for sweep, sub in frame.groupby("sweep", sort=True):
            sub = sub if winds or not common else sub.drop_duplicates("vehicle")
            sub, lost = controlled_flights(sub, x) if y is not None else (sub, 0)
            vehicles, profiles = _independent(sub, winds)
            if y is None:
                a, b = root_points(sub[cols[0]].to_numpy(), sub[cols[1]].to_numpy())
                if not a.size:
                    continue                   # a real root: no cloud in the upper half-plane
                row = {"sweep": int(sweep), "kind": "roots", "x": f"{mode(x)}.real", "y": f"{mode(x)}.imag"}
            else:
                a, b = sub[x].to_numpy(), sub[y].to_numpy()
                row = {"sweep": int(sweep), "kind": "outputs", "x": x, "y": y}
            rows.append({**row, **ellipse(a, b, probability), "vehicles": vehicles, "profiles": profiles,
                         "lost_control": lost})
    return pd.DataFrame(rows)


#: samples of a sweep point the zones of exclusion are built from (the first, in chunk order):
#: their standard deviations to 0.2 % (1/sqrt(2N)), at a fraction of the cost of millions
ZONE_SAMPLES = 100_000


def zones(path, probability=THREE_SIGMA, max_samples=ZONE_SAMPLES, scenario=None):
    """Each analysed mode's zone of exclusion from the samples, beside eq 97's (section 4.3.3.3).

    For every condition, sweep point and mode with a complex nominal closed-loop root ``s_bar``, the
    samples' exact ``ln GH(s_bar) - ln GH_nominal(s_bar)`` in (gain dB, phase deg) and their
    99.73 % ellipse, beside the analytic ellipse of eq 89's linearisation (:mod:`~dispersion.aggregate.zones`),
    from the first ``max_samples`` samples of the sweep point in chunk order; ``scenario`` as
    in :func:`levels`.

    Returns
    -------
    pandas.DataFrame
        ``ellipses.parquet``'s rows of kind ``zone``: x ``<condition>.<mode>.gain_db``,
        y ``<condition>.<mode>.phase_deg``, the Monte Carlo ellipse's columns, and
        ``root_real``, ``root_imag``, ``analytic_sigma_x``, ``analytic_sigma_y``,
        ``analytic_correlation``, ``analytic_semi_major``, ``analytic_semi_minor``,
        ``analytic_angle_deg`` and ``analytic_coverage`` (the fraction of the samples inside
        eq 97's ellipse); and both ellipses in eq 103's form, ``a d^2 + b d phi + c phi^2 = 1``
        (d [dB], phi [deg]) with eq 94's rotation gamma of the principal axes in the (u nepers,
        v rad) plane, as ``dispersion analyze`` gives them
        (:func:`~dispersion.aggregate.zones.eq103_ellipse`): ``ellipse_a``, ``ellipse_b``,
        ``ellipse_c`` and ``gamma_deg`` of the Monte Carlo zone, about its centre
        (``centre_x``, ``centre_y``), and ``analytic_ellipse_a`` ... ``analytic_gamma_deg`` of
        eq 97's, about the nominal.
    """

    from dispersion.aggregate.zones import EQ103_COLUMNS, compare_zones, zone_coordinates
    from dispersion.sampling.distributions import variates_to_parameters
    from dispersion.sampling.plan import sampled_variates
    from dispersion.stability.analysis import stability_analysis, statistical_zone

    manifest, parts = campaign_parts(path)
    sc = scenario or campaign_scenario(manifest)
    definition = manifest["definition"]
    rows = []
    for name in definition["conditions"]:
        cond = sc.condition(name)
        var = sampled_variates(sc, name)
        inputs = [f"input.{name}.{v.name}" for v in var]
        for sweep, point in enumerate(definition["sweeps"]):
            nominal = stability_analysis(cond.structure, variates_to_parameters(
                cond, var, np.array([[v.nominal for v in var]]), fixed=point))
            modes = {m: complex(nominal.roots.mode(m)[0]) for m in dict.fromkeys(nominal.roots.names)}
            modes = {m: r for m, r in modes.items() if np.isfinite(r) and r.imag > 0}   # oscillatory: a real
            # root's GH(s_bar) stays real, its zone has no phase extent
            if not modes or not var:
                continue
            roots = list(modes.values())
            uv, taken = [], 0
            for fragment in samples_dataset(parts).get_fragments():      # a part at a time: bounded memory
                if taken >= max_samples:
                    break
                t = fragment.to_table(columns=inputs, filter=ds.field("sweep") == sweep).to_pandas()
                values = t.to_numpy(float)[:max_samples - taken]
                if len(values):
                    uv.append(zone_coordinates(cond, var, values, roots, point))
                    taken += len(values)
            if not uv:
                continue
            u, v = np.concatenate([a for a, _ in uv]), np.concatenate([b for _, b in uv])
            for k, (mode, root) in enumerate(modes.items()):
                zone = statistical_zone(cond, var, mode, sc.correlations, root=root, fixed=point)
                z = compare_zones(u[:, k], v[:, k], zone, probability)
                rows.append({"sweep": sweep, "kind": "zone", "x": f"{name}.{mode}.gain_db",
                             "y": f"{name}.{mode}.phase_deg", **ellipse(u[:, k], v[:, k], probability),
                             "root_real": z["root_real"], "root_imag": z["root_imag"],
                             "analytic_sigma_x": z["analytic_sigma_db"], "analytic_sigma_y": z["analytic_sigma_deg"],
                             "analytic_correlation": z["analytic_correlation"],
                             "analytic_semi_major": z["analytic_semi_major"],
                             "analytic_semi_minor": z["analytic_semi_minor"],
                             "analytic_angle_deg": z["analytic_angle_deg"],
                             "analytic_coverage": z["analytic_coverage"],
                             **{k: z[f"mc_{k}"] for k in EQ103_COLUMNS},
                             **{f"analytic_{k}": z[f"analytic_{k}"] for k in EQ103_COLUMNS}})
    return pd.DataFrame(rows)


def campaign_scenario(manifest):
    """The campaign's scenario, read again from its file and refused if it changed since."""
    from dispersion.scenario import read_scenario


    sc = read_scenario(manifest["scenario_file"])
    if sc.content_hash != manifest["scenario_hash"]:
        raise CampaignError(f"{manifest['scenario_file']} changed since the campaign ran (its hash differs); "
                            "the sensitivities would not be of the campaign's vehicle")
    return sc


#: the steps of :func:`aggregate_campaign`, for progress
AGGREGATION_STEPS = ("levels", "summary", "ellipses", "zones", "availability", "writing")


def aggregate_campaign(path, probability=THREE_SIGMA, progress=None):
    """Write a campaign's tables next to its samples; return them as pandas DataFrames by name.

    ``progress``, if given, is called with the name of each step (:data:`AGGREGATION_STEPS`) as it starts.
    """
    step = progress or (lambda name: None)
    manifest, parts = campaign_parts(path)
    definition = manifest["definition"]
    tables, nominal = {}, {}
    sc = campaign_scenario(manifest) if definition["conditions"] or definition["flythrough"] else None
    step("levels")
    if sc is not None:
        tables["rss"], tables["contributors"] = levels(path, scenario=sc)
        stab = tables["rss"][tables["rss"].profile_id == ""]
        nominal = dict(zip(zip(stab.sweep, stab.output), stab.nominal))
    step("summary")
    tables["summary"] = summary(path, nominal=nominal)
    step("ellipses")
    tables["ellipses"] = ellipses(path, probability=probability)
    step("zones")
    if definition["conditions"]:
        tables["ellipses"] = pd.concat([tables["ellipses"], zones(path, probability, scenario=sc)],
                                       ignore_index=True)
    step("availability")
    if "profile_id" in pq.read_schema(parts[0]).names:
        tables["availability"] = availability(path, probability)
    step("writing")
    meta = table_meta(manifest, parts, probability)
    for name, frame in tables.items():
        write_table(frame, path, f"{name}.parquet", meta)
    for name in set(TABLES) - set(tables):           # a table an earlier aggregation left, now not made
        (Path(path) / f"{name}.parquet").unlink(missing_ok=True)
    return tables


def table_meta(manifest, parts, probability):
    """What produced a table: the campaign and its definition, scenario hash, seed, package
    version, wind-store snapshot, the samples read (parts and rows) against those planned
    (:func:`completeness`), and the probability of its ellipses and availability."""
    keys = ("campaign_id", "definition_hash", "scenario_hash", "seed", "package_version", "wind_store_snapshot")
    done = completeness(manifest, parts)
    return {**{k: manifest.get(k) for k in keys}, "parts": len(parts), "samples": done["samples"],
            "samples_planned": done["planned"], "samples_missing": done["missing"], "partial": done["partial"],
            "probability": probability}


def completeness(manifest, parts):
    """How much of a campaign its tables stand on: ``samples`` read, ``planned``, ``missing``,
    ``partial`` (some planned sample has no row: a stopped or partly failed campaign) and
    ``label``, which ``show``, ``compare`` and the report print."""
    rows = sum(pq.read_metadata(p).num_rows for p in parts)
    planned = int(manifest.get("total_samples") or rows)
    missing = max(planned - rows, 0)
    label = f"{rows} samples" if not missing else f"PARTIAL: {rows} of {planned} samples, {missing} missing"
    return {"samples": rows, "planned": planned, "missing": missing, "partial": missing > 0, "label": label}


def campaign_tables(path, probability=None):
    """The campaign's tables by name, read from their Parquet files; aggregated first (at
    ``probability``, by default the one they had, else 0.9973) when one is missing or was
    written from other samples, or at another ``probability`` when one is given."""
    manifest, parts = campaign_parts(path)
    files = {p.stem: p for p in Path(path).glob("*.parquet")}
    metas = [json.loads(pq.read_schema(p).metadata[META_KEY]) for p in files.values()]
    stored = metas[0].get("probability") if metas else None
    want = probability if probability is not None else (stored if stored is not None else THREE_SIGMA)
    current = table_meta(manifest, parts, want)
    if expected_tables(manifest) <= set(files) and all(m == current for m in metas):
        return {name: pq.read_table(p).to_pandas() for name, p in sorted(files.items())}
    return aggregate_campaign(path, want)


#: the reference winds of the fly-through's levels: these percentiles of the profiles' mean q-alpha
REFERENCE_PERCENTILES = (50.0, 95.0)


def levels(path, reference=REFERENCE_PERCENTILES, profiles=None, scenario=None):
    """Worst case, RSS and Monte Carlo side by side for every output (section 4.3.3.1).

    Sensitivities come from the kernels the campaign ran, at the nominal of each condition and
    sweep point, by central differences (:mod:`~dispersion.aggregate.techniques`), over the
    vehicle's tolerances. Stability outputs depend on the vehicle alone. The fly-through's
    depend on the wind as much, so they are taken through reference profiles: ``profiles``
    (ids), or the campaign's profiles at the ``reference`` percentiles of the profiles' mean
    q-alpha over their controlled flights (by default the median and the 95 % wind). The reference fly-throughs carry no discrete gust: the
    gust belongs to the wind, and where the campaign drew gusts the Monte Carlo spread through
    the profile includes theirs (``mc_gusts``), so that ``rss_over_mc`` is then below one.
    Peak times and altitudes are left out: they jump from one peak to another. ``scenario``:
    the campaign's, when the caller has read it already (:func:`campaign_scenario`).

    Returns
    -------
    rss : pandas.DataFrame
        Per (sweep, output, profile_id; ``""`` for stability): ``nominal``, ``rss_mean``
        (eq 198), ``rss_std`` (eq 200), ``rss_lost_control`` (how many of the 2n + 1
        sensitivity runs lost control: the RSS is then NaN, not a difference across a runaway),
        ``worst_low``, ``worst_high`` (NaN where that corner's run lost control, said by
        ``worst_low_lost_control``, ``worst_high_lost_control``), the Monte Carlo ``mc_n``,
        ``mc_mean``, ``mc_std``, ``mc_min``, ``mc_max`` (of the controlled flights through the
        profile for the fly-through; ``mc_lost_control`` left out), ``mc_gusts`` and
        ``rss_over_mc`` = rss_std / mc_std.
    contributors : pandas.DataFrame
        Per (sweep, output, profile_id, parameter): ``rss_share`` of the eq 200 variance and
        ``mc_share``, the squared standardised regression coefficient on the samples (with the
        fit's ``r2``).
    """

    from dispersion.loads.flythrough import in_plane_winds
    from dispersion.sampling.distributions import nominal_parameters
    from dispersion.sampling.plan import sampled_variates

    manifest, parts = campaign_parts(path)
    sc = scenario or campaign_scenario(manifest)
    definition = manifest["definition"]
    rss_rows, share_rows = [], []
    names = pq.read_schema(parts[0]).names
    flown = "profile_id" in names
    gusts = any(c.startswith("input.gust.") for c in names)
    for name in definition["conditions"]:
        var = sampled_variates(sc, name)
        for sweep, point in enumerate(definition["sweeps"]):
            phi = _outputs(lambda p: _stability_outputs(sc, name, p, nominal_parameters(sc.condition(name), var, point)),
                           sc.condition(name), var, point)
            _level_rows(phi, var, sc.correlations, name, sweep, "", parts, False, rss_rows, share_rows)
    if flown:
        a = sc.ascent
        var = sampled_variates(sc, a.condition)
        store = _campaign_store(manifest)
        qa = read_columns(parts, ["profile_id", "profile_station", "profile_month", "loads.max_q_alpha"])
        where = dict(zip(qa.profile_id, zip(qa.profile_station, qa.profile_month.astype(int))))
        qa = controlled_flights(qa.join(read_columns(parts, [LOST])[[LOST]]) if LOST in names else qa,
                                "loads.max_q_alpha")[0]
        for sweep, point in enumerate(definition["sweeps"]):
            for pid in profiles or reference_winds(qa[qa.sweep == sweep], reference):
                z, u, v = store.grid_arrays([pid], partitions={where[pid]} if pid in where else None)
                winds = in_plane_winds(z, u, v, a.azimuth_deg)
                phi = _outputs(lambda p: _flythrough_outputs(sc, p, winds), sc.condition(a.condition), var, point)
                _level_rows(phi, var, sc.correlations, a.condition, sweep, pid, parts, gusts, rss_rows,
                            share_rows)
    return pd.DataFrame(rss_rows), pd.DataFrame(share_rows)


def reference_winds(frame, percentiles_):
    """The profiles at ``percentiles_`` of their mean q-alpha over their samples (``frame``:
    ``profile_id`` and ``loads.max_q_alpha`` of a sweep point), the lower order statistic so
    that each is a profile of the campaign, without repeats."""
    mean = frame.groupby("profile_id", sort=True)["loads.max_q_alpha"].mean()
    ranked = mean.sort_values(kind="stable")
    if ranked.empty:                        # the sweep point has no samples yet
        return []
    picks = [ranked.index[int(np.floor(p / 100 * (len(ranked) - 1)))] for p in percentiles_]
    return list(dict.fromkeys(picks))


def _campaign_store(manifest):
    from dispersion.winds.store import WindStore

    root = manifest.get("wind_store")
    if not root or not (Path(root) / "imports").is_dir():
        raise CampaignError(f"the campaign's wind store {root} is gone; the reference fly-throughs need its profiles")
    return WindStore(root)


def _outputs(columns, condition, var, point):
    """phi(x) for the techniques: variate values (m, n) -> the float outputs of ``columns`` (m, k),
    in the order of the first call (``phi.outputs``); ``phi.lost``: which runs of the last call
    lost control (all False for stability outputs)."""
    from dispersion.sampling.distributions import variates_to_parameters


    def phi(x):
        cols = columns(variates_to_parameters(condition, var, x, fixed=point))
        if not phi.outputs:
            phi.outputs.extend(k for k, v in cols.items() if np.asarray(v).dtype.kind == "f")
        phi.lost = np.asarray(cols.get(LOST, np.zeros(len(x), bool)), bool)
        return np.stack([cols[k] for k in phi.outputs], axis=1)

    phi.outputs = []
    phi.lost = None         # the last call's runs that lost control
    return phi


def _stability_outputs(sc, name, p, nominal):
    from dispersion.campaign.chunk import stability_columns
    from dispersion.stability.analysis import stability_analysis
    from dispersion.stability.zone import zone_of_exclusion

    return stability_columns(name, stability_analysis(sc.condition(name).structure, p, zone=zone_of_exclusion(sc.criteria),
                                                      nominal=nominal, zone_tolerance=sc.campaign.zone_tolerance))[0]


def _flythrough_outputs(sc, p, winds):
    from dispersion.campaign.chunk import flythrough_columns

    m = next(iter(p.values())).shape[0]
    cols, _ = flythrough_columns(sc, p, winds.take(np.zeros(m, np.int64)))
    return {k: v for k, v in cols.items() if "_time" not in k and "_altitude" not in k}


def _float_columns(table):
    """A pyarrow table's columns as one (rows, columns) float array, missing values NaN."""
    out = np.empty((table.num_rows, table.num_columns))
    for j, col in enumerate(table.columns):
        out[:, j] = col.to_numpy(zero_copy_only=False).astype(float)
    return out


def _level_rows(phi, var, correlations, name, sweep, pid, parts, gusts, rss_rows, share_rows, memory_mb=128):
    """The three levels of phi's outputs beside the campaign's samples (through profile ``pid``, if
    any), the samples' outputs read a group at a time within ``memory_mb``."""
    from dispersion.sampling.distributions import covariance

    nominal, sigma = np.array([v.nominal for v in var]), np.array([v.sigma for v in var])
    half = np.array([v.half_width for v in var])
    value, d1, d2 = sensitivities(phi, nominal, sigma)
    rss_lost = int(phi.lost.sum())
    mean, std, shares = rss(value, d1, d2, sigma, covariance(var, correlations) if correlations else None)
    if rss_lost:                # a difference across a runaway measures the runaway: no RSS
        mean, std, shares = np.full_like(mean, np.nan), np.full_like(std, np.nan), np.full_like(shares, np.nan)
    low, high = worst_case(phi, nominal, half, d1)
    k = len(phi.outputs)
    low_lost, high_lost = phi.lost[:k], phi.lost[k:]
    low, high = np.where(low_lost, np.nan, low), np.where(high_lost, np.nan, high)
    where = (ds.field("sweep") == sweep) & ((ds.field("profile_id") == pid) if pid else True)
    dataset = samples_dataset(parts)
    mc_lost = 0
    if pid and LOST in dataset.schema.names:         # the Monte Carlo side over the controlled flights too
        mc_lost = dataset.count_rows(filter=where & (ds.field(LOST) == True))  # noqa: E712 (an expression)
        where = where & (ds.field(LOST) == False)  # noqa: E712
    x = _float_columns(dataset.to_table(columns=[f"input.{name}.{v.name}" for v in var], filter=where))
    per_group = max(1, int(memory_mb * 2**20 // (8 * max(len(x), 1))))
    for g in range(0, len(phi.outputs), per_group):
        group = _float_columns(dataset.to_table(columns=phi.outputs[g:g + per_group], filter=where))
        for j, out in enumerate(phi.outputs[g:g + per_group], start=g):
            y = group[:, j - g]
            n, mc_mean, mc_std, mc_min, mc_max = moments(y)
            rss_rows.append({"sweep": sweep, "output": out, "profile_id": pid, "nominal": value[j],
                             "rss_mean": mean[j], "rss_std": std[j], "rss_lost_control": rss_lost,
                             "worst_low": low[j], "worst_high": high[j], "worst_low_lost_control": bool(low_lost[j]),
                             "worst_high_lost_control": bool(high_lost[j]),
                             "mc_n": n, "mc_mean": mc_mean, "mc_std": mc_std, "mc_min": mc_min, "mc_max": mc_max,
                             "mc_lost_control": mc_lost,
                             "mc_gusts": gusts, "rss_over_mc": std[j] / mc_std if mc_std else np.nan})
            mc_shares, r2 = regression_shares(x, y)
            share_rows += [{"sweep": sweep, "output": out, "profile_id": pid, "parameter": v.name,
                            "rss_share": shares[i, j], "mc_share": mc_shares[i], "r2": r2}
                           for i, v in enumerate(var)]

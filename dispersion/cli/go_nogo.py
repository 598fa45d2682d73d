"""``dispersion go-nogo SCENARIO --profile FILE``: the day-of-launch assessment of one sounding."""

from dispersion.cli.options import cluster_options, results_option
from dispersion.cli.output import console, write_json


def register(sub):
    p = sub.add_parser("go-nogo", help="day-of-launch GO / NO-GO from a freshly measured wind profile",
                       description="Fly the scenario's dispersed vehicles (with its gusts) through one measured "
                                   "profile (any supported format) and print GO or NO-GO, the probability of "
                                   "meeting each criterion with its 95 % interval, and the limiting criterion "
                                   "with the altitude where it peaks. Exit status 0: GO; 1: NO-GO or a failed run.")
    p.add_argument("scenario", help="scenario TOML file with [ascent] and [campaign]")
    p.add_argument("--profile", required=True, metavar="FILE", help="the measured profile")
    # defaults from dispersion.campaign.day_of_launch, resolved in run: it is slow to import
    p.add_argument("--samples", type=int, metavar="N", help="dispersed vehicles (default 1000)")
    p.add_argument("--probability", type=float, metavar="P",
                   help="fraction of the dispersed vehicles that must meet every criterion (default 0.9973)")
    cluster_options(p)
    results_option(p)
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--json", action="store_true", help="print the assessment as JSON")
    p.set_defaults(run=run)


def run(args):
    from dispersion.aggregate.statistics import THREE_SIGMA
    from dispersion.campaign.day_of_launch import SAMPLES, assess_profile
    from dispersion.errors import DispersionError

    probability = THREE_SIGMA if args.probability is None else args.probability
    if not 0 < probability < 1:
        raise DispersionError(f"--probability must be between 0 and 1, got {probability}")
    a = assess_profile(args.scenario, args.profile, samples=SAMPLES if args.samples is None else args.samples, results=args.results,
                       probability=probability, workers=args.workers, scheduler=args.scheduler,
                       progress=not args.quiet)
    if args.json:
        write_json(a.to_dict())
    else:
        print_assessment(a)
    return 0 if a.decision == "GO" else 1


def print_assessment(a):
    from rich.table import Table

    con = console()
    p, j = a.profile, a.joint
    style = "bold green" if a.decision == "GO" else "bold red"
    con.print(f"[{style}]{a.decision}[/{style}]  profile {p['profile_id']} ({p['station']}, {p['time_utc']}), "
              f"{a.samples} dispersed vehicles with gusts, {a.seconds:.1f} s")
    con.print(f"P(every criterion met) = {j['probability']:.4f}  95 % [{j['low']:.4f}, {j['high']:.4f}]  "
              f"({j['met']}/{j['samples']}; GO needs >= {a.probability_required:g})")
    con.print(f"one-sided 95 % lower bound {j['lower_bound_95']:.4f}: "
              f"{'demonstrated' if j['demonstrated'] else 'not demonstrated'} at 95 % confidence")
    t = Table("criterion", "P(met)", "95 % interval", "at altitude", box=None, pad_edge=False)
    for r in a.criteria:
        alt = "-" if r["altitude_m"] is None else f"{r['altitude_m'] / 1000:.1f} km"
        t.add_row(r["criterion"], f"{r['probability']:.4f}", f"[{r['low']:.4f}, {r['high']:.4f}]", alt)
    con.print(t)
    lim = a.limiting
    if lim:
        where = "" if lim["altitude_m"] is None else f", peaking at {lim['altitude_m'] / 1000:.1f} km"
        con.print(f"limiting: {lim['criterion']} ({lim['met']}/{a.samples} met{where})")
    con.print(f"campaign {a.campaign_id} in {a.results_path}")

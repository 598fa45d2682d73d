"""``dispersion nightly CONFIG``: the nightly dispersion job (see :mod:`dispersion.campaign.nightly`)."""
import json
import sys


def register(sub):
    p = sub.add_parser("nightly", help="the nightly dispersion job: import, run, aggregate, compare, alert",
                       description="Import new soundings from the inbox folders, bring every configured campaign "
                                   "up to date (computing only new profiles), aggregate, write a dated summary, "
                                   "append to the history table and compare with the previous night. Exit status "
                                   "1 when a threshold is crossed or a run failed; a second run while one holds "
                                   "the lock says so and exits with 0.")
    p.add_argument("config", help="nightly configuration (TOML)")
    p.add_argument("--date", help="the night's date, YYYY-MM-DD (default: today, UTC)")
    p.add_argument("--workers", type=int, metavar="W", help="worker processes of the embedded cluster")
    p.add_argument("--scheduler", metavar="ADDR", help="a running dask cluster instead of the embedded one")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--json", action="store_true", help="print the night's summary as JSON")
    p.set_defaults(run=run)


def run(args):
    import datetime

    from dispersion.campaign.nightly import NightlyLocked, read_config, run_nightly, summary_text
    from dispersion.errors import DispersionError

    config = read_config(args.config)
    if args.date is not None:
        try:
            datetime.date.fromisoformat(args.date)
        except ValueError:
            raise DispersionError(f"--date {args.date!r}: expected YYYY-MM-DD") from None
    try:
        night = run_nightly(config, args.date, args.workers, args.scheduler, quiet=args.quiet)
    except NightlyLocked as e:
        print(f"dispersion nightly: {e}", file=sys.stderr)
        return 0
    if args.json:
        json.dump(night, sys.stdout, indent=1, default=str)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(summary_text(night))
    return 1 if night["alerts"] else 0

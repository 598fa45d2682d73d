"""``dispersion`` command: parse flags, call the library, report errors on one line.

Exit status: 0 success, 1 a failed run, 2 bad usage or bad input (one-line
message, no traceback unless ``--debug``).
"""
import argparse
import sys

from dispersion import __version__
from dispersion.errors import DispersionError


def build_parser():
    from dispersion.cli import analyze, campaigns, fly, go_nogo, nightly, submit, winds

    parser = argparse.ArgumentParser(
        prog="dispersion",
        description="Monte Carlo dispersion and launch-availability analysis for launch-vehicle flight control.")
    parser.add_argument("--version", action="version", version=f"dispersion {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks for errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    analyze.register(sub)
    fly.register(sub)
    submit.register(sub)
    campaigns.register(sub)
    go_nogo.register(sub)
    nightly.register(sub)
    winds.register(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args) or 0
    except DispersionError as e:
        if args.debug:
            raise
        print(f"dispersion: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dispersion: interrupted", file=sys.stderr)
        return 1
    except BrokenPipeError:                      # output piped into head and closed
        sys.stderr.close()
        return 0
    except Exception as e:                       # a bug: still one line, the traceback on request
        if args.debug:
            raise
        print(f"dispersion: internal error: {type(e).__name__}: {e} (--debug shows where)", file=sys.stderr)
        return 1

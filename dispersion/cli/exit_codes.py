"""The exit status of every ``dispersion`` command: one code per meaning, so that a script can
tell a NO-GO from a crash.

=====  ============  ==========================================================================
code   name          meaning
=====  ============  ==========================================================================
0      OK            success; a GO; every part intact
1      VERDICT       a verdict to act on: NO-GO, a nightly alert
2      BAD_INPUT     bad usage or input (a file, key, option or path): one line naming it
3      PARTIAL       the work is incomplete: failed chunks, damaged parts left
70     INTERNAL      a bug (EX_SOFTWARE): one line, the traceback with ``--debug``
75     BUSY          another process is running the same campaign (EX_TEMPFAIL): try again later
130    INTERRUPTED   interrupted (Ctrl-C, 128 + SIGINT)
=====  ============  ==========================================================================
"""
import enum


class ExitCode(enum.IntEnum):
    OK = 0
    VERDICT = 1
    BAD_INPUT = 2
    PARTIAL = 3
    INTERNAL = 70
    BUSY = 75
    INTERRUPTED = 130


#: the table above, for ``--help``
EPILOG = "exit status: " + "; ".join(
    f"{c.value} {m}" for c, m in zip(ExitCode, ("success or GO", "a verdict (NO-GO, alert)",
                                                 "bad usage or input", "partial (failed chunks, damaged parts)",
                                                 "internal error", "busy (the campaign runs elsewhere)",
                                                 "interrupted")))

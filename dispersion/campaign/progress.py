"""Campaign progress: a bar on a terminal, plain lines otherwise."""
import sys
import time

from dispersion.text import printable


class Progress:
    """Chunks done, samples per second and time left, shown as chunks finish.

    Parameters
    ----------
    total_chunks, total_samples : int
    stream : file, optional
        Where to write (standard error by default); a bar when it is a terminal.
    quiet : bool
        Write nothing.
    """

    def __init__(self, total_chunks, total_samples, stream=None, quiet=False, every_s=10.0):
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.total_chunks, self.total_samples = total_chunks, total_samples
        self.chunks = self.samples = self.new_samples = self.failed = 0
        self.t0 = time.monotonic()
        self.last = 0.0
        self.every_s = every_s
        self.bar = None
        if not quiet and getattr(self.stream, "isatty", lambda: False)():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress as Bar, TextColumn, TimeRemainingColumn
            self.bar = Bar(TextColumn("chunks"), BarColumn(), MofNCompleteColumn(),
                           TextColumn("{task.fields[rate]}"), TimeRemainingColumn(),
                           console=Console(file=self.stream), transient=False)
            self.task = self.bar.add_task("campaign", total=total_chunks, rate="")
            self.bar.start()

    def note(self, text):
        if self.quiet:
            return
        text = printable(text)
        if self.bar is not None:
            self.bar.console.print(text, markup=False)
        else:
            print(text, file=self.stream, flush=True)

    def done(self, rows, computed=True, failed=False):
        """One chunk finished (``computed`` False: its part was already there)."""
        self.chunks += 1
        self.samples += rows
        self.new_samples += rows if computed else 0
        self.failed += failed
        rate = self.new_samples / max(time.monotonic() - self.t0, 1e-9)
        if self.bar is not None:
            self.bar.update(self.task, completed=self.chunks, rate=f"{rate:,.0f} samples/s")
        elif not self.quiet and (time.monotonic() - self.last >= self.every_s or self.chunks == self.total_chunks):
            self.last = time.monotonic()
            # a rate and time left only once samples are computed (a resume's done chunks are not)
            pace = (f", {rate:,.0f} samples/s, {(self.total_samples - self.samples) / rate:,.0f} s left"
                    if rate > 0 else "")
            print(f"chunks {self.chunks}/{self.total_chunks}, samples {self.samples}/{self.total_samples}{pace}"
                  + (f", {self.failed} failed" if self.failed else ""),
                  file=self.stream, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.stop()


class Steps:
    """Named steps of a longer piece of work (aggregation, a report): a bar on a terminal,
    one line per step otherwise, nothing when ``quiet``. Call it with each step's name; as a
    context manager it closes when the work ends, however it ends."""

    def __init__(self, what, total, stream=None, quiet=False):
        self.stream = stream or sys.stderr
        self.quiet, self.what, self.total, self.count = quiet, what, total, 0
        self.bar = None
        if not quiet and getattr(self.stream, "isatty", lambda: False)():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress as Bar, TextColumn
            self.bar = Bar(TextColumn(what), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[step]}", markup=False),
                           console=Console(file=self.stream), transient=True)
            self.task = self.bar.add_task(what, total=total, step="")
            self.bar.start()

    def __call__(self, step):
        step = printable(step)                     # a file's name, as its author wrote it
        if self.bar is not None:
            self.bar.update(self.task, completed=self.count, step=step)
        elif not self.quiet:
            print(f"{self.what}: {step} ({self.count + 1}/{self.total})", file=self.stream, flush=True)
        self.count += 1

    def close(self):
        if self.bar is not None:
            self.bar.update(self.task, completed=self.total)
            self.bar.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

"""What every command prints besides its result: progress, JSON, and nothing under ``--quiet``.

The conventions (README, "Command-line conventions"):

- A command that can run longer than a few seconds shows a progress bar with ETA on stderr when
  stderr is a terminal, and a plain ``label: N/M frames`` line every few seconds otherwise (logs,
  CI, batch systems). ``--quiet``/``-q`` silences both.
- ``--json`` means one thing everywhere: the result as strict JSON on stdout (``null`` for NaN).
  Files are written with ``--out``/``-o`` or ``--report``.
"""

from __future__ import annotations

import sys
import time

import typer

from stereoslam.io.jsonfile import dumps_json


def echo_json(obj) -> None:
    """Print ``obj`` as strict JSON on stdout (the one meaning of ``--json``).

    Parameters
    ----------
    obj : object
        Anything :func:`stereoslam.io.jsonfile.to_jsonable` takes.

    Returns
    -------
    None
    """
    typer.echo(dumps_json(obj))


class ProgressReporter:
    """A progress bar on a terminal, plain lines elsewhere, nothing when quiet.

    Use as a context manager; call :meth:`update` after each unit of work. ``update`` has the
    ``(done, total)`` signature of the runs' ``progress`` callbacks, so the object itself can be
    passed as one.

    Parameters
    ----------
    label : str
        What is counted, e.g. ``"vo"``.
    total : int or None
        Units expected, when known (gives the ETA).
    quiet : bool
        Print nothing.
    unit : str
        The counted thing, plural (``"frames"``).
    every_s : float
        Seconds between plain lines when stderr is not a terminal.
    """

    def __init__(self, label: str, total: int | None = None, *, quiet: bool = False,
                 unit: str = "frames", every_s: float = 5.0):
        self.label, self.total, self.quiet, self.unit, self.every_s = label, total, quiet, unit, every_s
        self.done = 0
        self._bar = None
        self._task = None
        self._t0 = self._last = time.perf_counter()

    def __enter__(self) -> ProgressReporter:
        if not self.quiet and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeRemainingColumn)

            self._bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn(self.unit), TimeRemainingColumn(),
                                 console=Console(stderr=True), transient=True)
            self._bar.start()
            self._task = self._bar.add_task(self.label, total=self.total)
        return self

    def __call__(self, done: int, total: int | None = None) -> None:
        self.update(done, total)

    def update(self, done: int, total: int | None = None) -> None:
        """Report that ``done`` units are finished (of ``total``, when it became known).

        Parameters
        ----------
        done : int
            Units finished so far.
        total : int, optional
            Units expected, if it changed or became known.

        Returns
        -------
        None
        """
        self.done = int(done)
        if total is not None:
            self.total = int(total)
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, total=self.total)
            return
        now = time.perf_counter()
        if now - self._last >= self.every_s or (self.total is not None and self.done == self.total):
            self._last = now
            of = f"/{self.total}" if self.total is not None else ""
            rate = self.done / max(now - self._t0, 1e-9)
            print(f"{self.label}: {self.done}{of} {self.unit} ({rate:.1f}/s)", file=sys.stderr, flush=True)

    def advance(self, n: int = 1) -> None:
        """Count ``n`` more finished units.

        Parameters
        ----------
        n : int
            Units just finished.

        Returns
        -------
        None
        """
        self.update(self.done + n)

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()

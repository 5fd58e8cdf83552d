"""What every command prints besides its result: progress, JSON, and nothing under ``--quiet``.

The conventions (README, "Command-line conventions"):

- A command that can run longer than a few seconds shows a progress bar with ETA on stderr when
  stderr is a terminal, and a plain ``label: N/M frames`` line every few seconds otherwise (logs,
  CI, batch systems). ``--quiet``/``-q`` silences both.
- ``--json`` means one thing everywhere: the result as strict JSON on stdout (``null`` for NaN).
  Files are written with ``--out``/``-o`` or ``--report``.
- Boolean options are flags (``--x`` or ``--x/--no-x``); ``--help`` shows no type for them
  (:func:`plain_flag_help`).
"""

from __future__ import annotations

import sys
import time

import typer
from typer.core import TyperCommand, TyperGroup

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
        self.done = self._printed = 0
        self._bar = None
        self._task = None
        self._t0 = self._last = time.perf_counter()

    def __enter__(self) -> ProgressReporter:
        if not self.quiet and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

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
        if self.total is not None and self.done > self.total:  # the total was an estimate
            self.total = self.done
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, total=self.total)
            return
        now = time.perf_counter()
        if now - self._last >= self.every_s or (self.total is not None and self.done == self.total):
            self._line(now)

    def _line(self, now: float) -> None:
        self._last, self._printed = now, self.done
        of = f"/{self.total}" if self.total is not None else ""
        rate = self.done / max(now - self._t0, 1e-9)
        left = (self.total - self.done) / rate if self.total is not None and rate > 0 else 0.0
        eta = f", about {left:.0f} s left" if left >= 1 else ""
        print(f"{self.label}: {self.done}{of} {self.unit} ({rate:.1f}/s{eta})", file=sys.stderr, flush=True)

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
        elif not self.quiet and self.done and self._printed != self.done:  # logs end on the final count
            self._line(time.perf_counter())


class _PlainFlags:
    """Help without a type for flags: typer prints ``<bool>`` beside every flag (``--help``
    included), which reads as if the flag took a value."""

    def get_params(self, ctx):
        params = super().get_params(ctx)
        for p in params:
            if getattr(p, "is_flag", False) and p.metavar is None:
                p.metavar = ""
        return params


class _PlainFlagsCommand(_PlainFlags, TyperCommand):
    pass


class _PlainFlagsGroup(_PlainFlags, TyperGroup):
    pass


def plain_flag_help(app: typer.Typer) -> typer.Typer:
    """Make every command and group of ``app`` show its flags without a ``<bool>`` type.

    Parameters
    ----------
    app : typer.Typer
        The application, with its commands and groups registered (call it last).

    Returns
    -------
    typer.Typer
        ``app``, changed in place.
    """
    from typer.models import DefaultPlaceholder

    def plain(cls, default: type) -> bool:  # typer's own class, not one a command chose
        return cls is None or cls is default or isinstance(cls, DefaultPlaceholder)

    if plain(app.info.cls, TyperGroup):
        app.info.cls = _PlainFlagsGroup
    for info in app.registered_commands:
        if plain(info.cls, TyperCommand):
            info.cls = _PlainFlagsCommand
    for group in app.registered_groups:
        plain_flag_help(group.typer_instance)
    return app

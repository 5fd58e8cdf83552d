"""Entry point of the ``stereoslam`` command.

Subcommands live one per module in :mod:`stereoslam.cli`; a module that defines
``register(app)`` is discovered automatically, so adding a subcommand touches no shared file.
User errors (:class:`stereoslam.errors.StereoSLAMError`) become one line on stderr with exit
code 2 (bad input) or 1 (run-time failure); only bugs show a traceback. SIGINT and SIGTERM stop a
run at its next frame boundary with valid files, one ``stereoslam: interrupted after N frames``
line and exit code 130 (:mod:`stereoslam.io.commit`). The handlers go in before anything heavy is
imported, so this module imports typer and the subcommands inside :func:`main`.
"""

from __future__ import annotations

import sys
import warnings


def _version_callback(value: bool):
    import typer

    if value:
        import stereoslam

        typer.echo(f"stereoslam {stereoslam.__version__}")
        raise typer.Exit()


def build_app():  # -> typer.Typer (not imported here: the signal handlers go in first)
    """Create the Typer app with every discovered subcommand registered.

    Returns
    -------
    typer.Typer
    """
    import importlib
    import pkgutil

    import typer

    app = typer.Typer(
        name="stereoslam",
        help="Stereo vision for mobile robots: disparity, features, calibration, SLAM.",
        no_args_is_help=True,
        pretty_exceptions_enable=False,
        add_completion=False,
    )

    @app.callback()
    def _root(
        version: bool = typer.Option(
            False, "--version", callback=_version_callback, is_eager=True, help="Print the version."
        ),
    ):
        """Stereo vision for mobile robots."""

    import stereoslam.cli as cli_pkg

    for mod in sorted(pkgutil.iter_modules(cli_pkg.__path__), key=lambda m: m.name):
        if mod.name.startswith("_") or mod.name == "main":
            continue
        module = importlib.import_module(f"stereoslam.cli.{mod.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(app)
    from stereoslam.cli._console import plain_flag_help

    return plain_flag_help(app)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Print a warning as one ``stereoslam: warning: ...`` line, not Python's two-line form."""
    print(f"stereoslam: warning: {message}", file=sys.stderr if file is None else file, flush=True)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after ``stereoslam``; ``None`` reads ``sys.argv`` and exits with the code.

    Returns
    -------
    int
        The exit code: 0, 1 (run-time failure), 2 (bad input) or 130 (interrupted).
    """
    from stereoslam.io._interrupt import install_signal_handlers, interrupted  # first: signal and threading only

    restore = install_signal_handlers()
    shown, warnings.showwarning = warnings.showwarning, _one_line_warning
    try:
        rc = _dispatch(argv)
    except KeyboardInterrupt:  # a signal before any run held a folder (start-up, typer's own code)
        rc = 130
    finally:
        warnings.showwarning = shown
        if argv is not None:  # called in-process (tests): leave the caller's handlers as they were
            restore()
    rc = rc if isinstance(rc, int) else 0
    signum, frames = interrupted()
    # typer turns Ctrl-C into a silent exit 130; an error line already printed stays the only one
    if rc in (0, 130) and (signum is not None or rc == 130):
        print(f"stereoslam: interrupted after {frames} frames", file=sys.stderr, flush=True)
        rc = 130
        # CPython marks a KeyboardInterrupt that went through exec() of a string (dataclasses do
        # that while modules import) as unhandled, even when caught, and then ends the process
        # with SIGINT instead of this exit code; evaluating a string clears the mark
        exec("None")
    if argv is None:
        if rc == 130:  # ending: Python's exit restores the default handlers, and one more signal
            import signal  # would kill the process instead of letting it exit with 130

            for s in (signal.SIGINT, signal.SIGTERM):
                signal.signal(s, signal.SIG_IGN)
        sys.exit(rc)
    return rc


def _dispatch(argv):
    """Run the app; errors of the :mod:`stereoslam.errors` family and usage errors become one line."""
    import typer

    try:  # typer >= 0.20 vendors click
        from typer._click import exceptions as click_exceptions
    except ImportError:  # pragma: no cover - older typer depends on click
        from click import exceptions as click_exceptions

    from stereoslam.errors import StereoSLAMError

    try:
        return build_app()(args=argv, standalone_mode=False, prog_name="stereoslam")
    except StereoSLAMError as exc:
        typer.echo(f"stereoslam: error: {exc}", err=True)
        return exc.exit_code
    except click_exceptions.UsageError as exc:  # click's own form is four lines (Usage, Try, Error)
        where = exc.ctx.command_path if exc.ctx is not None else "stereoslam"
        typer.echo(f"stereoslam: error: {exc.format_message()} (see '{where} --help')", err=True)
        return 2
    except typer.Abort:  # click's prompt interrupted
        return 130


if __name__ == "__main__":
    main()

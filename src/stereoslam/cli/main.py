"""Entry point of the ``stereoslam`` command.

Subcommands live one per module in :mod:`stereoslam.cli`; a module that defines
``register(app)`` is discovered automatically, so adding a subcommand touches no shared file.
User errors (:class:`stereoslam.errors.StereoSLAMError`) become one line on stderr with exit
code 2 (bad input) or 1 (run-time failure); only bugs show a traceback.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import typer

try:  # typer >= 0.20 vendors click
    from typer._click import exceptions as click_exceptions
except ImportError:  # pragma: no cover - older typer depends on click
    from click import exceptions as click_exceptions

import stereoslam
from stereoslam.errors import StereoSLAMError


def _version_callback(value: bool):
    if value:
        typer.echo(f"stereoslam {stereoslam.__version__}")
        raise typer.Exit()


def build_app() -> typer.Typer:
    """Create the Typer app with every discovered subcommand registered.

    Returns
    -------
    typer.Typer
    """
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
    return app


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
    app = build_app()
    try:
        rc = app(args=argv, standalone_mode=False, prog_name="stereoslam")
    except StereoSLAMError as exc:
        typer.echo(f"stereoslam: error: {exc}", err=True)
        rc = exc.exit_code
    except click_exceptions.UsageError as exc:
        exc.show()
        rc = 2
    except typer.Abort:
        typer.echo("stereoslam: interrupted", err=True)
        rc = 130
    except KeyboardInterrupt:
        typer.echo("stereoslam: interrupted", err=True)
        rc = 130
    rc = rc if isinstance(rc, int) else 0
    if argv is None:
        sys.exit(rc)
    return rc


if __name__ == "__main__":
    main()

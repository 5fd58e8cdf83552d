"""The ``stereoslam`` command. Each module here that defines ``register(app)`` adds its subcommands.

Every subcommand is a thin shell over a public library function; errors of the
:mod:`stereoslam.errors` family become one line on stderr and exit code 2 (bad input) or 1.

Modules
-------
main
    :func:`main` (the console script) and :func:`build_app` (the Typer app with every subcommand).
_params
    The ``KEY=VALUE`` items of ``--param`` and ``--set``.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "main": ["build_app"],
})

"""Command groups (``stereoslam hw ...``, ``landmarks ...``, ``sim ...``): one way to add them."""

from __future__ import annotations

import typer


def add_group(app: typer.Typer, name: str, help: str) -> typer.Typer:
    """Add the sub-command group ``stereoslam NAME`` to ``app``; called bare, it prints its help.

    Parameters
    ----------
    app : typer.Typer
        The ``stereoslam`` application.
    name : str
        The group's word on the command line (``"hw"``).
    help : str
        The group's one-line description, shown in ``stereoslam --help`` and above its commands.

    Returns
    -------
    typer.Typer
        The group, for ``@group.command(...)``.
    """
    group = typer.Typer(help=help, no_args_is_help=True)
    app.add_typer(group, name=name)
    return group

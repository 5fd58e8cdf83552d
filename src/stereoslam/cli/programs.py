"""``stereoslam programs``: the named pipelines a run can switch between."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    @app.command("programs")
    def programs(verbose: bool = typer.Option(False, "--verbose", "-v", help="Show each program's stages.")):
        """List the named programs (switch a running pipeline by writing a name to its control file)."""
        from stereoslam.pipeline.programs import PROGRAMS

        for p in PROGRAMS.values():
            typer.echo(f"{p.name:<10} {p.description}")
            if verbose:
                typer.echo("           " + " -> ".join(s for s, _ in p.stages))

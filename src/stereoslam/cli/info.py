"""``stereoslam info``: versions, numba threads and CPU."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    @app.command("info")
    def info(as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table.")):
        """Print library versions, numba threads and the CPU."""
        from stereoslam.bench.harness import machine_info

        facts = machine_info()
        if as_json:
            from stereoslam.cli._console import echo_json

            echo_json(facts)
            return
        from rich.console import Console
        from rich.table import Table

        table = Table(title="stereoslam info", show_header=False)
        for k, v in facts.items():
            table.add_row(k, str(v))
        Console().print(table)

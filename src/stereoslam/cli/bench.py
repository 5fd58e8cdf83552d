"""``stereoslam bench SUITE``: run a benchmark suite against its peer."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("bench")
    def bench(
        suite: str = typer.Argument(..., help="Suite name, or 'all', or 'list'."),
        json_path: Path = typer.Option(None, "--json", help="Also write the JSON result here."),
        quick: bool = typer.Option(False, "--quick", help="Smaller inputs and fewer repeats."),
        repeat: int = typer.Option(7, "--repeat", min=1, help="Timed repetitions per case."),
        results_md: Path = typer.Option(
            Path("benchmarks/RESULTS.md"), "--results", help="RESULTS.md to update (not with --quick)."
        ),
    ):
        """Run benchmark SUITE; prints a table and updates benchmarks/RESULTS.md."""
        from stereoslam.bench import harness

        if suite == "list":
            for name in harness.available_suites():
                typer.echo(name)
            return
        names = harness.available_suites() if suite == "all" else [suite]
        ctx = harness.BenchContext(quick=quick, repeat=repeat)
        results = []
        for name in names:
            result = harness.run_suite(name, ctx)
            harness.print_result(result)
            if not quick:
                harness.write_results_md(result, results_md)
            results.append(result)
        if json_path is not None:
            if len(results) == 1:
                harness.save_json(results[0], json_path)
            else:
                import json

                json_path.parent.mkdir(parents=True, exist_ok=True)
                json_path.write_text(json.dumps([r.to_json() for r in results], indent=2, default=float))

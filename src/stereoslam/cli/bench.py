"""``stereoslam bench SUITE``: run a benchmark suite against its peer."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("bench")
    def bench(
        suite: str = typer.Argument(..., help="Suite name, or 'all', or 'list'."),
        quick: bool = typer.Option(False, "--quick", help="Smaller inputs and fewer repeats."),
        repeat: int = typer.Option(7, "--repeat", min=1, help="Timed repetitions per case."),
        results_md: Path = typer.Option(
            Path("benchmarks/RESULTS.md"), "--results", help="RESULTS.md to update (not with --quick)."
        ),
        out: Path = typer.Option(None, "--out", "-o", help="Also write the JSON result here (a list for 'all')."),
        as_json: bool = typer.Option(False, "--json", help="Print the JSON result instead of the tables."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress."),
        codegen: str = typer.Option("native", "--codegen", help="Code paths to run the suite on, comma-separated: "
                                    "'native' and LLVM CPU names; 'native,haswell' adds AVX2 code on any x86 "
                                    "host, run in a child process."),
    ):
        """Run benchmark SUITE; prints a table and updates benchmarks/RESULTS.md."""
        from stereoslam._validate import check_output_file
        from stereoslam.bench import _codegen, harness
        from stereoslam.cli._console import ProgressReporter, echo_json

        codegens = _codegen.parse_codegens(codegen)

        if out is not None:
            check_output_file(out, "--out")
        if not quick and suite != "list":
            check_output_file(results_md, "--results")
        if suite == "list":
            names = harness.available_suites()
            if as_json:
                echo_json(names)
            else:
                typer.echo("\n".join(names))
            return
        names = harness.available_suites() if suite == "all" else [suite]
        ctx = harness.BenchContext(quick=quick, repeat=repeat)
        results = []
        for i, name in enumerate(names):
            label = f"bench {name}" + (f" [{i + 1}/{len(names)}]" if len(names) > 1 else "")
            # the last run's case count gives the ETA; --quick runs fewer cases
            expected = None if quick else harness.previous_case_count(name, results_md)
            runs = {}
            for cg in codegens:
                if cg == _codegen.NATIVE:
                    with ProgressReporter(label, expected, quiet=quiet, unit="cases") as bar:
                        runs[cg] = harness.run_suite(name, ctx, progress=bar)
                else:
                    if not quiet:
                        typer.echo(f"{label}: again with numba code for {cg} (a child process)", err=True)
                    runs[cg] = _codegen.run_with_codegen(name, cg, quick=quick, repeat=repeat)
            result = _codegen.merge_codegens(runs)
            if not as_json:
                harness.print_result(result)
            if not quick:
                harness.write_results_md(result, results_md)
            results.append(result)
        data = results[0].to_json() if len(results) == 1 else [r.to_json() for r in results]
        if out is not None:
            from stereoslam.io.jsonfile import write_json

            write_json(out, data)
        if as_json:
            echo_json(data)

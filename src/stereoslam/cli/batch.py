"""``stereoslam batch SPEC.toml [--scheduler tcp://HOST:8786] [--workers N] [--out DIR] [--resume]`` and
``stereoslam batch report DIR``: dataset-scale runs on Dask (:mod:`stereoslam.batch`)."""

from __future__ import annotations

from pathlib import Path

import typer

from stereoslam.cli._console import ProgressReporter, _PlainFlagsGroup


class _SpecOrCommand(_PlainFlagsGroup):
    """``batch SPEC.toml ...`` is ``batch run SPEC.toml ...``: a first word that is not a command
    (``report``, ``run``) or ``--help`` is the spec of ``run``."""

    def parse_args(self, ctx, args):
        if args and args[0] not in self.commands and args[0] not in ("--help", "-h"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


class _TaskProgress(ProgressReporter):
    """The progress bar with the failed and running tasks in its label."""

    def tasks(self, ok: int, failed: int, running: int, total: int) -> None:
        self.label = f"batch ({failed} failed, {running} running)"
        if self._bar is not None:
            self._bar.update(self._task, description=self.label)
        self.update(ok + failed, total)


def _run(spec: Path, scheduler: str | None, workers: int | None, out: Path | None, resume: bool,
         timeout: float, quiet: bool, as_json: bool, chunk: int | None = None) -> None:
    from stereoslam._validate import check_output_dir
    from stereoslam.batch.run import run_batch
    from stereoslam.batch.spec import load_spec
    from stereoslam.cli._console import echo_json

    out = check_output_dir(out if out is not None else Path("runs") / f"batch-{spec.stem}", "--out")
    s = load_spec(spec)
    say = (lambda line: None) if quiet or as_json else (lambda line: typer.echo(f"batch: {line}", err=True))
    say(f"{len(s.tasks)} tasks ({s.kind.name} over {len({t.source for t in s.tasks})} sources x "
        f"{len(s.tasks) // max(len({t.source for t in s.tasks}), 1)} cells) -> {out}")

    def failed(row, client):
        if row["status"] != "ok":
            say(f"failed: {row['source']} {[row[k] for k in s.grid_keys]}: {row['error']}")

    with _TaskProgress("batch", len(s.tasks), quiet=quiet or as_json, unit="tasks") as bar:
        summary = run_batch(s, out, scheduler=scheduler, workers=workers, resume=resume, timeout=timeout,
                            log=say, progress=bar.tasks, on_row=failed, chunk=chunk)
    if summary.skipped:
        say(f"{summary.skipped} tasks were complete and were not run again")
    if as_json:
        echo_json({**summary.__dict__, "out": str(summary.out)})
    elif not quiet:
        typer.echo(f"{summary.ok + summary.skipped}/{summary.total} tasks ok, {summary.failed} failed in "
                   f"{summary.seconds:.1f} s -> {summary.out / 'results.csv'}")


def _print_summary(summary) -> None:
    import sys

    from rich import box
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from stereoslam.batch.report import cell_label

    console = Console(width=None if sys.stdout.isatty() else 100)
    for group, cells in summary.groups.items():  # one table per matcher or program: a column per cell
        title = group if group == summary.task else f"{summary.task} {group}"
        table = Table(title=escape(f"{title}: mean / median / worst over the sources"), box=box.SIMPLE_HEAD,
                      pad_edge=False)
        table.add_column("metric", no_wrap=True)
        for c in cells:
            best = ", best" if summary.best.get(group) is c and len(cells) > 1 else ""
            table.add_column(escape(f"{cell_label(group, c.params)}: {c.n} sources{best}"), justify="right")
        for m in summary.better:
            if any(m in c.stats for c in cells):
                table.add_row(m, *(" / ".join(f"{c.stats[m][k]:.4g}" for k in ("mean", "median", "worst"))
                                   if m in c.stats else "" for c in cells))
        console.print(table)
        if group in summary.best and len(cells) > 1:
            b = summary.best[group]
            console.print(f"best cell of {group}: {cell_label(group, b.params)} "
                          f"(mean {summary.primary} {b.stats[summary.primary]['mean']:.4g})", markup=False)
    for f in summary.failed:
        console.print(f"failed: {f['source']}: {f['error']}", markup=False)


def register(app: typer.Typer) -> None:
    group = typer.Typer(cls=_SpecOrCommand, no_args_is_help=True, help=(
        "Dataset-scale runs on Dask: `stereoslam batch SPEC.toml [--scheduler tcp://HOST:8786] [--workers N] "
        "[--out DIR] [--resume]` runs every cell of a grid spec (short for `batch run`); "
        "`stereoslam batch report DIR` summarises a batch folder."))
    app.add_typer(group, name="batch")

    @group.command("run")
    def run(
        spec: Path = typer.Argument(..., help="The grid spec (TOML): sources = [...], task = \"stereo-eval\" or a "
                                    "program, [grid] key = [values]; relative paths are from its folder."),
        scheduler: str = typer.Option(None, "--scheduler", help="Address of a running Dask scheduler "
                                      "(tcp://HOST:8786); by default a local cluster of worker processes."),
        workers: int = typer.Option(None, "--workers", "-w", min=1, help="Worker processes of the local cluster "
                                    "(default: one per core), one numba thread each."),
        out: Path = typer.Option(None, "--out", "-o", help="Batch folder: results.csv, results.parquet, runs/<id>/ "
                                 "(default runs/batch-SPEC-NAME)."),
        resume: bool = typer.Option(False, "--resume", help="Keep the complete tasks of OUT and run the others "
                                    "(partial, failed or not started)."),
        timeout: float = typer.Option(10.0, "--connect-timeout", min=0.1, help="Seconds to reach --scheduler."),
        chunk: int = typer.Option(None, "--chunk", min=1, help="Cells per Dask task (default: guided, "
                                  "large chunks first and single cells last); 1 = one Dask task per cell."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress and no summary."),
        as_json: bool = typer.Option(False, "--json", help="Print the batch summary as JSON on stdout."),
    ):
        """Run every cell of SPEC on Dask; one row per task in OUT/results.csv, flushed as each ends."""
        _run(spec, scheduler, workers, out, resume, timeout, quiet, as_json, chunk)

    @group.command("report")
    def report(
        folder: Path = typer.Argument(..., help="A batch folder (batch.json, results.csv)."),
        as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON on stdout."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="Write the files only."),
    ):
        """Mean, median and worst of each metric per matcher or program and cell, and the best cell.

        Writes DIR/report.csv and DIR/report.html (the tables and one plot per metric)."""
        from stereoslam._validate import check_output_dir
        from stereoslam.batch.report import summarise, write_report
        from stereoslam.cli._console import echo_json

        summary = summarise(folder)
        csv_path, html_path = write_report(summary, check_output_dir(folder, "DIR"))
        if as_json:
            echo_json(summary.to_json())
        elif not quiet:
            _print_summary(summary)
            typer.echo(f"wrote {csv_path} and {html_path}")

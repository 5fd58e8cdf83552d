"""``stereoslam run``: a pipeline (a named program or a TOML file) over any frame source."""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("run")
    def run(
        source: str = typer.Option(None, "--source", "-s", help="Frame source spec (see README)."),
        program: str = typer.Option(None, "--program", "-p", help="Named program (see `stereoslam programs`)."),
        config: Path = typer.Option(None, "--config", "-c", help="Pipeline TOML file."),
        stages: str = typer.Option(None, "--stages", help="Comma-separated stage list (overrides the program)."),
        set_: list[str] = typer.Option([], "--set", help="Override a stage parameter: stage.param=value."),
        also: list[str] = typer.Option([], "--also", help="Another program the run may switch to."),
        rig: Path = typer.Option(None, "--rig", help="Rig file for a source without calibration (or to "
                                 "replace it); the programs' rectify stage rectifies an unrectified rig."),
        out: Path = typer.Option(None, "--out", "-o", help="Output folder (default runs/<program>-<time>)."),
        max_frames: int = typer.Option(None, "--max-frames", "-n", min=1, help="Stop after N frames."),
        control: Path = typer.Option(None, "--control", help="Control file: write a program name to switch."),
        view: bool = typer.Option(False, "--view", help="Live viewer; keys 1-9 switch programs, q stops."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar or table."),
        as_json: bool = typer.Option(False, "--json", help="Print the run summary as JSON on stdout."),
        resume: Path = typer.Option(None, "--resume", help="Continue the interrupted run in this folder from "
                                    "its last committed frame, with its own config.toml."),
    ):
        """Run a pipeline; writes config.toml, timings, summary.json and the sinks' files."""
        from stereoslam._validate import check_output_dir
        from stereoslam.cli._console import ProgressReporter, echo_json
        from stereoslam.pipeline.runs.pipeline import run_pipeline

        if resume is not None:
            from stereoslam.errors import InputError

            given = [flag for flag, value in (("--source", source), ("--program", program), ("--config", config),
                                               ("--stages", stages), ("--set", set_), ("--also", also),
                                               ("--rig", rig), ("--out", out), ("--max-frames", max_frames),
                                               ("--control", control), ("--view", view)) if value]
            if given:
                raise InputError(f"--resume continues a run with its own config.toml; drop {given[0]}")
            out_dir = check_output_dir(resume, "--resume")
        else:
            out_dir = check_output_dir(out or Path("runs") / f"{program or 'run'}-{datetime.now():%Y%m%d-%H%M%S}",
                                       "--out")
        with ProgressReporter(program or "run", quiet=quiet or as_json) as bar:
            if resume is not None:
                from stereoslam.pipeline.runs.pipeline import resume_pipeline

                summary = resume_pipeline(out_dir, progress=bar)
            else:
                summary = run_pipeline(
                    source=source, program=program, config_path=config,
                    stages=stages.split(",") if stages else None, overrides=set_, also=also, rig=rig,
                    out_dir=out_dir, max_frames=max_frames, control_file=control, progress=bar, view=view,
                )
        if as_json:
            echo_json(summary.to_json())
        elif not quiet:
            from rich.console import Console
            from rich.table import Table

            table = Table(title=f"{summary.frames} frames in {summary.seconds:.2f} s ({summary.fps:.1f} frames/s)")
            for col in ("stage", "frames", "mean ms", "median ms", "p90 ms", "share %"):
                table.add_column(col, justify="right" if col != "stage" else "left")
            for r in summary.timings:
                table.add_row(r["stage"], str(r["frames"]), f"{r['mean_ms']:.2f}", f"{r['median_ms']:.2f}",
                              f"{r['p90_ms']:.2f}", f"{r['share_pct']:.1f}")
            Console().print(table)
            typer.echo(f"outputs in {summary.out_dir}")

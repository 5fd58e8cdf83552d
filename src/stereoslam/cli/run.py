"""``stereoslam run``: a pipeline (a named program or a TOML file) over any frame source."""

from __future__ import annotations

import json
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
        rig: Path = typer.Option(None, "--rig", help="Rig YAML for sources without calibration."),
        out: Path = typer.Option(None, "--out", "-o", help="Output folder (default runs/<program>-<time>)."),
        max_frames: int = typer.Option(None, "--max-frames", "-n", min=1, help="Stop after N frames."),
        control: Path = typer.Option(None, "--control", help="Control file: write a program name to switch."),
        view: bool = typer.Option(False, "--view", help="Live viewer; keys 1-9 switch programs, q stops."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar or table."),
        as_json: bool = typer.Option(False, "--json", help="Print the run summary as JSON."),
    ):
        """Run a pipeline; writes config.toml, timings, summary.json and the sinks' files."""
        from stereoslam.pipeline.runs.pipeline import run_pipeline

        summary = run_pipeline(
            source=source, program=program, config_path=config,
            stages=stages.split(",") if stages else None, overrides=set_, also=also, rig=rig,
            out_dir=out or Path("runs") / f"{program or 'run'}-{datetime.now():%Y%m%d-%H%M%S}",
            max_frames=max_frames, control_file=control, progress=not quiet and not as_json, view=view,
        )
        if as_json:
            typer.echo(json.dumps(summary.to_json(), indent=2, default=str))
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
        if summary.interrupted:
            typer.echo(f"stereoslam: interrupted after {summary.frames} frames; outputs are valid", err=True)
            raise typer.Exit(130)

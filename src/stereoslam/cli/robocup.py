"""``stereoslam robocup``: the ChipVision2 programs on an image or a rectified pair."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import typer


class Program(StrEnum):
    ball_lines = "ball-lines"
    stereo_transitions = "stereo-transitions"
    harris = "harris"


def register(app: typer.Typer) -> None:
    @app.command("robocup")
    def robocup(
        left: Path = typer.Argument(..., help="Left (or only) RGB image."),
        right: Path = typer.Argument(None, help="Right RGB image of a rectified pair."),
        program: Program = typer.Option(Program.ball_lines, "--program", help="Which program to run."),
        colour_table: Path = typer.Option(None, "--colour-table", help="Colour table TOML (thresholds, hue ranges)."),
        rig: Path = typer.Option(None, "--rig", help="Rig YAML: focal length and baseline for the ball distance."),
        out: Path = typer.Option(..., "--out", "-o",
                                 help="Output folder (detections.json, overlay PNGs, colour table)."),
    ):
        """Run a ChipVision2 program; writes JSON detections and overlay PNGs to --out."""
        from stereoslam._validate import check_output_dir
        from stereoslam.pipeline.runs.robocup import run_robocup_to_dir

        check_output_dir(out, "--out")
        path = run_robocup_to_dir(left, right, program.value, colour_table, rig, out)
        typer.echo(f"wrote {path}")

"""``stereoslam demo``: the main job on the built-in data (the room experiment of Kalomiros and Lygouras)."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("demo")
    def demo(
        out: Path = typer.Option(None, "--out", "-o", help="Output folder (default runs/demo-<time>)."),
        quick: bool = typer.Option(False, "--quick", help="A 40-frame version (seconds, for smoke tests)."),
        rounds: int = typer.Option(2, "--rounds", min=1, help="Rounds of the circular path."),
        rate: float = typer.Option(5.0, "--rate", min=0.5, help="Camera frame rate of the simulation, Hz."),
        particles: int = typer.Option(10, "--particles", min=1, help="FastSLAM particles."),
    ):
        """Run the room experiment of Kalomiros & Lygouras end to end; write the report, figures, metrics."""
        from stereoslam.pipeline.runs.demo import QUICK, DemoConfig, run_demo

        cfg = QUICK if quick else DemoConfig(rounds=rounds, rate_hz=rate, particles=particles)
        run_demo(out, cfg)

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
        max_frames: int = typer.Option(None, "--max-frames", "-n", min=2, help="Stop each room run after N frames."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress; only the summary."),
        as_json: bool = typer.Option(False, "--json", help="Print the metrics as JSON instead of the summary."),
    ):
        """Run the room experiment of Kalomiros & Lygouras end to end; write the report, figures, metrics."""
        from dataclasses import replace

        from stereoslam._validate import check_output_dir
        from stereoslam.cli._console import ProgressReporter, echo_json
        from stereoslam.pipeline.runs.demo import QUICK, DemoConfig, run_demo

        if out is not None:
            check_output_dir(out, "--out")
        cfg = QUICK if quick else DemoConfig(rounds=rounds, rate_hz=rate, particles=particles)
        if max_frames is not None:
            cfg = replace(cfg, max_frames=max_frames)
        # steps: the frames of the three room runs, then the dense methods on Motorcycle
        with ProgressReporter("demo", quiet=quiet, unit="steps") as bar:
            metrics = run_demo(out, cfg, progress=bar)
        if as_json:
            echo_json(metrics)
        else:
            _print_summary(metrics)


def _print_summary(metrics: dict) -> None:
    import sys

    from rich.console import Console
    from rich.table import Table

    t = Table(title="stereoslam demo")
    t.add_column("what")
    t.add_column("result", justify="right")
    for k in ("fastslam_sad", "fastslam_mldp"):
        m = metrics[k]
        t.add_row(f"FastSLAM ({k.split('_')[1]} disparity) ATE", f"{m['ate_rmse_cm']} cm ({m['ate_pct_of_path']} % of "
                  f"{m.get('path_m', '?')} m), {m['landmarks']} landmarks")
        if "room_bad2_pct" in m:
            t.add_row(f"room disparity {k.split('_')[1]}, bad-2 (visible px)", f"{m['room_bad2_pct']} %")
    m = metrics["vo"]
    t.add_row("semi-dense VO ATE", f"{m['ate_rmse_cm']} cm ({m['ate_pct_of_path']} %), {m['fps']} frames/s")
    for r in metrics.get("motorcycle", []):
        t.add_row(f"Motorcycle {r['method']}", f"bad-2 {r['bad2_raw_pct']} % raw / {r['bad2_filled_pct']} % filled, "
                  f"{r['ms']} ms")
    t.add_row("total time", f"{metrics['seconds']} s")
    console = Console(width=None if sys.stdout.isatty() else 100)  # rich assumes 80 columns in logs
    console.print(t)
    console.print(f"report: {metrics['report']}")

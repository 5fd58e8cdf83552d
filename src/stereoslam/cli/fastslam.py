"""``stereoslam fastslam --source SRC --particles 10 [--version 1|2] [--association known|ml] --out DIR``."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import typer


class Association(StrEnum):
    known = "known"
    ml = "ml"


def register(app: typer.Typer) -> None:
    @app.command("fastslam")
    def fastslam(
        source: str = typer.Option(..., "--source", help="landmarks:room?..., sim:room?..., a dataset "
                                   "folder, or an observations CSV."),
        out: Path = typer.Option(..., "--out", help="Output folder."),
        particles: int = typer.Option(10, "--particles", min=1, help="Number of particles."),
        version: int = typer.Option(2, "--version", min=1, max=2, help="FastSLAM 1.0 or 2.0."),
        association: Association = typer.Option(None, "--association",
                                                help="known (ids) or ml; default known for "
                                                     "landmarks:/CSV sources, ml for images."),
        dof: int = typer.Option(3, "--dof", help="3 (planar robot) or 6."),
        frames: int = typer.Option(None, "--frames", min=1, help="Use only the first N frames."),
        pixel_sigma: float = typer.Option(None, "--pixel-sigma",
                                          help="Pixel noise sigma of u, v and u_right (px); default 0.5."),
        descriptor_gate: int = typer.Option(None, "--descriptor-gate",
                                            help="Hamming gate on descriptors (ML only)."),
        seed: int = typer.Option(0, "--seed", help="Filter seed."),
    ):
        """Run FastSLAM 1.0/2.0 with stereo (u, v, d) landmarks; writes TUM trajectories, the map
        (CSV, PLY) and the map-and-path figure."""
        from stereoslam.pipeline.runs.fastslam import run_fastslam_to_dir
        from stereoslam.slam.fastslam.filter import FastSLAMConfig

        is_ids = source.startswith("landmarks:") or source.lower().endswith(".csv")
        assoc = association.value if association is not None else ("known" if is_ids else "ml")
        kw = {}
        if pixel_sigma is not None:
            kw["pixel_sigma"] = pixel_sigma
        cfg = FastSLAMConfig(n_particles=particles, version=version, association=assoc, dof=dof,
                             descriptor_max_distance=descriptor_gate, seed=seed, **kw)
        result, paths = run_fastslam_to_dir(source, cfg, out, frames=frames)
        import json

        metrics = json.loads(paths["metrics"].read_text())
        line = (f"{len(result.t)} frames, {len(result.landmarks)} landmarks, "
                f"{metrics['updates_per_s']:.3g} particle-observation updates/s")
        if "ate_mean" in metrics:
            line += f", ATE {100 * metrics['ate_mean']:.2f} cm"
        if metrics.get("map_rmse") is not None and metrics.get("map_rmse") == metrics.get("map_rmse"):
            line += f", map RMSE {100 * metrics['map_rmse']:.2f} cm"
        typer.echo(line)
        typer.echo(f"wrote {out}")

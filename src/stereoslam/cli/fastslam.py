"""``stereoslam fastslam --source SRC [--rig FILE] [--odometry FILE] [--variant 1|2] -o DIR``."""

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
        source: str = typer.Option(..., "--source", "-s", help="landmarks:room?..., sim:room?..., a dataset "
                                   "folder, a bag or image folders (with --rig), or an observations CSV."),
        rig: Path = typer.Option(None, "--rig", help="Rig file for an image source without calibration (or to "
                                 "replace it); an unrectified rig is rectified first."),
        odometry: Path = typer.Option(None, "--odometry", help="Wheel odometry CSV t,v,omega (s, m/s, rad/s) "
                                      "for an image source whose frames carry none."),
        out: Path = typer.Option(..., "--out", "-o", help="Output folder."),
        particles: int = typer.Option(10, "--particles", min=1, help="Number of particles."),
        variant: int = typer.Option(2, "--variant", min=1, max=2, help="FastSLAM 1.0 or 2.0: 1 | 2."),
        association: Association = typer.Option(None, "--association",
                                                help="known (ids) or ml; default known for "
                                                     "landmarks:/CSV sources, ml for images."),
        dof: int = typer.Option(3, "--dof", help="3 (planar robot) or 6."),
        max_frames: int = typer.Option(None, "--max-frames", "-n", min=1, help="Use only the first N frames."),
        pixel_sigma: float = typer.Option(None, "--pixel-sigma",
                                          help="Pixel noise sigma of u, v and u_right (px); default 0.5."),
        descriptor_gate: int = typer.Option(None, "--descriptor-gate",
                                            help="Hamming gate on descriptors (ML only)."),
        seed: int = typer.Option(0, "--seed", help="Filter seed."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing (no progress, no summary)."),
        as_json: bool = typer.Option(False, "--json", help="Print the run's metrics as JSON on stdout."),
    ):
        """Run FastSLAM 1.0/2.0 with stereo (u, v, d) landmarks; writes TUM trajectories (and
        groundtruth.tum where the source has truth), the map (CSV, PLY) and the map-and-path figure."""
        import json

        from stereoslam._validate import check_output_dir
        from stereoslam.cli._console import ProgressReporter, echo_json
        from stereoslam.pipeline.runs.fastslam import run_fastslam_to_dir
        from stereoslam.slam.fastslam.filter import FastSLAMConfig

        check_output_dir(out, "--out")
        is_ids = source.startswith("landmarks:") or source.lower().endswith(".csv")
        assoc = association.value if association is not None else ("known" if is_ids else "ml")
        kw = {}
        if pixel_sigma is not None:
            kw["pixel_sigma"] = pixel_sigma
        cfg = FastSLAMConfig(n_particles=particles, version=variant, association=assoc, dof=dof,
                             descriptor_max_distance=descriptor_gate, seed=seed, **kw)
        with ProgressReporter("fastslam", quiet=quiet or as_json, unit="steps") as bar:
            result, paths = run_fastslam_to_dir(source, cfg, out, max_frames=max_frames, rig=rig,
                                                odometry=odometry, progress=bar)
        if result is None:  # a signal before the first frame; main() prints the one line
            return
        metrics = json.loads(paths["metrics"].read_text())
        if as_json:
            echo_json(metrics | {"out": str(out)})
            return
        if quiet:
            return
        line = (f"{len(result.t)} frames, {len(result.landmarks)} landmarks, "
                f"{metrics['updates_per_s']:.3g} particle-observation updates/s")
        if metrics.get("ate_mean") is not None:
            line += f", ATE {100 * metrics['ate_mean']:.2f} cm"
        if metrics.get("map_rmse") is not None:
            line += f", map RMSE {100 * metrics['map_rmse']:.2f} cm"
        typer.echo(line)
        typer.echo(f"wrote {out}")

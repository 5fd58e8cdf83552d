"""``stereoslam vo`` and ``stereoslam slam``: semi-dense direct stereo odometry / SLAM."""

from __future__ import annotations

from pathlib import Path

import typer


def _run(source: str, out: Path, slam: bool, max_frames: int | None, stereo_init: str, quiet: bool) -> None:
    from dataclasses import replace

    from stereoslam.pipeline.runs.vo import run_vo_to_dir
    from stereoslam.slam.direct.config import VOConfig

    cfg = replace(VOConfig(), stereo_init=stereo_init, slam=slam)
    res = run_vo_to_dir(source, cfg, out, max_frames=max_frames)
    if quiet:
        return
    typer.echo(f"{int(res.tracked.sum())}/{len(res.tracked)} frames tracked, "
               f"{res.n_keyframes} keyframes, {res.n_loop_closures} loop closures, "
               f"{len(res.cloud_xyz)} cloud points -> {out}")
    if res.gt_T_world_cam is not None and res.tracked.sum() >= 3:
        from stereoslam.geometry.trajectory import trajectory_error

        e = trajectory_error(res.T_world_cam, res.gt_T_world_cam)
        typer.echo(f"ATE RMSE {100 * e.ate_rmse_m:.2f} cm ({e.ate_percent:.3f} % of {e.path_length_m:.2f} m), "
                   f"RPE {100 * e.rpe_trans_rmse_m:.2f} cm / {e.rpe_rot_mean_deg:.3f} deg per frame")
    typer.echo(res.format_timing_table())


def _command(slam: bool):
    """The callback of ``stereoslam vo`` (``slam=False``) or ``stereoslam slam``: one option set for both."""

    def command(
        source: str = typer.Option(..., "--source", help="Stereo source spec (folder, KITTI/EuRoC, sim:room?...)."),
        out: Path = typer.Option(..., "--out", help="Output folder (trajectory.tum, cloud.ply, timing.json)."),
        max_frames: int = typer.Option(None, "--max-frames", min=1, help="Stop after N frames."),
        stereo_init: str = typer.Option("line", "--stereo-init", help="line | sgm | sad | gt"),
        quiet: bool = typer.Option(False, "--quiet", help="Print nothing."),
    ):
        _run(source, out, slam, max_frames, stereo_init, quiet)

    return command


def register(app: typer.Typer) -> None:
    app.command("vo", help="Semi-dense direct stereo visual odometry (LSD-SLAM style), odometry only.")(
        _command(slam=False))
    app.command("slam", help="Semi-dense direct stereo SLAM: odometry plus keyframe pose graph and loop closure.")(
        _command(slam=True))

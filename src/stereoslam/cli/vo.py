"""``stereoslam vo`` and ``stereoslam slam``: semi-dense direct stereo odometry / SLAM."""

from __future__ import annotations

from pathlib import Path

import typer


def _run(cmd: str, source: str, rig: Path | None, out: Path, max_frames: int | None, stereo_init: str,
         quiet: bool, as_json: bool, mono: bool = False) -> None:
    from dataclasses import asdict, replace

    from stereoslam._validate import check_output_dir
    from stereoslam.cli._console import ProgressReporter, echo_json
    from stereoslam.pipeline.runs._sources import frame_total, open_with_rig
    from stereoslam.pipeline.runs.vo import groundtruth_in_estimate_frame, run_vo_to_dir
    from stereoslam.slam.direct.config import VOConfig

    check_output_dir(out, "--out")
    cfg = replace(VOConfig(), stereo_init=stereo_init, slam=cmd == "slam")
    if mono:
        from stereoslam.errors import InputError
        from stereoslam.slam.direct.mono import MonoConfig

        cfg = MonoConfig(base=cfg)
        src = open_with_rig(source, rig, need_rig=False)
        if getattr(src, "rig", None) is None:
            raise InputError(f"--mono needs the camera intrinsics (f, cx, cy), but source {source!r} has no "
                             "calibration; give one with --rig FILE")
    else:
        src = open_with_rig(source, rig)
    with ProgressReporter(cmd, frame_total(src, max_frames), quiet=quiet or as_json) as bar:
        res = run_vo_to_dir(src, cfg, out, max_frames=max_frames, progress=lambda o: bar.advance())
    if res is None:  # a signal before the first frame; main() prints the one line
        return
    err = None
    if mono and res.gt_T_world_cam is not None and res.tracked.sum() >= 3:
        from stereoslam.slam.direct.mono import sim3_ate

        err = sim3_ate(res.T_world_cam, groundtruth_in_estimate_frame(res.T_world_cam, res.gt_T_world_cam))
    elif res.gt_T_world_cam is not None and res.tracked.sum() >= 3:
        from stereoslam.geometry.trajectory import trajectory_error

        err = trajectory_error(res.T_world_cam, groundtruth_in_estimate_frame(res.T_world_cam, res.gt_T_world_cam))
    if as_json:
        echo_json({"frames": len(res.tracked), "tracked": int(res.tracked.sum()), "keyframes": res.n_keyframes,
                   "loop_closures": res.n_loop_closures, "cloud_points": res.n_cloud_points, "out": str(out),
                   "mono": mono, "accuracy": None if err is None else (err if mono else asdict(err)),
                   "timing": res.timing_table()})
        return
    if quiet:
        return
    typer.echo(f"{int(res.tracked.sum())}/{len(res.tracked)} frames tracked, "
               f"{res.n_keyframes} keyframes, {res.n_loop_closures} loop closures, "
               f"{res.n_cloud_points} cloud points -> {out}")
    if err is not None and mono:
        typer.echo(f"ATE RMSE after Sim(3) alignment {100 * err['ate_rmse_m']:.2f} cm ({err['ate_percent']:.3f} % "
                   f"of {err['path_m']:.2f} m), scale {err['scale']:.4g} m per map unit")
    elif err is not None:
        typer.echo(f"ATE RMSE {100 * err.ate_rmse_m:.2f} cm ({err.ate_percent:.3f} % of {err.path_length_m:.2f} m), "
                   f"RPE {100 * err.rpe_trans_rmse_m:.2f} cm / {err.rpe_rot_mean_deg:.3f} deg per frame")
    typer.echo(res.format_timing_table())


def _command(cmd: str):
    """The callback of ``stereoslam vo`` or ``stereoslam slam``: one option set for both."""

    def command(
        source: str = typer.Option(..., "--source", "-s",
                                   help="Stereo source spec (folder, KITTI/EuRoC, bag, sim:room?...)."),
        rig: Path = typer.Option(None, "--rig", help="Rig file for a source without calibration (or to replace "
                                 "it); an unrectified rig is rectified first."),
        out: Path = typer.Option(..., "--out", "-o", help="Output folder (trajectory.tum, groundtruth.tum, "
                                 "keyframes.tum, cloud.ply, timing.json, config.json)."),
        max_frames: int = typer.Option(None, "--max-frames", "-n", min=1, help="Stop after N frames."),
        stereo_init: str = typer.Option("line", "--stereo-init", help="line | sgm | sad | gt"),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing (no progress, no summary)."),
        as_json: bool = typer.Option(False, "--json", help="Print the run summary as JSON on stdout."),
        mono: bool = typer.Option(False, "--mono", help="Monocular LSD-SLAM: left images only, random initial "
                                  "depth, Sim(3) keyframe graph; poses in an arbitrary scale (ATE after Sim(3) "
                                  "alignment)."),
    ):
        _run(cmd, source, rig, out, max_frames, stereo_init, quiet, as_json, mono)

    return command


def register(app: typer.Typer) -> None:
    app.command("vo", help="Semi-dense direct stereo visual odometry (LSD-SLAM style), odometry only.")(
        _command("vo"))
    app.command("slam", help="Semi-dense direct stereo SLAM: odometry plus keyframe pose graph and loop closure.")(
        _command("slam"))

"""``stereoslam calibrate``: chessboard calibration of one camera or a stereo rig."""

from __future__ import annotations

from pathlib import Path

import typer


def expand_images(spec: str, what: str) -> list[Path]:
    """Image files of a glob, a folder, or one file (sorted by name)."""
    import glob

    from stereoslam.errors import InputError

    suffixes = {".png", ".pgm", ".ppm", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp"}
    p = Path(spec)
    if p.is_dir():
        files = sorted(f for f in p.iterdir() if f.suffix.lower() in suffixes)
    elif p.is_file():
        files = [p]
    else:
        files = sorted(Path(f) for f in glob.glob(spec))
    if not files:
        raise InputError(f"{what}: no images match {spec!r}")
    return files


#: Figure formats of ``--report`` (matplotlib picks the format by suffix).
_REPORT_SUFFIXES = (".png", ".pdf", ".svg")


def register(app: typer.Typer) -> None:
    @app.command("calibrate")
    def calibrate(
        left: str = typer.Option(..., "--left", help="Left (or single-camera) images: glob, folder or file."),
        right: str = typer.Option(None, "--right", help="Right images (glob or folder); omit for one camera."),
        board: str = typer.Option("9x6", "--board", help="Inner corners, cols x rows, e.g. 9x6."),
        square: float = typer.Option(0.025, "--square", help="Square size in metres."),
        out: Path = typer.Option(
            ..., "--out", "-o", help="Output YAML (OpenCV FileStorage rig; ROS camera_info for one camera)."
        ),
        report: Path = typer.Option(None, "--report", help="Write the coverage/error figure here (PNG)."),
        detector: str = typer.Option("auto", "--detector", help="auto, classic or sb."),
        k3: bool = typer.Option(False, "--k3", help="Also estimate k3 (kept 0 by default, as Bouguet's toolbox)."),
        zero_tangent: bool = typer.Option(False, "--zero-tangent", help="Keep p1 = p2 = 0 (radial only)."),
        refine: bool = typer.Option(True, "--refine/--no-refine", help="Joint stereo refinement."),
        min_views: int = typer.Option(3, "--min-views", help="Fewest usable views."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress."),
    ):
        """Calibrate from chessboard images (Zhang's method); stereo when --right is given."""
        from stereoslam._validate import check_output_file
        from stereoslam.camera.calibrate import CalibrationConfig, StereoCalibration, calibrate_images
        from stereoslam.camera.chessboard import BoardSpec, DetectConfig
        from stereoslam.cli._console import ProgressReporter
        from stereoslam.errors import InputError

        check_output_file(out, "--out")
        if report is not None:
            check_output_file(report, "--report", _REPORT_SUFFIXES)
        cfg = CalibrationConfig(board=BoardSpec.parse(board, square), min_views=min_views, fix_k3=not k3,
                                zero_tangent=zero_tangent, refine_stereo=refine)
        det = DetectConfig(method=detector)
        lf = expand_images(left, "--left")
        rf = expand_images(right, "--right") if right is not None else None
        if rf is not None and len(rf) != len(lf):
            raise InputError(f"--left matches {len(lf)} images but --right matches {len(rf)}; they must pair up")
        names = [f.name for f in lf]
        with ProgressReporter("chessboards", len(lf) + len(rf or ()), quiet=quiet, unit="images") as bar:
            result = calibrate_images(lf, rf, cfg, det, names=names, progress=bar)
        if isinstance(result, StereoCalibration):
            from stereoslam.io.rig_yaml import write_rig

            write_rig(out, result.rig)
            _print_stereo(result)
        else:
            from stereoslam.io.rig_yaml import write_camera_info

            write_camera_info(out, result.camera, name=Path(left).stem or "camera")
            _print_camera("camera", result)
        _print_dropped(result.dropped)
        if report is not None:
            from stereoslam.camera.report import calibration_report

            calibration_report(result, report)
            typer.echo(f"report: {report}")
        typer.echo(f"wrote {out}")


def _print_camera(name, cal) -> None:
    import numpy as np

    from stereoslam.camera.report import coverage_grid

    c = cal.camera
    cover = 100.0 * float((coverage_grid(cal.image_points, c.size) > 0).mean())
    typer.echo(
        f"{name}: rms {cal.rms:.3f} px over {len(cal.used)} views; fx {c.fx:.2f} fy {c.fy:.2f} "
        f"cx {c.cx:.2f} cy {c.cy:.2f}; dist {np.array2string(c.dist, precision=5)}; "
        f"corners cover {cover:.0f}% of an 8x6 grid"
    )


def _print_stereo(res) -> None:
    import numpy as np

    _print_camera("left", res.left)
    _print_camera("right", res.right)
    T = res.rig.T_right_left
    ang = float(np.degrees(np.arccos(np.clip((np.trace(T[:3, :3]) - 1) / 2, -1, 1))))
    typer.echo(
        f"stereo: rms {res.rms:.3f} px over {len(res.used)} pairs; baseline {res.rig.baseline:.5f} m; "
        f"rotation {ang:.3f} deg; T {np.array2string(T[:3, 3], precision=5)}"
    )


def _print_dropped(dropped) -> None:
    for name, why in dropped.items():
        typer.echo(f"dropped {name}: {why}")

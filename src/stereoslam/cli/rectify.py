"""``stereoslam rectify``: undistort and rectify image pairs with a calibrated rig."""

from __future__ import annotations

from pathlib import Path

import typer


def _open(left: str, right: str | None):
    """``(pairs, source_rig, total)``: an iterator of ``(name, left_image, right_image)`` for two
    files, two folders/globs or one dataset source spec, the rig the source knows (or None), and
    the number of pairs when known."""
    from stereoslam.io.images import read_image
    from stereoslam.io.sources import open_source

    if right is not None and Path(left).is_file() and Path(right).is_file():
        return iter([(Path(left).stem, read_image(left), read_image(right))]), None, 1
    src = open_source(left, right) if right is not None else open_source(left)

    def pairs():
        with src:
            for i, pair in enumerate(src):
                name = Path(pair.name).stem if getattr(pair, "name", None) else f"{i:06d}"
                yield name, pair.left, pair.right

    try:
        total = len(src)
    except TypeError:
        total = None
    return pairs(), getattr(src, "rig", None), total


def register(app: typer.Typer) -> None:
    @app.command("rectify")
    def rectify(
        left: str = typer.Argument(..., help="Left image, folder or glob; or a dataset source spec."),
        right: str = typer.Argument(None, help="Right image, folder or glob (omit for a source spec)."),
        rig: Path = typer.Option(
            None, "--rig", help="Calibrated rig: stereoslam or OpenCV YAML, or a ROS camera_info pair "
            "LEFT.yaml,RIGHT.yaml; default: the source's own rig."
        ),
        out: Path = typer.Option(..., "--out", "-o", "--out-dir",
                                 help="Output folder (left/, right/, rig files, rectify.json)."),
        method: str = typer.Option("fusiello", "--method", help="fusiello (Fusiello-Trucco-Verri) or opencv."),
        alpha: float = typer.Option(0.0, "--alpha", help="0: only valid pixels; 1: keep all source pixels."),
        max_frames: int = typer.Option(None, "--max-frames", min=1, help="Stop after this many pairs."),
        as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON on stdout."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress and no summary line."),
    ):
        """Undistort + rectify pairs; writes the rectified images and rigs.

        OUT gets left/ and right/ (PNG), rig_rectified.yaml (the rectified rig), stereo_calib.yaml
        (OpenCV: the source rig with R1, R2, P1, P2, Q), camera_info/left.yaml and right.yaml
        (ROS: K, D with R, P) and rectify.json (the same matrices and the valid regions).
        """
        from stereoslam._validate import check_output_dir
        from stereoslam.camera.rectify import rectify_stereo
        from stereoslam.cli._console import ProgressReporter, echo_json
        from stereoslam.errors import InputError
        from stereoslam.io.images import write_image
        from stereoslam.io.jsonfile import write_json
        from stereoslam.io.rig_yaml import read_rig, write_rig

        check_output_dir(out, "--out")
        pairs, known_rig, total = _open(left, right)
        if rig is not None:
            source_rig = read_rig(rig)
        elif known_rig is not None:
            source_rig = known_rig
        else:
            raise InputError(f"{left}: this source carries no calibration; pass --rig rig.yaml")
        rect = rectify_stereo(source_rig, method=method, alpha=alpha)
        out.mkdir(parents=True, exist_ok=True)
        write_rig(out / "rig_rectified.yaml", rect.rig)
        write_rig(out / "stereo_calib.yaml", source_rig, format="opencv", rectification=rect)
        write_rig(out / "camera_info", source_rig, format="ros", rectification=rect)
        if total is not None and max_frames is not None:
            total = min(total, max_frames)
        n = 0
        with ProgressReporter("rectify", total, quiet=quiet, unit="pairs") as progress:
            for name, lim, rim in pairs:
                lr, rr = rect.apply(lim, rim)
                write_image(out / "left" / f"{name}.png", lr)
                write_image(out / "right" / f"{name}.png", rr)
                n += 1
                progress.update(n)
                if max_frames is not None and n >= max_frames:
                    break
        summary = {
            "rig": str(rig) if rig is not None else "from the source", "method": method, "alpha": alpha,
            "left": left, "right": right, "pairs": n, "size": list(rect.size),
            "f": rect.rig.f, "cx": rect.rig.cx, "cy": rect.rig.cy, "baseline": rect.rig.baseline,
            "roi_left": list(rect.roi1), "roi_right": list(rect.roi2),
            "R1": rect.R1, "R2": rect.R2, "P1": rect.P1, "P2": rect.P2, "Q": rect.Q,
        }
        write_json(out / "rectify.json", summary)
        if as_json:
            echo_json(summary)
        elif not quiet:
            typer.echo(
                f"rectified {n} pairs ({method}, alpha {alpha}): f {rect.rig.f:.2f} px, cx {rect.rig.cx:.2f}, "
                f"cy {rect.rig.cy:.2f}, baseline {rect.rig.baseline:.5f} m -> {out}"
            )

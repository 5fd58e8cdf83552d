"""``stereoslam rectify``: undistort and rectify image pairs with a calibrated rig."""

from __future__ import annotations

from pathlib import Path

import typer


def _open(left: str, right: str | None):
    """``(pairs, source_rig)``: an iterator of ``(name, left_image, right_image)`` for two files,
    two folders/globs or one dataset source spec, and the rig the source knows (or None)."""
    from stereoslam.io.images import read_image
    from stereoslam.io.sources import open_source

    if right is not None and Path(left).is_file() and Path(right).is_file():
        return iter([(Path(left).stem, read_image(left), read_image(right))]), None
    src = open_source(left, right) if right is not None else open_source(left)

    def pairs():
        with src:
            for i, pair in enumerate(src):
                name = Path(pair.name).stem if getattr(pair, "name", None) else f"{i:06d}"
                yield name, pair.left, pair.right

    return pairs(), getattr(src, "rig", None)


def register(app: typer.Typer) -> None:
    @app.command("rectify")
    def rectify(
        left: str = typer.Argument(..., help="Left image, folder or glob; or a dataset source spec."),
        right: str = typer.Argument(None, help="Right image, folder or glob (omit for a source spec)."),
        rig: Path = typer.Option(
            None, "--rig", help="Calibrated rig YAML (from `stereoslam calibrate`); default: the source's own rig."
        ),
        out_dir: Path = typer.Option(..., "--out-dir", help="Output folder (left/, right/, rig_rectified.yaml)."),
        method: str = typer.Option("fusiello", "--method", help="fusiello (Fusiello-Trucco-Verri) or opencv."),
        alpha: float = typer.Option(0.0, "--alpha", help="0: only valid pixels; 1: keep all source pixels."),
        limit: int = typer.Option(0, "--limit", min=0, help="Stop after this many pairs (0 = all)."),
    ):
        """Undistort + rectify pairs; writes the rectified rig beside the images."""
        import json

        from stereoslam.camera.rectify import rectify_stereo
        from stereoslam.errors import InputError
        from stereoslam.io.images import write_image
        from stereoslam.io.rig_yaml import read_rig, write_rig

        pairs, known_rig = _open(left, right)
        if rig is not None:
            source_rig = read_rig(rig)
        elif known_rig is not None:
            source_rig = known_rig
        else:
            raise InputError(f"{left}: this source carries no calibration; pass --rig rig.yaml")
        rect = rectify_stereo(source_rig, method=method, alpha=alpha)
        out_dir.mkdir(parents=True, exist_ok=True)
        write_rig(out_dir / "rig_rectified.yaml", rect.rig)
        (out_dir / "rectify.json").write_text(json.dumps(
            {"rig": str(rig) if rig is not None else "from the source", "method": method, "alpha": alpha,
             "left": left, "right": right,
             "f": rect.rig.f, "cx": rect.rig.cx, "cy": rect.rig.cy, "baseline": rect.rig.baseline,
             "roi_left": list(rect.roi1), "roi_right": list(rect.roi2)}, indent=2))
        n = 0
        for name, lim, rim in pairs:
            lr, rr = rect.apply(lim, rim)
            write_image(out_dir / "left" / f"{name}.png", lr)
            write_image(out_dir / "right" / f"{name}.png", rr)
            n += 1
            if limit and n >= limit:
                break
        typer.echo(
            f"rectified {n} pairs ({method}, alpha {alpha}): f {rect.rig.f:.2f} px, cx {rect.rig.cx:.2f}, "
            f"cy {rect.rig.cy:.2f}, baseline {rect.rig.baseline:.5f} m -> {out_dir}"
        )

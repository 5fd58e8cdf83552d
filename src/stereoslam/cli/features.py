"""``stereoslam features IMAGE``: corners of one image to CSV (and an overlay PNG)."""

from __future__ import annotations

from pathlib import Path

import typer

from stereoslam.cli._params import parse_params

#: the keys of :data:`stereoslam.features.DETECTORS` (kept literal: importing the detectors loads numba)
DETECTOR_NAMES = ("prewitt", "harris", "shi-tomasi")


def draw_points(image, uv, colour=(255, 64, 0), radius: int = 3):
    """RGB copy of ``image`` with a circle at each ``(u, v)``."""
    import cv2
    import numpy as np

    rgb = np.dstack([image] * 3) if image.ndim == 2 else image.copy()
    rgb = np.ascontiguousarray(rgb)
    for u, v in np.rint(uv).astype(int):
        cv2.circle(rgb, (int(u), int(v)), radius, colour, 1, lineType=cv2.LINE_AA)
    return rgb


def register(app: typer.Typer) -> None:
    @app.command("features")
    def features(
        image: Path = typer.Argument(..., help="Image file (colour is converted to grey)."),
        detector: str = typer.Option("prewitt", "--detector", "-d", help=f"One of: {', '.join(DETECTOR_NAMES)}."),
        max_corners: int = typer.Option(None, "--max", help="Keep at most N strongest corners."),
        out: Path = typer.Option(None, "--out", "-o", help="CSV of u, v, score (and descriptor)."),
        png: Path = typer.Option(None, "--png", help="Overlay PNG with the corners drawn."),
        param: list[str] = typer.Option(None, "--param", "-p", help="Detector field KEY=VALUE (repeatable), "
                                        "e.g. -p edge_threshold=64 -p quality_level=0.05."),
        descriptor: bool = typer.Option(False, "--census", help="Add the 9x7 census code of each corner."),
    ):
        """Detect corners (Prewitt-AND of Kalomiros and Lygouras, Harris-Stephens as in ChipVision2,
        Shi-Tomasi as in "Stereo Calculation of Significant Points Using a FPGA")."""
        import time

        from stereoslam._validate import check_output_file
        from stereoslam.errors import InputError
        from stereoslam.features import detect_corners
        from stereoslam.io.features_io import FeatureFrame, write_features_csv
        from stereoslam.io.images import IMAGE_SUFFIXES, read_image, write_image

        if out is not None:
            check_output_file(out, "--out")
        if png is not None:
            check_output_file(png, "--png", IMAGE_SUFFIXES)
        if detector not in DETECTOR_NAMES:
            raise InputError(f"--detector must be one of {', '.join(DETECTOR_NAMES)}; got {detector!r}")
        if max_corners is not None and max_corners < 0:
            raise InputError(f"--max must be >= 0; got {max_corners}")
        img = read_image(image, mode="gray")
        t0 = time.perf_counter()
        feats = detect_corners(img, detector, max_corners=max_corners, **parse_params(param))
        ms = (time.perf_counter() - t0) * 1e3
        if descriptor:
            from stereoslam.stereo.sparse import census_at

            feats = feats.with_descriptor(census_at(img, feats.uv))
        if out is not None:
            write_features_csv(out, FeatureFrame.from_features(feats))
        if png is not None:
            write_image(png, draw_points(img, feats.uv))
        typer.echo(f"{len(feats)} {detector} corners in {ms:.1f} ms"
                   + (f" -> {out}" if out else "") + (f", {png}" if png else ""))

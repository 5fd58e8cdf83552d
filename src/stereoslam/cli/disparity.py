"""``stereoslam disparity LEFT RIGHT``: dense disparity of a rectified pair to PFM, KITTI PNG or NPY."""

from __future__ import annotations

from pathlib import Path

import typer

from stereoslam.cli._params import parse_param
from stereoslam.stereo.methods import METHODS as METHOD_NAMES  # the matcher table (light: no numba)


def register(app: typer.Typer) -> None:
    @app.command("disparity")
    def disparity(
        left: Path = typer.Argument(..., help="Left rectified image (grey or colour)."),
        right: Path = typer.Argument(..., help="Right rectified image."),
        method: str = typer.Option("sgm", "--method", "-m", help=f"One of: {', '.join(METHOD_NAMES)}."),
        max_disparity: int = typer.Option(64, "--max-disparity", "-D", help="Exclusive upper bound of d."),
        min_disparity: int = typer.Option(0, "--min-disparity", help="Smallest searched d."),
        out: Path = typer.Option(None, "--out", "-o", help="Write the disparity, format by suffix: .pfm "
                                 "(inf = invalid), .png (KITTI 16-bit, d*256, 0 = invalid, d < 256) or .npy "
                                 "(float32, NaN = invalid)."),
        png: Path = typer.Option(None, "--png", help="Write a colour-mapped picture (PNG, not a disparity file)."),
        roi: str = typer.Option(None, "--roi", help="Region x,y,w,h to compute (rest invalid)."),
        param: list[str] = typer.Option(None, "--param", "-p", help="Method parameter KEY=VALUE (repeatable), "
                                        "e.g. -p window=9 -p census_window=9x7 -p lr_check=cost."),
        gt: Path = typer.Option(None, "--gt", help="Ground-truth disparity (.pfm, KITTI .png or .npy): also "
                                "print bad-T and D1 figures."),
        gt_scale: float = typer.Option(None, "--gt-scale", help="The --gt file is an 8-bit PNG holding d*S "
                                       "(older Middlebury: 16, 8, 4 or 3)."),
        as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON on stdout."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors (and --json)."),
    ):
        """Compute a left-referenced disparity map (x_right = x_left - d) of a rectified pair."""
        import dataclasses
        import time

        import numpy as np

        from stereoslam._validate import check_output_file
        from stereoslam.errors import InputError
        from stereoslam.io.disparity_file import DISPARITY_SUFFIXES, read_disparity_file, write_disparity_file
        from stereoslam.io.images import IMAGE_SUFFIXES, read_image
        from stereoslam.stereo import compute_disparity, make_config

        if out is not None:  # refuse an output that cannot be written before the work
            check_output_file(out, "--out", DISPARITY_SUFFIXES)
        if png is not None:
            check_output_file(png, "--png", IMAGE_SUFFIXES)
        gt_disp = None if gt is None else read_disparity_file(gt, scale=gt_scale)
        params = dict(parse_param(p) for p in (param or []))
        cfg = make_config(method, None, **params)
        roi_t = None
        if roi:
            try:
                roi_t = tuple(int(v) for v in roi.split(","))
            except ValueError:
                raise InputError(f"--roi expects x,y,w,h; got {roi!r}") from None
        L = read_image(left, mode="any")
        R = read_image(right, mode="any")
        t0 = time.perf_counter()
        disp = compute_disparity(L, R, method, min_disparity, max_disparity, roi=roi_t, config=cfg)
        ms = (time.perf_counter() - t0) * 1e3
        written = {}
        if out is not None:
            written["disparity"] = str(write_disparity_file(out, disp))
        if png is not None:
            from stereoslam.io.colormap import write_disparity_png

            written["png"] = str(write_disparity_png(png, disp, vmin=min_disparity, vmax=max_disparity - 1))
        summary = {
            "method": method,
            "shape": list(disp.shape),
            "min_disparity": min_disparity,
            "max_disparity": max_disparity,
            "density_percent": round(float(np.isfinite(disp).mean() * 100), 3),
            "time_ms": round(ms, 2),
            "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(cfg).items()},
            "written": written,
        }
        if gt_disp is not None:
            from stereoslam.stereo.metrics import evaluate_disparity

            summary["metrics"] = evaluate_disparity(disp, gt_disp).as_dict()
        if as_json:
            from stereoslam.cli._console import echo_json

            echo_json(summary)
            return
        if quiet:
            return
        typer.echo(f"{method}: {disp.shape[1]}x{disp.shape[0]}, d in [{min_disparity}, {max_disparity}), "
                   f"density {summary['density_percent']:.1f} %, {ms:.1f} ms")
        if "metrics" in summary:
            a = summary["metrics"]["all"]
            typer.echo("  all GT pixels: " + ", ".join(f"{k} {v:.2f}" for k, v in a.items()))
        for kind, path in written.items():
            typer.echo(f"  wrote {kind}: {path}")

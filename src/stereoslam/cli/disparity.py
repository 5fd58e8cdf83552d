"""``stereoslam disparity LEFT RIGHT``: dense disparity of a rectified pair to PFM / PNG."""

from __future__ import annotations

import json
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
        out: Path = typer.Option(None, "--out", "-o", help="Write the disparity as PFM (inf = invalid)."),
        png: Path = typer.Option(None, "--png", help="Write a colour-mapped PNG."),
        roi: str = typer.Option(None, "--roi", help="Region x,y,w,h to compute (rest invalid)."),
        param: list[str] = typer.Option(None, "--param", "-p", help="Method parameter KEY=VALUE (repeatable), "
                                        "e.g. -p window=9 -p census_window=9x7 -p lr_check=cost."),
        gt: Path = typer.Option(None, "--gt", help="Ground-truth PFM: also print bad-T figures."),
        as_json: bool = typer.Option(False, "--json", help="Print a JSON summary."),
    ):
        """Compute a left-referenced disparity map (x_right = x_left - d) of a rectified pair."""
        import dataclasses
        import time

        import numpy as np

        from stereoslam.errors import InputError
        from stereoslam.io.images import read_image
        from stereoslam.stereo import compute_disparity, make_config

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
            from stereoslam.io.pfm import write_disparity

            written["pfm"] = str(write_disparity(out, disp))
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
        if gt is not None:
            from stereoslam.io.pfm import read_disparity
            from stereoslam.stereo.metrics import evaluate_disparity

            summary["metrics"] = evaluate_disparity(disp, read_disparity(gt)).as_dict()
        if as_json:
            typer.echo(json.dumps(summary, indent=2, default=float))
            return
        typer.echo(f"{method}: {disp.shape[1]}x{disp.shape[0]}, d in [{min_disparity}, {max_disparity}), "
                   f"density {summary['density_percent']:.1f} %, {ms:.1f} ms")
        if "metrics" in summary:
            a = summary["metrics"]["all"]
            typer.echo("  all GT pixels: " + ", ".join(f"{k} {v:.2f}" for k, v in a.items()))
        for kind, path in written.items():
            typer.echo(f"  wrote {kind}: {path}")

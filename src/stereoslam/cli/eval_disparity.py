"""``stereoslam eval-disparity EST.pfm GT.pfm``: Middlebury-style error figures."""

from __future__ import annotations

import json
from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("eval-disparity")
    def eval_disparity(
        est: Path = typer.Argument(..., help="Estimated disparity (PFM; inf/NaN = invalid)."),
        gt: Path = typer.Argument(..., help="Ground-truth disparity (PFM; inf = unknown)."),
        mask: Path = typer.Option(None, "--mask", help="Evaluate only where this PNG is non-zero."),
        as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    ):
        """Print bad-0.5/1/2/4, avgerr, rms and density over all GT pixels and over valid ones."""
        from stereoslam.io.images import read_image
        from stereoslam.io.pfm import read_disparity
        from stereoslam.stereo.metrics import evaluate_disparity

        m = None if mask is None else read_image(mask, mode="gray") > 0
        res = evaluate_disparity(read_disparity(est), read_disparity(gt), mask=m)
        if as_json:
            typer.echo(json.dumps(res.as_dict(), indent=2))
            return
        from rich.console import Console
        from rich.table import Table

        table = Table(title=f"{est.name} vs {gt.name}")
        table.add_column("pixels")
        keys = list(res.all)
        for k in keys:
            table.add_column(k.replace("bad", "bad-") + (" %" if k.startswith(("bad", "dens")) else " px"),
                             justify="right")
        for name, d in (("all GT", res.all), ("valid only", res.valid)):
            table.add_row(name, *(f"{d[k]:.2f}" for k in keys))
        Console().print(table)

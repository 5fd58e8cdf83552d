"""``stereoslam eval-disparity EST GT``: Middlebury bad-N and KITTI D1 error figures."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("eval-disparity")
    def eval_disparity(
        est: Path = typer.Argument(..., help="Estimated disparity: .pfm (inf = invalid), KITTI 16-bit .png "
                                   "(d*256, 0 = invalid) or .npy (NaN = invalid)."),
        gt: Path = typer.Argument(..., help="Ground-truth disparity, same formats (KITTI disp_occ_0 PNGs too)."),
        mask: Path = typer.Option(None, "--mask", help="Evaluate only where this PNG is non-zero."),
        gt_scale: float = typer.Option(None, "--gt-scale", help="GT is an 8-bit PNG holding d*S, 0 = unknown "
                                       "(older Middlebury: tsukuba 16, venus 8, 2003 4, 2005/2006 3)."),
        out: Path = typer.Option(None, "--out", "-o", help="Also write the figures as strict JSON here."),
        as_json: bool = typer.Option(False, "--json", help="Print the figures as JSON on stdout."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="Print no table."),
    ):
        """Print bad-0.5/1/2/4, KITTI D1, avgerr, rms and density over all GT pixels (raw: an invalid
        estimate counts as bad) and over the pixels with an estimate."""
        from stereoslam._validate import check_output_file
        from stereoslam.io.disparity_file import read_disparity_file
        from stereoslam.io.images import read_image
        from stereoslam.stereo.metrics import evaluate_disparity

        if out is not None:
            check_output_file(out, "--out")
        m = None if mask is None else read_image(mask, mode="gray") > 0
        res = evaluate_disparity(read_disparity_file(est), read_disparity_file(gt, scale=gt_scale), mask=m)
        if out is not None:
            from stereoslam.io.jsonfile import write_json

            write_json(out, res.as_dict())
        if as_json:
            from stereoslam.cli._console import echo_json

            echo_json(res.as_dict())
            return
        if quiet:
            return
        from rich import box
        from rich.console import Console
        from rich.table import Table

        keys = list(res.all)
        table = Table(title=f"{est.name} vs {gt.name}", box=box.SIMPLE_HEAD, pad_edge=False,
                      caption=f"bad-N, D1 (KITTI: > 3 px and > 5 %) and density in %, avgerr and rms in px; "
                              f"{res.n_gt} GT pixels, {res.n_valid} with an estimate")
        table.add_column("pixels", no_wrap=True)
        for k in keys:
            table.add_column(k.replace(".0", "").replace("bad", "bad-").replace("d1", "D1")
                             .replace("density", "dens"), justify="right", no_wrap=True)
        for name, d in (("all (raw)", res.all), ("valid only", res.valid)):
            table.add_row(name, *(f"{d[k]:.2f}" for k in keys))
        Console().print(table)
        if out is not None:
            typer.echo(f"wrote {out}")

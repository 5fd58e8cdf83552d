"""``stereoslam sparse LEFT RIGHT``: sparse census stereo of significant points ("Stereo Calculation
of Significant Points Using a FPGA")."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("sparse")
    def sparse(
        left: Path = typer.Argument(..., help="Left rectified image."),
        right: Path = typer.Argument(..., help="Right rectified image."),
        detector: str = typer.Option("shi-tomasi", "--detector", "-d", help="prewitt, harris or shi-tomasi."),
        max_disparity: int = typer.Option(64, "--max-disparity", "-D", help="Exclusive upper bound of d: "
                                           "d in [min, max), as `disparity`."),
        min_disparity: int = typer.Option(0, "--min-disparity", help="Smallest searched d."),
        max_corners: int = typer.Option(3000, "--max", help="At most N points per image."),
        candidates: str = typer.Option("all", "--candidates", help="'all' pixels of the scanline or "
                                       "'points' of the right image."),
        rig: Path = typer.Option(None, "--rig", help="Rectified rig YAML: adds X, Y, Z columns (metres)."),
        out: Path = typer.Option(None, "--out", "-o",
                                 help="CSV: frame, timestamp, u, v, d, [X, Y, Z], score, descriptor."),
        npz: Path = typer.Option(None, "--npz", help="Also write the NPZ stream file."),
        png: Path = typer.Option(None, "--png", help="Overlay PNG of the accepted points."),
        param: list[str] = typer.Option(None, "--param", "-p", help="Detector field KEY=VALUE (repeatable)."),
        gt: Path = typer.Option(None, "--gt", help="Ground-truth disparity (.pfm, KITTI 16-bit .png or .npy): "
                                "print the share within 1 px."),
        gt_scale: float = typer.Option(None, "--gt-scale", help="The --gt file is an 8-bit PNG holding d*S "
                                       "(older Middlebury: 16, 8, 4 or 3)."),
    ):
        """Match significant left points along the scanline by census Hamming distance."""
        import time

        import numpy as np

        from stereoslam._validate import check_output_file
        from stereoslam.cli.features import draw_points, parse_params
        from stereoslam.errors import InputError
        from stereoslam.features.detect import make_config
        from stereoslam.io.features_io import FeatureFrame, write_features_csv, write_features_npz
        from stereoslam.io.images import IMAGE_SUFFIXES, read_image, write_image
        from stereoslam.stereo.sparse import SPARSE_SHI_TOMASI, SparseStereoConfig, match_sparse

        if out is not None:
            check_output_file(out, "--out")
        if npz is not None:
            check_output_file(npz, "--npz", (".npz",))
        if png is not None:
            check_output_file(png, "--png", IMAGE_SUFFIXES)
        if max_corners < 0:
            raise InputError(f"--max must be >= 0; got {max_corners}")
        the_rig = None
        if rig is not None:
            from stereoslam.io.rig_yaml import read_rig

            the_rig = read_rig(rig)
            if not the_rig.rectified:
                raise InputError(f"{rig} describes an unrectified rig; rectify first (stereoslam rectify)")
        L = read_image(left, mode="gray")
        R = read_image(right, mode="gray")
        if the_rig is not None:
            from stereoslam.types import check_rig_size

            check_rig_size(the_rig, L.shape, str(left))
        overrides = parse_params(param)
        base = SPARSE_SHI_TOMASI if detector == "shi-tomasi" else None
        det_cfg = make_config(detector, base, **overrides)
        t0 = time.perf_counter()
        m = match_sparse(L, R, detector=detector, min_disparity=min_disparity, max_disparity=max_disparity,
                         config=SparseStereoConfig(candidates=candidates), detector_config=det_cfg,
                         max_corners=max_corners)
        ms = (time.perf_counter() - t0) * 1e3
        frame = FeatureFrame.from_matches(m, the_rig)
        if out is not None:
            write_features_csv(out, frame)
        if npz is not None:
            write_features_npz(npz, frame)
        if png is not None:
            write_image(png, draw_points(L, m.uv))
        msg = f"{len(m)} of {m.n_points} points matched in {ms:.1f} ms"
        if gt is not None:
            from stereoslam.io.disparity_file import read_disparity_file

            g = read_disparity_file(gt, scale=gt_scale)
            if g.shape != L.shape:
                raise InputError(f"--gt map shape {g.shape} differs from the images' {L.shape}")
            gv = g[m.uv[:, 1].astype(int), m.uv[:, 0].astype(int)]
            ok = np.isfinite(gv)
            frac = float(np.mean(np.abs(m.disparity[ok] - gv[ok]) <= 1.0)) if ok.any() else float("nan")
            msg += f"; {100 * frac:.1f} % of {int(ok.sum())} with ground truth within 1 px"
        typer.echo(msg + (f" -> {out}" if out else ""))

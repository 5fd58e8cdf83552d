"""``stereoslam sim room``: render a simulated stereo sequence and write it as a dataset folder."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import typer

from stereoslam.cli._groups import add_group


class PathKind(StrEnum):
    circle = "circle"
    figure8 = "figure8"
    straight = "straight"
    random = "random"


class DatasetFormat(StrEnum):
    kitti = "kitti"
    euroc = "euroc"


def register(app: typer.Typer) -> None:
    sim = add_group(app, "sim", "Synthetic worlds with exact ground truth.")

    @sim.command("room")
    def room(
        out: Path = typer.Option(..., "--out", "-o", help="Output dataset folder."),
        # the length of the simulated sequence (the sim:room?frames= key), not "stop after N" of
        # an existing source: that is --max-frames of the commands that read one
        frames: int = typer.Option(None, "--frames", help="Length of the simulated sequence in frames "
                                   "(default: all of --rounds; as sim:room?frames=N)."),
        path: PathKind = typer.Option(PathKind.circle, "--path", help="Robot path."),
        size: str = typer.Option("320x240", "--size", help="Image size WIDTHxHEIGHT."),
        fmt: DatasetFormat = typer.Option(DatasetFormat.kitti, "--format", help="Dataset layout."),
        rounds: float = typer.Option(2.0, "--rounds", help="Rounds of the path when --frames is not given."),
        rate: float = typer.Option(10.0, "--rate", help="Frame rate, Hz."),
        speed: float = typer.Option(0.15, "--speed", help="Robot speed, m/s."),
        seed: int = typer.Option(0, "--seed", help="Seed of textures, posters, random path and noise."),
        noise: float = typer.Option(0.0, "--noise", help="Gaussian pixel noise, grey levels."),
        exposure: float = typer.Option(0.0, "--exposure", help="Per-frame log-exposure change (std)."),
        gain: float = typer.Option(1.0, "--gain", help="Right-image gain (left/right mismatch)."),
        vignetting: float = typer.Option(0.0, "--vignetting", help="cos^4 vignetting strength, 0..1."),
        supersample: int = typer.Option(1, "--supersample", help="s x s rays per pixel."),
        baseline: float = typer.Option(0.12, "--baseline", help="Stereo baseline, m."),
        sequence: str = typer.Option("00", "--sequence", help="KITTI sequence number."),
        disparity: bool = typer.Option(False, "--disparity", help="Also write exact disparity (PFM)."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing sequence."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress."),
    ):
        """Render Kalomiros and Lygouras's room along a robot path; write KITTI or EuRoC with ground truth."""
        import time

        from stereoslam._validate import check_output_dir
        from stereoslam.cli._console import ProgressReporter
        from stereoslam.sim.export import export_dataset
        from stereoslam.sim.source import SimSource, SimSpec, parse_size

        check_output_dir(out, "--out")
        spec = SimSpec(frames=frames, size=parse_size(size), path=path.value, rounds=rounds, rate=rate,
                       speed=speed, seed=seed, noise=noise, exposure=exposure, gain=gain,
                       vignetting=vignetting, supersample=supersample, baseline=baseline)
        source = SimSource(spec)
        t0 = time.perf_counter()
        n = len(source)
        kw = {"disparity": disparity, "overwrite": overwrite}
        if fmt is DatasetFormat.kitti:
            kw["sequence"] = sequence
        with ProgressReporter("sim room", n, quiet=quiet) as bar:
            # export_dataset reports the index of the frame just written
            where = export_dataset(source, out, fmt.value, progress=lambda i, total: bar.update(i + 1, total), **kw)
        typer.echo(f"wrote {bar.done} frames ({source.describe()}) as {fmt.value} to {where} "
                   f"in {time.perf_counter() - t0:.1f} s")

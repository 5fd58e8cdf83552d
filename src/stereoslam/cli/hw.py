"""``stereoslam hw estimate`` and ``stereoslam hw vectors``: resource estimates and HDL test
vectors of the hardware-faithful streaming blocks."""

from __future__ import annotations

from pathlib import Path

import typer

from stereoslam.cli._groups import add_group
from stereoslam.cli._params import parse_params


def register(app: typer.Typer) -> None:
    hw = add_group(app, "hw", "Hardware-faithful streaming models: resource estimates and HDL test vectors.")

    @hw.command("estimate")
    def estimate(
        block: str = typer.Option(..., "--block", help="sad, census, prewitt, harris, mldp or colour."),
        width: int = typer.Option(..., "--width", help="Image width, pixels."),
        height: int = typer.Option(..., "--height", help="Image height, pixels."),
        max_disparity: int = typer.Option(None, "--max-disparity", "-D",
                                          help="Stereo blocks: exclusive upper bound of d (default 64), as "
                                               "`stereoslam disparity --max-disparity`."),
        min_disparity: int = typer.Option(None, "--min-disparity",
                                          help="Stereo blocks: smallest searched d (default 0); "
                                               "D = max - min processing elements."),
        window: int = typer.Option(None, "--window", help="Window side (SAD window, census aggregation, "
                                   "Harris Gaussian window, majority n)."),
        clock_mhz: float = typer.Option(50.0, "--clock-mhz", help="Clock for frames/s."),
        pixels_per_clock: float = typer.Option(1.0, "--pixels-per-clock"),
        multipliers: int = typer.Option(None, "--multipliers", help="Harris: hard multipliers available."),
        as_json: bool = typer.Option(False, "--json", help="Print the estimate as JSON instead of the table."),
        out: Path = typer.Option(None, "--out", "-o", help="Also write the estimate as JSON here."),
    ):
        """Print the resource estimate of BLOCK (memory-bit breakdown, operators, latency, frames/s)."""
        from stereoslam._validate import check_output_file
        from stereoslam.hw.resources import estimate as est

        if out is not None:
            check_output_file(out, "--out")
        kw = {"clock_hz": clock_mhz * 1e6, "pixels_per_clock": pixels_per_clock}
        if multipliers is not None:
            if block != "harris":
                from stereoslam.errors import ConfigError

                raise ConfigError("--multipliers applies to --block harris only")
            kw["multipliers_available"] = multipliers
        e = est(block, width, height, max_disparity, window, min_disparity=min_disparity, **kw)
        if out is not None:
            from stereoslam.io.jsonfile import write_json

            write_json(out, e.to_dict())
        if as_json:
            from stereoslam.cli._console import echo_json

            echo_json(e.to_dict())
            return
        typer.echo(e.summary())
        if out is not None:
            typer.echo(f"wrote {out}")

    @hw.command("vectors")
    def vectors(
        block: str = typer.Option(..., "--block", help="Block name (sad, census, prewitt, harris, mldp, colour)."),
        left: Path = typer.Option(..., "--left", help="Left (or only) input image."),
        right: Path = typer.Option(None, "--right", help="Right image (stereo blocks)."),
        out: Path = typer.Option(..., "--out", "-o", help="Output folder."),
        param: list[str] = typer.Option(None, "--param", help="Block config field KEY=VALUE (repeatable), e.g. "
                                        "max_disparity=32 (exclusive, as `stereoslam disparity`)."),
    ):
        """Write $readmemh input/expected-output streams and manifest.json for BLOCK."""
        from stereoslam._validate import check_output_dir
        from stereoslam.hw.registry import get_spec
        from stereoslam.hw.vectors import write_vectors
        from stereoslam.io.images import read_image

        check_output_dir(out, "--out")
        spec = get_spec(block)
        mode = "rgb" if spec.inputs[0][1] == 24 else "gray"
        frames = [read_image(left, mode)]
        if len(spec.inputs) == 2:
            if right is None:
                from stereoslam.errors import InputError

                raise InputError(f"block {block!r} needs --right as well as --left")
            frames.append(read_image(right, mode))
        m = write_vectors(block, frames, out, **parse_params(param, none=True))
        typer.echo(f"wrote {out}: {m['width']}x{m['height']}, inputs "
                   + ", ".join(f"{i['file']} ({i['bits']} b)" for i in m["inputs"])
                   + f", output {m['output']['file']} ({m['output']['bits']} b), latency {m['latency']['rows']} rows "
                     f"+ {m['latency']['cols']} px = {m['latency']['clocks']} clocks")

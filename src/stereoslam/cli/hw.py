"""``stereoslam hw estimate`` and ``stereoslam hw vectors``: resource estimates and HDL test
vectors of the hardware-faithful streaming blocks."""

from __future__ import annotations

from pathlib import Path

import typer


def _parse_params(items: list[str] | None) -> dict:
    from stereoslam.errors import InputError

    out = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--param expects KEY=VALUE; got {item!r}")
        k, v = item.split("=", 1)
        low = v.strip().lower()
        if low in ("true", "false"):
            out[k] = low == "true"
        elif low in ("none", "null"):
            out[k] = None
        else:
            try:
                out[k] = int(v)
            except ValueError:
                try:
                    out[k] = float(v)
                except ValueError:
                    out[k] = tuple(int(p) for p in v.split("x")) if "x" in v and v.replace("x", "").isdigit() else v
    return out


def register(app: typer.Typer) -> None:
    hw = typer.Typer(help="Hardware-faithful streaming models: resource estimates and HDL test vectors.",
                     no_args_is_help=True)
    app.add_typer(hw, name="hw")

    @hw.command("estimate")
    def estimate(
        block: str = typer.Option(..., "--block", help="sad, census, prewitt, harris, mldp or colour."),
        width: int = typer.Option(..., "--width", help="Image width, pixels."),
        height: int = typer.Option(..., "--height", help="Image height, pixels."),
        disparities: int = typer.Option(None, "--disparities", help="D, disparity levels (stereo blocks)."),
        window: int = typer.Option(None, "--window", help="Window side (SAD window, census aggregation, "
                                   "Harris Gaussian window, majority n)."),
        clock_mhz: float = typer.Option(50.0, "--clock-mhz", help="Clock for frames/s."),
        pixels_per_clock: float = typer.Option(1.0, "--pixels-per-clock"),
        multipliers: int = typer.Option(None, "--multipliers", help="Harris: hard multipliers available."),
        json_path: Path = typer.Option(None, "--json", help="Also write the estimate as JSON here."),
    ):
        """Print the resource estimate of BLOCK (memory-bit breakdown, operators, latency, frames/s)."""
        from stereoslam.hw.resources import estimate as est

        kw = {"clock_hz": clock_mhz * 1e6, "pixels_per_clock": pixels_per_clock}
        if multipliers is not None:
            if block != "harris":
                from stereoslam.errors import ConfigError

                raise ConfigError("--multipliers applies to --block harris only")
            kw["multipliers_available"] = multipliers
        e = est(block, width, height, disparities, window, **kw)
        typer.echo(e.summary())
        if json_path is not None:
            json_path.parent.mkdir(parents=True, exist_ok=True)
            json_path.write_text(e.to_json())
            typer.echo(f"wrote {json_path}")

    @hw.command("vectors")
    def vectors(
        block: str = typer.Option(..., "--block", help="Block name (sad, census, prewitt, harris, mldp, colour)."),
        left: Path = typer.Option(..., "--left", help="Left (or only) input image."),
        right: Path = typer.Option(None, "--right", help="Right image (stereo blocks)."),
        out: Path = typer.Option(..., "--out", help="Output folder."),
        param: list[str] = typer.Option(None, "--param", help="Block config field KEY=VALUE (repeatable)."),
    ):
        """Write $readmemh input/expected-output streams and manifest.json for BLOCK."""
        from stereoslam.hw.registry import get_spec
        from stereoslam.hw.vectors import write_vectors
        from stereoslam.io.images import read_image

        spec = get_spec(block)
        mode = "rgb" if spec.inputs[0][1] == 24 else "gray"
        frames = [read_image(left, mode)]
        if len(spec.inputs) == 2:
            if right is None:
                from stereoslam.errors import InputError

                raise InputError(f"block {block!r} needs --right as well as --left")
            frames.append(read_image(right, mode))
        m = write_vectors(block, frames, out, **_parse_params(param))
        typer.echo(f"wrote {out}: {m['width']}x{m['height']}, inputs "
                   + ", ".join(f"{i['file']} ({i['bits']} b)" for i in m["inputs"])
                   + f", output {m['output']['file']} ({m['output']['bits']} b), latency {m['latency']['rows']} rows "
                     f"+ {m['latency']['cols']} px = {m['latency']['clocks']} clocks")

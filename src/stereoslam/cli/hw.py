"""``stereoslam hw estimate`` and ``stereoslam hw vectors``: resource estimates and HDL test
vectors of the hardware-faithful streaming blocks."""

from __future__ import annotations

from pathlib import Path

import typer

from stereoslam.cli._groups import add_group
from stereoslam.cli._params import parse_params


def register(app: typer.Typer) -> None:
    hw = add_group(app, "hw", "Hardware-faithful streaming models: resource estimates, HDL test vectors, "
                              "synthesisable RTL (Verilog + cocotb testbench) and synthesis with Yosys/nextpnr.")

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

    @hw.command("rtl")
    def rtl(
        block: str = typer.Option(..., "--block", help="sad, census, prewitt, harris, mldp or residual."),
        out: Path = typer.Option(..., "--out", "-o", help="Output folder (Verilog, testbench, vectors, README)."),
        width: int = typer.Option(None, "--width", help="Image width, pixels (default: the --left image's, else 640; "
                                  "residual: points per run, default 50)."),
        height: int = typer.Option(None, "--height", help="Image height, pixels (default: the --left image's, else "
                                   "480; residual: 1)."),
        max_disparity: int = typer.Option(None, "--max-disparity", "--disparities", "-D",
                                          help="Stereo blocks: exclusive upper bound of d (default 64), as "
                                               "`hw estimate --max-disparity`."),
        min_disparity: int = typer.Option(None, "--min-disparity", help="Stereo blocks: smallest searched d."),
        window: int = typer.Option(None, "--window", help="SAD window, census aggregation window or Harris "
                                   "window size."),
        param: list[str] = typer.Option(None, "--param", help="Block config field KEY=VALUE (repeatable)."),
        left: Path = typer.Option(None, "--left", help="Left (or only) input image for the vectors; default: "
                                  "seeded random images."),
        right: Path = typer.Option(None, "--right", help="Right image (stereo blocks)."),
        seed: int = typer.Option(0, "--seed", help="Seed of the random images and of the --check stalls."),
        check: bool = typer.Option(False, "--check", help="Also run the testbench under Icarus Verilog (cocotb)."),
        as_json: bool = typer.Option(False, "--json", help="Print what was written as JSON."),
    ):
        """Write BLOCK as Verilog with a cocotb testbench, its test vectors and a README for the designer."""
        from stereoslam._validate import check_output_dir
        from stereoslam.hw.rtl import require_amaranth

        check_output_dir(out, "--out")
        require_amaranth("stereoslam hw rtl")
        from stereoslam.hw.rtl.cocotb_bench import write_design_folder

        params = _rtl_params(block, max_disparity, min_disparity, window, param)
        inputs = None
        if left is not None:
            inputs = _read_inputs(block, left, right)
            h, w = next(iter(inputs.values())).shape[:2]
            if (width not in (None, w)) or (height not in (None, h)):
                from stereoslam.errors import InputError

                raise InputError(f"--width/--height {width}x{height} disagree with the images' {w}x{h}; "
                                 "leave them out to use the images' size")
            width, height = w, h
        default = (50, 1) if block == "residual" else (640, 480)
        width = default[0] if width is None else width
        height = default[1] if height is None else height
        s = write_design_folder(block, width, height, out, inputs=inputs, seed=seed, check=check, **params)
        if as_json:
            from stereoslam.cli._console import echo_json

            echo_json(s)
            return
        typer.echo(f"wrote {out}: {s['top']}.v ({block} {width}x{height}, "
                   + ", ".join(f"{k}={v}" for k, v in s["config"].items() if k in params or k.endswith("disparity"))
                   + f"), tb_stream.py, Makefile, vectors/, README.md; latency {s['latency_clocks']} clocks, "
                     f"{s['clocks_per_frame'] or '?'} clocks per frame, output {s['output_bits']} bits")
        if s["check"] is not None:
            from stereoslam.hw.rtl.cocotb_bench import CocotbResult

            r = CocotbResult(**s["check"])
            typer.echo(r.summary())
            if not r.passed:
                raise typer.Exit(1)

    @hw.command("synth")
    def synth(
        block: str = typer.Option(..., "--block", help="sad, census, prewitt, harris, mldp or residual."),
        width: int = typer.Option(..., "--width", help="Image width, pixels (residual: points per run)."),
        height: int = typer.Option(..., "--height", help="Image height, pixels (residual: 1)."),
        family: list[str] = typer.Option(None, "--family", help="ecp5, ice40, xilinx, intel or all (repeatable; "
                                         "default ecp5)."),
        max_disparity: int = typer.Option(None, "--max-disparity", "--disparities", "-D",
                                          help="Stereo blocks: exclusive upper bound of d (default 64)."),
        min_disparity: int = typer.Option(None, "--min-disparity", help="Stereo blocks: smallest searched d."),
        window: int = typer.Option(None, "--window", help="SAD window, census aggregation window or Harris "
                                   "window size."),
        param: list[str] = typer.Option(None, "--param", help="Block config field KEY=VALUE (repeatable)."),
        pnr: bool = typer.Option(True, "--pnr/--no-pnr", help="ECP5: place and route with nextpnr for Fmax."),
        cache: Path = typer.Option(None, "--cache", help="Synthesis cache folder (default: "
                                   "$STEREOSLAM_SYNTH_CACHE or ~/.cache/stereoslam/synth)."),
        no_cache: bool = typer.Option(False, "--no-cache", help="Synthesise again even when a result is cached."),
        keep: Path = typer.Option(None, "--keep", help="Keep the tools' files (RTLIL, scripts, logs) here."),
        clock_mhz: float = typer.Option(50.0, "--clock-mhz", help="Clock of the first-order estimate's frames/s."),
        as_json: bool = typer.Option(False, "--json", help="Print the results as JSON instead of the table."),
        out: Path = typer.Option(None, "--out", "-o", help="Also write the results as JSON here."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress."),
    ):
        """Synthesise BLOCK with Yosys (and place and route on ECP5); print the table beside `hw estimate`."""
        from stereoslam._validate import check_output_dir, check_output_file
        from stereoslam.hw.rtl import require_amaranth

        if out is not None:
            check_output_file(out, "--out")
        if keep is not None:
            check_output_dir(keep, "--keep")
        if cache is not None:
            check_output_dir(cache, "--cache")
        require_amaranth("stereoslam hw synth")
        from stereoslam.cli._console import ProgressReporter
        from stereoslam.hw.rtl.synth import FAMILIES, synth_report

        fams = []
        for f in family or ["ecp5"]:
            for g in (FAMILIES if f == "all" else (f,)):
                if g not in FAMILIES:
                    from stereoslam.errors import ConfigError

                    raise ConfigError(f"unknown --family {g!r}; expected one of {', '.join(FAMILIES)} or all")
                if g not in fams:
                    fams.append(g)
        params = _rtl_params(block, max_disparity, min_disparity, window, param)
        with ProgressReporter(f"hw synth {block}", len(fams), quiet=quiet, unit="families", every_s=0.0) as bar:
            rep = synth_report(block, width, height, fams, pnr=pnr,
                               cache=False if no_cache else (cache if cache is not None else True),
                               keep_dir=keep, clock_hz=clock_mhz * 1e6, progress=bar, **params)
        if out is not None:
            from stereoslam.io.jsonfile import write_json

            write_json(out, rep.to_dict())
        if as_json:
            from stereoslam.cli._console import echo_json

            echo_json(rep.to_dict())
            return
        typer.echo(rep.table())
        if out is not None:
            typer.echo(f"wrote {out}")


#: the block config field that ``--window`` sets, per RTL block
_WINDOW_FIELD = {"sad": "window", "census": "agg_window", "harris": "window_size"}
_STEREO = ("sad", "census", "mldp")


def _rtl_params(block, max_disparity, min_disparity, window, param) -> dict:
    """Block config fields from the shared options of ``hw rtl``/``hw synth`` (``--param`` wins)."""
    from stereoslam.errors import ConfigError
    from stereoslam.hw.rtl.registry import RTL_BLOCKS, RTL_DEFAULT_PARAMS

    if block not in RTL_BLOCKS:
        raise ConfigError(f"unknown --block {block!r}; expected one of {', '.join(RTL_BLOCKS)}")
    params = dict(RTL_DEFAULT_PARAMS.get(block, {}))
    if max_disparity is not None or min_disparity is not None:
        if block not in _STEREO:
            raise ConfigError(f"--max-disparity/--min-disparity apply to {', '.join(_STEREO)} only; got them for "
                              f"{block!r}")
        if max_disparity is not None:
            params["max_disparity"] = max_disparity
        if min_disparity is not None:
            params["min_disparity"] = min_disparity
    if window is not None:
        if block not in _WINDOW_FIELD:
            raise ConfigError(f"--window applies to {', '.join(_WINDOW_FIELD)} only; got it for {block!r} "
                              "(use --param)")
        params[_WINDOW_FIELD[block]] = window
    params.update(parse_params(param, none=True))
    return params


def _read_inputs(block, left, right) -> dict:
    from stereoslam.errors import ConfigError, InputError
    from stereoslam.hw.registry import get_spec
    from stereoslam.io.images import read_image

    if block == "residual":
        raise ConfigError("--left/--right give images; the residual unit streams points (its vectors come from a "
                          "simulated room)")
    names = [n for n, _ in get_spec(block).inputs]
    frames = [read_image(left, "gray")]
    if len(names) == 2:
        if right is None:
            raise InputError(f"block {block!r} needs --right as well as --left")
        frames.append(read_image(right, "gray"))
    return dict(zip(names, frames, strict=True))


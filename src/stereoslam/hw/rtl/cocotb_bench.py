"""Run an RTL block's generated Verilog under Icarus Verilog with cocotb, against its test vectors.

The testbench is :mod:`stereoslam.hw.rtl.tb_stream` (one file for every block: it reads the
vector folder's ``manifest.json`` for the ports and word counts). :func:`run_cocotb` builds a
Verilog file with ``cocotb_tools.runner`` (simulator ``icarus``) and runs the testbench on it;
:func:`run_block` does it all for a block and configuration: RTL, Verilog, vectors (random
images, or given ones), simulation, result.

Icarus Verilog is a Debian package (``apt-get install iverilog``); without it
:func:`icarus_available` is False and :func:`run_cocotb` raises one :class:`ConfigError` line.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from stereoslam.errors import ConfigError

__all__ = ["CocotbResult", "icarus_available", "tb_source_path", "write_testbench", "run_cocotb", "run_block",
           "write_design_folder", "ports_of", "analytic_cycles_per_frame",
           "write_block_vectors", "random_inputs"]

TESTBENCH_MODULE = "tb_stream"


@contextmanager
def _work_dir(build_dir, prefix: str):
    """``(folder, temporary)``: ``build_dir`` (made when missing), or a temporary folder that is
    removed afterwards."""
    if build_dir is not None:
        bd = Path(build_dir)
        bd.mkdir(parents=True, exist_ok=True)
        yield bd, False
        return
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        yield Path(tmp), True


def icarus_available() -> bool:
    """True when Icarus Verilog (``iverilog`` and ``vvp``) is on ``PATH``."""
    return shutil.which("iverilog") is not None and shutil.which("vvp") is not None


def tb_source_path() -> Path:
    """The testbench source, :mod:`stereoslam.hw.rtl.tb_stream`."""
    return Path(__file__).with_name(f"{TESTBENCH_MODULE}.py")


def write_testbench(out_dir) -> Path:
    """Copy the testbench into ``out_dir`` (as ``tb_stream.py``).

    Returns
    -------
    Path
    """
    from stereoslam._validate import writing

    out = Path(out_dir) / f"{TESTBENCH_MODULE}.py"
    with writing(out):
        out.write_text(tb_source_path().read_text())
    return out


@dataclass
class CocotbResult:
    """Outcome of one cocotb run.

    Attributes
    ----------
    passed : bool
        Every output word equalled ``out.hex`` (and ``GoldenModel.clock()`` where it applies),
        with the right count.
    block : str
    words, expected_words, mismatches : int
    first_mismatch : dict or None
        ``{"index", "frame", "row", "col", "got", "expected"}`` of the first wrong word.
    golden_checked : bool
        The words were also checked against :meth:`stereoslam.hw.vectors.GoldenModel.clock`.
    cycles : int
        Clocks from the end of reset to the last output word (plus 4 checking clocks).
    first_output_cycle : int or None
    problem : str or None
        A timeout, too many or too few words, X/Z values.
    build_dir : str
    log_tail : str
    """

    passed: bool
    block: str
    words: int
    expected_words: int
    mismatches: int
    first_mismatch: dict | None
    golden_checked: bool
    cycles: int
    first_output_cycle: int | None
    problem: str | None
    build_dir: str = ""
    log_tail: str = ""
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> str:
        """One line."""
        if self.passed:
            return (f"{self.block}: PASS, {self.words} words equal to the golden model under Icarus Verilog "
                    f"({self.cycles} clocks with random o_ready stalls)")
        why = self.problem or ""
        m = self.first_mismatch
        if m:
            why += (f" first mismatch at word {m['index']} (frame {m['frame']}, row {m['row']}, col {m['col']}): "
                    f"got {m['got']:#x}, expected {m['expected']:#x}")
        return f"{self.block}: FAIL, {self.mismatches} of {self.expected_words} words differ;{why}"


def run_cocotb(verilog, vectors_dir, *, top: str, build_dir=None, seed: int = 0, stall: float = 0.25,
               gap: float = 0.1, frames: int = 1, golden: bool = True) -> CocotbResult:
    """Simulate ``verilog`` under Icarus Verilog with the stereoslam cocotb testbench.

    Parameters
    ----------
    verilog : path
        Verilog file holding module ``top``.
    vectors_dir : path
        Vector folder (``manifest.json``, ``in_<stream>.hex``, ``out.hex``).
    top : str
        Top module name.
    build_dir : path, optional
        Icarus and cocotb files; a temporary folder (removed) when None.
    seed : int
        Seed of the ``o_ready`` stall and input gap patterns.
    stall, gap : float
        Probabilities, in [0, 1), of ``o_ready`` low and of no input offered on a clock.
    frames : int
        Frames streamed back to back (the vectors repeated).
    golden : bool
        Also check the words against ``GoldenModel.clock()`` (frame blocks).

    Returns
    -------
    CocotbResult

    Raises
    ------
    ConfigError
        Icarus Verilog or cocotb missing, or a bad probability.
    """
    if not icarus_available():
        raise ConfigError("the Verilog simulation needs Icarus Verilog (iverilog, vvp): apt-get install iverilog")
    try:
        from cocotb_tools.runner import get_runner
    except ImportError:
        raise ConfigError("the Verilog simulation needs cocotb, in the 'hw' extra: pip install 'stereoslam[hw]'") \
            from None
    from stereoslam._validate import check_float, check_int

    check_float("stall", stall, 0.0, 0.95)
    check_float("gap", gap, 0.0, 0.95)
    check_int("frames", frames, 1)
    with _work_dir(build_dir, "stereoslam_cocotb_") as (bd, temporary):
        write_testbench(bd)
        result_file = bd / "tb_result.json"
        result_file.unlink(missing_ok=True)
        log = bd / "sim.log"
        runner = get_runner("icarus")
        runner.build(sources=[Path(verilog).resolve()], hdl_toplevel=top, build_dir=bd, always=True,
                     timescale=("1ns", "1ps"), log_file=bd / "build.log")
        env = {"TB_VECTORS": str(Path(vectors_dir).resolve()), "TB_RESULT": str(result_file),
               "TB_SEED": str(seed), "TB_STALL": repr(stall), "TB_GAP": repr(gap), "TB_FRAMES": str(frames),
               "TB_GOLDEN": "1" if golden else "0"}
        pypath = os.pathsep.join(p for p in (str(bd), os.environ.get("PYTHONPATH", "")) if p)
        env["PYTHONPATH"] = pypath
        try:
            runner.test(hdl_toplevel=top, test_module=TESTBENCH_MODULE, test_dir=bd, build_dir=bd,
                        extra_env=env, seed=seed, results_xml=str(bd / "results.xml"), log_file=log)
        except SystemExit:  # older runners exit on a failed test; the JSON result says why
            pass
        tail = log.read_text(errors="replace")[-3000:] if log.is_file() else ""
        if not result_file.is_file():
            return CocotbResult(False, "?", 0, 0, 0, None, False, 0, None,
                                "the testbench wrote no result (simulation did not start?)", str(bd), tail)
        d = json.loads(result_file.read_text())
        return CocotbResult(passed=bool(d["passed"]), block=d["block"], words=d["words"],
                            expected_words=d["expected_words"], mismatches=d["mismatches"],
                            first_mismatch=d["first_mismatch"] or d.get("golden_first_mismatch"),
                            golden_checked=d["golden_checked"], cycles=d["cycles"],
                            first_output_cycle=d["first_output_cycle"], problem=d["problem"],
                            build_dir="" if temporary else str(bd), log_tail=tail[-800:], details=d)


def random_inputs(block: str, width: int, height: int, seed: int = 0, **params) -> dict:
    """Seeded random input frames of a frame block (``(H, W)`` uint8 per stream).

    Stereo pairs are a random left image and its copy shifted by a few pixels (so that disparities
    are found), plus noise. The consistency check gets sparse corner flags and disparity words
    in its own format (:func:`stereoslam.hw.consistency.random_inputs`, with ``params`` as its
    config); the other blocks ignore ``params``.

    Returns
    -------
    dict of str -> ndarray
    """
    from stereoslam.hw.registry import get_spec

    if block == "consistency":
        from stereoslam.hw.consistency import ConsistencyBlockConfig
        from stereoslam.hw.consistency import random_inputs as consistency_inputs

        return consistency_inputs(width, height, ConsistencyBlockConfig(**params), seed)

    spec = get_spec(block)
    rng = np.random.default_rng(seed)
    names = [n for n, _ in spec.inputs]
    if names == ["left", "right"]:
        # x_right = x_left - d: right(x) = left(x + shift), plus a little noise
        shift = int(rng.integers(1, 5))
        base = rng.integers(0, 256, (height, width + shift), dtype=np.int64)
        left = base[:, :width]
        right = np.clip(base[:, shift:shift + width] + rng.integers(-3, 4, (height, width)), 0, 255)
        return {"left": np.ascontiguousarray(left, np.uint8), "right": np.ascontiguousarray(right, np.uint8)}
    out = {}
    for n in names:
        out[n] = rng.integers(0, 256, (height, width), dtype=np.uint8)
    return out


def write_block_vectors(block: str, width: int, height: int, out_dir, *, inputs: dict | None = None, seed: int = 0,
                        **params) -> dict:
    """Write the test vectors of ``block`` for ``inputs`` (random when None) to ``out_dir``.

    The frame blocks go through :func:`stereoslam.hw.vectors.write_vectors`; the residual unit
    (a point stream of ``width * height`` points) through :func:`stereoslam.hw.residual.write_vectors`
    with simulated-room points.

    Returns
    -------
    dict
        The manifest.
    """
    from stereoslam.hw.rtl.registry import golden_block_name

    if golden_block_name(block) is None:
        from stereoslam.hw import residual

        config = residual.ResidualUnitConfig(**params)
        if inputs is not None:
            q = residual.quantize_inputs(config, *(inputs[f] for f in residual.FIELDS))
            return residual.write_vectors(out_dir, config, inputs=q)
        pts = residual.room_points(seed=seed)
        n = width * height
        pts = {k: np.asarray(v)[:n] for k, v in pts.items()}
        return residual.write_vectors(out_dir, config, points=pts)
    from stereoslam.hw.registry import get_spec
    from stereoslam.hw.vectors import write_vectors

    if inputs is None:
        inputs = random_inputs(block, width, height, seed, **params)
    frames = [inputs[n] for n, _ in get_spec(block).inputs]
    return write_vectors(block, frames, out_dir, **params)


def run_block(block: str, width: int, height: int, *, inputs: dict | None = None, seed: int = 0,
              stall: float = 0.25, gap: float = 0.1, frames: int = 1, golden: bool = True, build_dir=None,
              _fault: str | None = None, **params) -> CocotbResult:
    """RTL of ``block`` -> Verilog -> Icarus + cocotb against the golden vectors.

    Parameters
    ----------
    block : str
        A name in :data:`stereoslam.hw.rtl.registry.RTL_BLOCKS`.
    width, height : int
        Frame size (the residual unit: ``width * height`` points).
    inputs : dict, optional
        Input frames by stream name; seeded random ones when None.
    seed, stall, gap, frames, golden
        As :func:`run_cocotb` (``seed`` also seeds the random images).
    build_dir : path, optional
        Keep the Verilog, vectors and simulator files here.
    _fault : str, optional
        Simulate the block's deliberately broken variant (the vectors stay the golden ones).
    **params
        The golden block's config fields.

    Returns
    -------
    CocotbResult
    """
    from stereoslam.hw.rtl.registry import build_rtl
    from stereoslam.hw.rtl.verilog import to_verilog, top_name

    if not icarus_available():
        raise ConfigError("the Verilog simulation needs Icarus Verilog (iverilog, vvp): apt-get install iverilog")
    comp, _ = build_rtl(block, width, height, _fault=_fault, **params)
    top = top_name(block)
    with _work_dir(build_dir, "stereoslam_rtl_") as (bd, temporary):
        vfile = bd / f"{top}.v"
        vfile.write_text(to_verilog(comp, top))
        write_block_vectors(block, width, height, bd / "vectors", inputs=inputs, seed=seed, **params)
        res = run_cocotb(vfile, bd / "vectors", top=top, build_dir=bd / "sim", seed=seed, stall=stall, gap=gap,
                         frames=frames, golden=golden)
        if temporary:
            res.build_dir = ""
        return res


_MAKEFILE = """\
# cocotb's Makefile flow (cocotb 2.x): `make` runs tb_stream.py on {top}.v under Icarus Verilog.
# Settings: TB_SEED, TB_STALL (o_ready low probability), TB_GAP, TB_FRAMES, TB_GOLDEN (see tb_stream.py).
SIM ?= icarus
TOPLEVEL_LANG = verilog
VERILOG_SOURCES = $(PWD)/{top}.v
COCOTB_TOPLEVEL = {top}
COCOTB_TEST_MODULES = tb_stream
export TB_VECTORS ?= $(PWD)/vectors
export TB_RESULT ?= $(PWD)/tb_result.json
include $(shell cocotb-config --makefiles)/Makefile.sim
"""


def ports_of(component) -> list[dict]:
    """The component's ports: ``{"name", "direction", "bits"}`` (``clk`` and ``rst`` first).

    Returns
    -------
    list of dict
    """
    out = [{"name": "clk", "direction": "in", "bits": 1, "meaning": "clock (rising edge)"},
           {"name": "rst", "direction": "in", "bits": 1, "meaning": "synchronous reset, active high"}]
    from amaranth import Shape

    for name, member in component.signature.members.items():
        out.append({"name": name, "direction": "in" if member.flow.name == "In" else "out",
                    "bits": Shape.cast(member.shape).width})
    return out


def analytic_cycles_per_frame(component) -> int | None:
    """Clocks per frame (no stalls, frames back to back) as the block states it, if it does.

    Reads ``clocks_per_frame`` (attribute), ``cycles_per_frame(2) - cycles_per_frame(1)`` or
    ``cycles_for(points)`` (methods) of the RTL class.
    """
    v = getattr(component, "clocks_per_frame", None)
    if v is not None:
        return int(v() if callable(v) else v)
    v = getattr(component, "cycles_per_frame", None)
    if callable(v):  # clocks to stream n frames in and out: the steady cost of one is the difference
        return int(v(2) - v(1))
    v = getattr(component, "cycles_for", None)
    if callable(v):
        return int(v(component.width * component.height))
    return None


def _readme(block, top, width, height, config_fields, ports, manifest, comp, check) -> str:
    from stereoslam.hw.rtl.verilog import yosys_version

    rows = "\n".join(f"| `{p['name']}` | {p['direction']} | {p['bits']} | {p.get('meaning', _port_meaning(p))} |"
                     for p in ports)
    cfg = ", ".join(f"{k}={v}" for k, v in config_fields.items())
    lat = getattr(comp, "latency_clocks", None)
    note = getattr(comp, "pipeline_note", "")
    cpf = analytic_cycles_per_frame(comp)
    enc = manifest["output"].get("encoding", "")
    lines = [
        f"# {top}: the stereoslam `{block}` block as Verilog",
        "",
        f"Generated by `stereoslam hw rtl` from the Amaranth HDL of `stereoslam.hw.rtl` ({yosys_version()} wrote "
        "the Verilog). The block equals the golden model `stereoslam.hw` bit for bit.",
        "",
        f"- frame: {width} x {height} pixels" if block != "residual" else f"- points: {width * height}",
        f"- configuration: {cfg}",
        f"- latency: {lat} clocks from the input that completes an output to that output word"
        if lat is not None else "- latency: see the block's docstring",
        f"- clocks per frame without stalls: {cpf:,}" if cpf else "",
        f"- pipeline: {note}" if note else "",
        f"- output word: {enc}",
        "",
        "## Ports",
        "",
        "| port | dir | bits | meaning |",
        "|---|---|---|---|",
        rows,
        "",
        "Input words are taken on a rising edge where `i_valid & i_ready`, in raster order (row by row, left to",
        "right), frames back to back; output words leave where `o_valid & o_ready`, exactly width x height per",
        "frame, in raster order. Hold `i_valid` and the data until taken. The block may hold `i_ready` low while",
        "it flushes the last rows of a frame; `o_ready` low stalls it.",
        "",
        "## Files",
        "",
        f"- `{top}.v`: the design (Verilog-2005, one module, memories as `reg` arrays that synthesis maps to",
        "  block RAM);",
        "- `vectors/`: `manifest.json`, one `in_<stream>.hex` per input port and `out.hex`, the expected output",
        "  words (`$readmemh` format, one word per line, raster order);",
        "- `tb_stream.py`: the cocotb testbench (drives the inputs from the vectors with random input gaps,",
        "  holds `o_ready` low on seeded random clocks, checks every output word against `out.hex` and against",
        "  `stereoslam.hw.vectors.GoldenModel.clock()`);",
        "- `Makefile`: cocotb's Makefile flow for it;",
        "- `config.json`: the exact configuration and tool versions.",
        "",
        "## Run the testbench",
        "",
        "Needs Icarus Verilog (`apt-get install iverilog`) and `pip install 'stereoslam[hw]'` (cocotb 2.x):",
        "",
        "```bash",
        "make                                 # or: make TB_SEED=3 TB_STALL=0.5",
        "```",
        "",
        f"or from Python: `stereoslam.hw.rtl.cocotb_bench.run_cocotb('{top}.v', 'vectors', top='{top}')`."
        + (" `stereoslam hw rtl ... --check` ran it when this folder was written." if check else ""),
        "",
        "Synthesis figures for this block: `stereoslam hw synth --block " + block + " ...` (Yosys and nextpnr).",
        "",
    ]
    return "\n".join(ln for ln in lines if ln is not None)


def _port_meaning(p: dict) -> str:
    n = p["name"]
    return {"i_valid": "an input word is offered", "i_ready": "the block takes it on this clock",
            "o_valid": "an output word is offered", "o_ready": "the consumer takes it on this clock",
            "o_data": "output word"}.get(n, f"input stream `{n[2:]}`" if n.startswith("i_") else "")


def write_design_folder(block: str, width: int, height: int, out_dir, *, inputs: dict | None = None, seed: int = 0,
                        check: bool = False, stall: float = 0.25, **params) -> dict:
    """Write what a hardware designer needs for ``block``: Verilog, vectors, cocotb testbench, README.

    Parameters
    ----------
    block : str
        A name in :data:`stereoslam.hw.rtl.registry.RTL_BLOCKS`.
    width, height : int
        Frame size (the residual unit: ``width * height`` points).
    out_dir : path
        Created if needed.
    inputs : dict, optional
        Input frames by stream name (``(H, W)`` uint8); seeded random images when None.
    seed : int
        Seed of the random images (and of the stall pattern of ``check``).
    check : bool
        Also run the testbench under Icarus Verilog (:func:`run_cocotb`) and record the result.
    stall : float
        ``o_ready`` low probability of the check.
    **params
        The golden block's config fields.

    Returns
    -------
    dict
        ``{"block", "top", "width", "height", "config", "files", "ports", "latency_clocks",
        "clocks_per_frame", "output_bits", "check"}``.
    """
    from stereoslam._validate import check_output_dir, writing
    from stereoslam.hw.rtl.registry import build_rtl
    from stereoslam.hw.rtl.synth import tool_versions
    from stereoslam.hw.rtl.verilog import to_verilog, top_name
    from stereoslam.io.jsonfile import write_json

    out = check_output_dir(out_dir, "out_dir")
    comp, config = build_rtl(block, width, height, **params)
    top = top_name(block)
    text = to_verilog(comp, top)
    with writing(out, folder=True):
        out.mkdir(parents=True, exist_ok=True)
    vfile = out / f"{top}.v"
    with writing(vfile):
        vfile.write_text(text)
    manifest = write_block_vectors(block, width, height, out / "vectors", inputs=inputs, seed=seed, **params)
    write_testbench(out)
    with writing(out / "Makefile"):
        (out / "Makefile").write_text(_MAKEFILE.format(top=top))
    cfg = manifest["config"]
    ports = ports_of(comp)
    result = None
    if check:
        result = run_cocotb(vfile, out / "vectors", top=top, build_dir=out / "sim_build", seed=seed, stall=stall)
    summary = {
        "block": block, "top": top, "width": width, "height": height, "config": cfg,
        "files": sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and "sim_build" not in p.parts)
        + ["README.md", "config.json"],
        "ports": ports, "latency_clocks": getattr(comp, "latency_clocks", None),
        "clocks_per_frame": analytic_cycles_per_frame(comp), "output_bits": manifest["output"]["bits"],
        "tools": tool_versions(), "check": None if result is None else result.to_dict(),
    }
    summary["files"] = sorted(set(summary["files"]))
    with writing(out / "README.md"):
        (out / "README.md").write_text(_readme(block, top, width, height, cfg, ports, manifest, comp, check))
    write_json(out / "config.json", {k: v for k, v in summary.items() if k not in ("files", "check")})
    return summary

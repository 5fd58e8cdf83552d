"""Resource, latency and throughput estimates for the designs the streaming blocks model.

The estimate counts what a register-transfer design of each block needs, from the block's
parameters, the way a designer sizes it before synthesis:

* **memory bits**, split into block-RAM line buffers / tag RAMs / FIFOs (``ram_bits``) and
  flip-flop shift registers / state registers (``register_bits``);
* **operators**: processing elements, adders/subtractors, absolute-value units, comparators,
  multipliers, multiplexers, each with its bit width;
* **logic elements** under a stated cost model for a 4-input-LUT FPGA such as Cyclone II: an
  ``n``-bit adder, subtractor, comparator, absolute value or 2:1 multiplexer costs ``n`` LEs (one
  LUT per bit in arithmetic mode); a register bit costs one LE unless it packs into the LE of
  the logic that drives it (pipeline registers behind adders are counted as packed, shift
  registers are not); a multiplier uses a hard 18x18 block and no LEs;
* **M4K blocks**: each RAM ``depth x width`` is mapped to the cheapest Cyclone II M4K shape
  (4096x1, 2048x2, 1024x4, 512x9, 256x18, 128x36);
* **latency** in clocks from pixel ``(x, y)`` in to its result out (window fill + register
  stages), **cycles per frame** at ``pixels_per_clock`` with optional blanking, and **frames/s**
  at ``clock_hz``.

Where a paper states figures for the same design (Kalomiros and Lygouras: ~27,500 LEs and
413,632 memory bits on a Cyclone II 2C35; "Stereo Calculation of Significant Points Using a
FPGA": 720x480 at 15 frames/s; ChipVision2: Harris at 13.7 frames/s at 50 MHz, limited by
multipliers) the estimate carries a ``paper`` entry and a note that compares them. These are
first-order estimates, not synthesis results.

Disparity ranges follow the project's convention: ``min_disparity <= d < max_disparity``
(exclusive end, as :func:`stereoslam.stereo.compute_disparity` and ``stereoslam disparity
--max-disparity``), ``D = max_disparity - min_disparity`` processing elements.

See :mod:`stereoslam.hw` for the three papers' full references.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from stereoslam._validate import check_float, check_int, check_odd
from stereoslam.errors import ConfigError
from stereoslam.hw.fixed_point import bits_for_signed, bits_for_unsigned
from stereoslam.hw.stream import check_disparity_range
from stereoslam.io.jsonfile import dumps_json

BLOCKS = ("sad", "census", "prewitt", "harris", "mldp", "colour", "consistency")
#: the blocks that take :func:`estimate`'s ``window`` (SAD window, census aggregation, Harris Gaussian,
#: colour majority n) and its default there
WINDOW_DEFAULTS = {"sad": 3, "census": 5, "harris": 5, "colour": 3}

KALOMIROS_LYGOURAS_CITE = ("J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping "
                           "and localization (ReconFig 2009)")
SIGNIFICANT_POINTS = "Stereo Calculation of Significant Points Using a FPGA"
CHIPVISION2 = "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware"

M4K_SHAPES = ((4096, 1), (2048, 2), (1024, 4), (512, 9), (256, 18), (128, 36))
M4K_BITS = 4608


def m4k_blocks(depth: int, width: int) -> int:
    """M4K blocks needed for a ``depth x width`` RAM (cheapest shape, blocks tiled).

    Parameters
    ----------
    depth, width : int
        Words and bits per word of the RAM.

    Returns
    -------
    int
    """
    best = None
    for d, w in M4K_SHAPES:
        n = math.ceil(depth / d) * math.ceil(width / w)
        best = n if best is None else min(best, n)
    return int(best)


def adder_tree(n_inputs: int, in_bits: int) -> tuple[int, int, int]:
    """A balanced tree summing unsigned inputs.

    Parameters
    ----------
    n_inputs : int
        Number of summands.
    in_bits : int
        Width of each summand.

    Returns
    -------
    n_adders, total_adder_bits, out_bits : int
    """
    adders, bits, widths = 0, 0, [in_bits] * n_inputs
    while len(widths) > 1:
        nxt = []
        for i in range(0, len(widths) - 1, 2):
            w = max(widths[i], widths[i + 1]) + 1
            adders += 1
            bits += w
            nxt.append(w)
        if len(widths) % 2:
            nxt.append(widths[-1])
        widths = nxt
    return adders, bits, widths[0]


def tree_depth(n: int) -> int:
    """Levels of a balanced binary tree over ``n`` leaves.

    Parameters
    ----------
    n : int
        Leaves.

    Returns
    -------
    int
        ``ceil(log2(n))``, 0 for ``n <= 1``.
    """
    return max(0, math.ceil(math.log2(max(n, 1))))


@dataclass
class ResourceEstimate:
    """Result of :func:`estimate`. All bit counts are bits; times are clocks unless named."""

    block: str
    params: dict
    ram: dict = field(default_factory=dict)  # name -> {"depth", "width", "count", "bits", "m4k"}
    registers: dict = field(default_factory=dict)  # name -> bits
    operators: dict = field(default_factory=dict)  # name -> {"count", "bits_each"}
    processing_elements: int = 0
    latency_clocks: int = 0
    cycles_per_frame: int = 0
    clock_hz: float = 50e6
    logic_elements: int = 0
    paper: dict = field(default_factory=dict)
    comparison: dict = field(default_factory=dict)  # e.g. the Kalomiros-Lygouras system breakdown
    notes: list = field(default_factory=list)

    # -- builders --------------------------------------------------------------------------
    def add_ram(self, name: str, depth: int, width: int, count: int = 1) -> None:
        self.ram[name] = {
            "depth": int(depth), "width": int(width), "count": int(count),
            "bits": int(depth * width * count), "m4k": int(m4k_blocks(depth, width) * count),
        }

    def add_reg(self, name: str, bits: int) -> None:
        self.registers[name] = self.registers.get(name, 0) + int(bits)

    def add_op(self, name: str, count: int, bits_each: int) -> None:
        if count:
            self.operators[name] = {"count": int(count), "bits_each": int(bits_each)}

    # -- totals ----------------------------------------------------------------------------
    @property
    def ram_bits(self) -> int:
        return int(sum(r["bits"] for r in self.ram.values()))

    @property
    def register_bits(self) -> int:
        return int(sum(self.registers.values()))

    @property
    def memory_bits(self) -> int:
        return self.ram_bits + self.register_bits

    @property
    def m4k(self) -> int:
        return int(sum(r["m4k"] for r in self.ram.values()))

    @property
    def multipliers(self) -> int:
        return int(self.operators.get("multipliers", {}).get("count", 0))

    @property
    def fps(self) -> float:
        return self.clock_hz / self.cycles_per_frame if self.cycles_per_frame else float("inf")

    def finish_logic(self, unpacked_register_bits: int) -> None:
        """LE count: one per operator bit (multipliers excluded) + unpacked register bits."""
        le = 0
        for name, op in self.operators.items():
            if name != "multipliers":
                le += op["count"] * op["bits_each"]
        self.logic_elements = int(le + unpacked_register_bits)

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(ram_bits=self.ram_bits, register_bits=self.register_bits, memory_bits=self.memory_bits,
                 m4k_blocks=self.m4k, m4k_capacity_bits=self.m4k * M4K_BITS, multipliers=self.multipliers,
                 fps=round(self.fps, 3))
        return d

    def to_json(self) -> str:
        """:meth:`to_dict` as strict JSON text (``null`` for NaN)."""
        return dumps_json(self.to_dict())

    def summary(self) -> str:
        """Human-readable table of the estimate."""
        p = self.params
        lines = [f"hw estimate: {self.block}  " + "  ".join(f"{k}={v}" for k, v in p.items()), "",
                 "memory (block RAM):"]
        for k, r in self.ram.items():
            lines.append(f"  {k:<34} {r['count']:>4} x {r['depth']:>6} x {r['width']:>3} b = {r['bits']:>9,} bits"
                         f"  ({r['m4k']} M4K)")
        lines.append(f"  {'total RAM':<34} {self.ram_bits:>30,} bits  ({self.m4k} M4K = "
                     f"{self.m4k * M4K_BITS:,} bits of capacity)")
        lines.append("registers (flip-flops):")
        for k, b in self.registers.items():
            lines.append(f"  {k:<34} {b:>30,} bits")
        lines.append(f"  {'total registers':<34} {self.register_bits:>30,} bits")
        lines.append(f"  {'total memory bits':<34} {self.memory_bits:>30,} bits")
        lines.append("operators:")
        lines.append(f"  {'processing elements':<34} {self.processing_elements:>8}")
        for k, o in self.operators.items():
            lines.append(f"  {k:<34} {o['count']:>8} x {o['bits_each']} b")
        lines += [
            f"logic elements (estimate)            {self.logic_elements:>8,}",
            f"pipeline latency                     {self.latency_clocks:>8,} clocks",
            f"cycles per frame                     {self.cycles_per_frame:>8,}",
            f"frames/s at {self.clock_hz / 1e6:g} MHz                {self.fps:>10.2f}",
        ]
        if self.paper:
            lines.append("paper: " + ", ".join(f"{k}={v}" for k, v in self.paper.items()))
        if self.comparison.get("memory_bits_breakdown"):
            lines.append("Kalomiros and Lygouras vision datapath, memory bits:")
            for k, v in self.comparison["memory_bits_breakdown"].items():
                lines.append(f"  {k:<34} {v:>30,} bits")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def _frame_cycles(width, height, pixels_per_clock, h_blank, v_blank) -> int:
    return int(math.ceil((width + h_blank) * (height + v_blank) / pixels_per_clock))


def _check_common(width, height, disparity_range, window, clock_hz, pixels_per_clock) -> int | None:
    """Validate the shared estimator arguments; returns ``D`` of ``disparity_range`` (``(min, max)``
    or None)."""
    check_int("width", width, 1)
    check_int("height", height, 1)
    check_odd("window", window, 1)
    if window > width or window > height:
        raise ConfigError(f"window {window}x{window} is larger than the image {width}x{height}")
    D = None
    if disparity_range is not None:
        lo = check_int("min_disparity", disparity_range[0], 0)
        hi = check_int("max_disparity", disparity_range[1], lo + 1)
        check_disparity_range(width, lo, hi)  # the golden models' own rule
        D = hi - lo
    check_float("clock_hz", clock_hz, 0, lo_open=True)
    check_float("pixels_per_clock", pixels_per_clock, 0, lo_open=True)
    return D


def _wta(e: ResourceEstimate, D: int, cost_bits: int, n_sets: int = 1) -> None:
    """Comparator tree with value and index multiplexers (D - 1 nodes)."""
    idx = max(1, bits_for_unsigned(D - 1))
    e.add_op("comparators (winner-take-all)", n_sets * (D - 1), cost_bits)
    e.add_op("muxes (winner value)", n_sets * (D - 1), cost_bits)
    e.add_op("muxes (winner index)", n_sets * (D - 1), idx)


def _range_params(min_disparity: int, max_disparity: int) -> dict:
    return dict(min_disparity=min_disparity, max_disparity=max_disparity,
                num_disparities=max_disparity - min_disparity)


_ESTIMATOR_PARAMS = {
    "size": """width, height : int
    Frame size, pixels.""",
    "max_disparity": """max_disparity : int
    Exclusive end of the searched range (``D = max_disparity - min_disparity`` PEs).""",
    "stream": """clock_hz : float
    Clock for frames/s, Hz.
pixels_per_clock : float
    Pixels entering per clock.
h_blank, v_blank : int
    Horizontal / vertical blanking per frame, pixels and rows.""",
    "min_disparity": """min_disparity : int
    Smallest searched disparity.""",
}
"""Parameter entries every estimator shares, written once; a docstring line ``{name}`` stands for one."""


def _estimator_doc(fn):
    """Expand each ``{name}`` line of ``fn``'s docstring into ``_ESTIMATOR_PARAMS[name]`` at that line's indent."""
    if fn.__doc__ is None:  # python -OO
        return fn
    lines = []
    for line in fn.__doc__.splitlines():
        key = line.strip()[1:-1]
        if line.strip() == "{" + key + "}" and key in _ESTIMATOR_PARAMS:
            indent = line[: len(line) - len(line.lstrip())]
            lines += [indent + entry for entry in _ESTIMATOR_PARAMS[key].splitlines()]
        else:
            lines.append(line)
    fn.__doc__ = "\n".join(lines)
    return fn


@_estimator_doc
def estimate_sad(width, height, max_disparity=64, window=3, pixel_bits=8, acc_bits=None, clock_hz=50e6,
                 pixels_per_clock=1, h_blank=0, v_blank=0, *, min_disparity=0) -> ResourceEstimate:
    """SAD stereo processor of Kalomiros and Lygouras (Fig. 2): line buffers, D PEs, comparator tree.

    Parameters
    ----------
    {size}
    {max_disparity}
    window : int
        Odd SAD window side.
    pixel_bits : int
        Pixel width.
    acc_bits : int or None
        PE accumulator width; None = exact.
    {stream}
    {min_disparity}

    Returns
    -------
    ResourceEstimate
        Line buffers, shift registers and ``D`` PE accumulators of ``acc_bits``; a note when
        ``acc_bits`` is below the exact width (sums overflow). Each PE sums the ``window``
        absolute differences of a column pair once and shifts the column sums along (``window``
        ADs and ``2 (window - 1)`` adders per PE), as :mod:`stereoslam.hw.rtl.sad` does; against
        Yosys synthesis of that RTL for iCE40 (640x480, D = 64, 3x3) the LE count is within 20 %
        (the earlier model, ``window**2`` ADs per PE, was 42 % high).
    """
    D = _check_common(width, height, (min_disparity, max_disparity), window, clock_hz, pixels_per_clock)
    k = window
    exact = bits_for_unsigned(k * k * (2**pixel_bits - 1))
    acc = exact if acc_bits is None else int(acc_bits)
    e = ResourceEstimate("sad", dict(width=width, height=height, **_range_params(min_disparity, max_disparity),
                                     window=k, pixel_bits=pixel_bits, acc_bits=acc), clock_hz=clock_hz)
    e.add_ram("line buffers left", width, pixel_bits, k - 1)
    e.add_ram("line buffers right", width, pixel_bits, k - 1)
    e.add_reg("window shift registers left", k * k * pixel_bits)
    e.add_reg(f"right shift registers ({D + k - 1} px deep x {k} rows)", k * (D + k - 1) * pixel_bits)
    # Column sums: each PE adds the k absolute differences of one column pair (u, u - d) once and
    # shifts the column sums along, so a window costs k ADs and 2 (k - 1) adders per PE, not k^2
    # ADs and k^2 - 1 adders (the architecture of stereoslam.hw.rtl.sad, checked by synthesis).
    n_col, col_add_bits, col_bits = adder_tree(k, pixel_bits)
    e.add_reg("cost-column shift registers", D * (k - 1) * col_bits)
    e.add_reg("PE output registers", D * acc)
    e.processing_elements = D
    e.add_op("subtractors", D * k * 2, pixel_bits)  # l - r and r - l
    e.add_op("comparators (l >= r)", D * k, pixel_bits)
    e.add_op("muxes (absolute difference)", D * k, pixel_bits)
    e.add_op("muxes (right column border)", D * k, pixel_bits)
    e.add_op("adders (column sums)", D * n_col, max(1, round(col_add_bits / max(n_col, 1))))
    n_win, win_add_bits, _ = adder_tree(k, col_bits)
    e.add_op("adders (window sums)", D * n_win, max(1, round(win_add_bits / max(n_win, 1))))
    _wta(e, D, acc)
    unpacked = (e.registers["window shift registers left"] + k * (D + k - 1) * pixel_bits
                + e.registers["cost-column shift registers"])
    e.finish_logic(unpacked)
    e.latency_clocks = (k // 2) * width + k // 2 + 2 + tree_depth(k * k) + tree_depth(D)
    e.cycles_per_frame = _frame_cycles(width, height, pixels_per_clock, h_blank, v_blank)
    if exact > acc:
        e.notes.append(f"acc_bits={acc} < exact {exact}: sums overflow (saturate/wrap)")
    return e


@_estimator_doc
def estimate_census(width, height, max_disparity=64, census_w=9, census_h=7, agg_window=5, clock_hz=50e6,
                    pixels_per_clock=1, h_blank=0, v_blank=0, *, min_disparity=0) -> ResourceEstimate:
    """Census stereo ("Stereo Calculation of Significant Points Using a FPGA"): two census window
    generators, D Hamming PEs, comparator tree.

    Parameters
    ----------
    {size}
    {max_disparity}
    census_w, census_h : int
        Census window.
    agg_window : int
        Odd side of the Hamming aggregation window (1 = per pixel).
    {stream}
    {min_disparity}

    Returns
    -------
    ResourceEstimate
        Census and aggregation line buffers, ``D`` Hamming PEs; ``paper`` holds the paper's 15
        frames/s at 720x480 and a note gives the clock this size needs for it.
    """
    D = _check_common(width, height, (min_disparity, max_disparity), agg_window, clock_hz, pixels_per_clock)
    if census_w > width or census_h > height:
        raise ConfigError(f"census window {census_w}x{census_h} is larger than the image {width}x{height}")
    nb, a = census_w * census_h - 1, agg_window
    acc = bits_for_unsigned(a * a * nb)
    e = ResourceEstimate("census", dict(width=width, height=height, **_range_params(min_disparity, max_disparity),
                                        census=f"{census_w}x{census_h}", agg_window=a, code_bits=nb, acc_bits=acc),
                         clock_hz=clock_hz)
    e.add_ram("census line buffers (pixels)", width, 8, 2 * (census_h - 1))
    e.add_ram("aggregation line buffers (codes)", width, nb, 2 * (a - 1))
    e.add_reg("census window registers", 2 * census_w * census_h * 8)
    e.add_reg(f"right code shift registers ({D + a - 1} deep x {a} rows)", a * (D + a - 1) * nb)
    e.add_reg("left code window registers", a * a * nb)
    e.processing_elements = D
    e.add_op("comparators (census)", 2 * nb, 8)
    # popcount(l ^ r): each first-level adder bit of two XORed code bits is one 4-input function, so
    # the XORs fold into the tree's first level (:mod:`stereoslam.hw.rtl.census`); counting them as
    # separate LEs put the estimate 36 % above Yosys synthesis for iCE40 at 720x480, D = 64
    pc_add, pc_bits, pc_out = adder_tree(nb, 1)
    e.add_op("adders (popcount trees, XOR folded into the first level)", D * a * a * pc_add,
             max(1, round(pc_bits / pc_add)))
    n_add, add_bits, _ = adder_tree(a * a, pc_out)
    e.add_op("adders (aggregation trees)", D * n_add, max(1, round(add_bits / max(n_add, 1))))
    _wta(e, D, acc)
    unpacked = e.register_bits
    e.finish_logic(unpacked)
    e.latency_clocks = (census_h // 2 + a // 2) * width + census_w // 2 + a // 2 + 3 + tree_depth(nb) \
        + tree_depth(a * a) + tree_depth(D)
    e.cycles_per_frame = _frame_cycles(width, height, pixels_per_clock, h_blank, v_blank)
    e.paper = {"paper": SIGNIFICANT_POINTS, "fps": 15, "size": "720x480", "platform": "Xilinx Virtex-II"}
    need_hz = 15 * _frame_cycles(width, height, pixels_per_clock, h_blank, v_blank)
    e.notes.append(
        f"\"{SIGNIFICANT_POINTS}\" reports 15 frames/s at 720x480 (points selected then matched from SDRAM); "
        f"a streaming "
        f"pipeline at {pixels_per_clock} px/clock reaches {e.fps:.1f} frames/s at {clock_hz / 1e6:g} MHz and "
        f"needs only {need_hz / 1e6:.2f} MHz for 15 frames/s at {width}x{height}"
    )
    return e


@_estimator_doc
def estimate_prewitt(width, height, threshold_bits=11, thinning_passes=2, cameras=2, clock_hz=50e6,
                     pixels_per_clock=1, h_blank=0, v_blank=0) -> ResourceEstimate:
    """Prewitt AND-corner detector with thinning passes (Kalomiros and Lygouras), for ``cameras`` images.

    Parameters
    ----------
    {size}
    threshold_bits : int
        Width of the edge-threshold comparators.
    thinning_passes : int
        Unrolled thinning stages.
    cameras : int
        Images processed in parallel.
    {stream}

    Returns
    -------
    ResourceEstimate
        Pixel and binary line buffers of every camera and pass, ``cameras * (1 + thinning_passes)``
        PEs; no paper figures.
    """
    _check_common(width, height, None, 3, clock_hz, pixels_per_clock)
    g = bits_for_signed(-765, 765)
    e = ResourceEstimate("prewitt", dict(width=width, height=height, thinning_passes=thinning_passes,
                                         cameras=cameras, gradient_bits=g), clock_hz=clock_hz)
    e.add_ram("gradient line buffers (pixels)", width, 8, 2 * cameras)
    e.add_ram("thinning line buffers (binary)", width, 1, 2 * cameras * thinning_passes)
    e.add_reg("3x3 window registers (pixels)", cameras * 9 * 8)
    e.add_reg("3x3 window registers (binary)", cameras * thinning_passes * 9)
    e.processing_elements = cameras * (1 + thinning_passes)
    e.add_op("adders/subtractors (Prewitt)", cameras * 2 * 5, g)
    e.add_op("absolute value", cameras * 2, g)
    e.add_op("comparators (edge threshold)", cameras * 2, threshold_bits)
    e.add_op("adders/subtractors (thinning Prewitt)", cameras * thinning_passes * 2 * 5, 3)
    e.add_op("comparators (thinning > 1)", cameras * thinning_passes * 2, 3)
    e.add_op("AND gates", cameras * (1 + thinning_passes), 1)
    # each of the 1 + P window stages has its own raster counters, line-buffer addressing and
    # replicate-border selects (stereoslam.hw.rtl.prewitt; without them the estimate was 53 % low
    # against Yosys synthesis for iCE40 at 640x480 with 4 passes)
    bx, by = bits_for_unsigned(width - 1), bits_for_unsigned(height - 1)
    e.add_op("raster counters and border control (per window stage)", cameras * (1 + thinning_passes),
             4 * (bx + by))
    e.add_op("muxes (window border selects, pixels)", cameras * 6, 8)
    e.add_op("muxes (window border selects, binary)", cameras * thinning_passes * 6, 1)
    e.finish_logic(e.register_bits)
    e.latency_clocks = (1 + thinning_passes) * (width + 1) + 3 + thinning_passes * 2
    e.cycles_per_frame = _frame_cycles(width, height, pixels_per_clock, h_blank, v_blank)
    return e


#: LEs of a multiplier built in logic (a 4-LUT fabric without hard multipliers, e.g. iCE40), per
#: partial-product bit: the AND and the sum and carry of its full adder (Yosys maps a product to a
#: carry-save tree of 4-LUTs: 1,834 LUT4s for 25 x 25 bits, 344 for 11 x 11 on iCE40, 2.9 and 2.8
#: per partial-product bit)
SOFT_MULT_LES_PER_BIT = 3


def soft_multiplier_les(a_bits: int, b_bits: int) -> int:
    """LEs of an ``a_bits`` x ``b_bits`` multiplier in 4-LUT logic (:data:`SOFT_MULT_LES_PER_BIT` per
    partial-product bit).

    Parameters
    ----------
    a_bits, b_bits : int
        Operand widths.

    Returns
    -------
    int
    """
    return int(SOFT_MULT_LES_PER_BIT * a_bits * b_bits)


def csd_weight(c: int) -> int:
    """Nonzero digits of integer ``c`` in canonical signed-digit form (the shifted adds a constant
    multiplier needs, plus one).

    Parameters
    ----------
    c : int

    Returns
    -------
    int

    Examples
    --------
    >>> csd_weight(7), csd_weight(1636), csd_weight(0)
    (2, 5, 0)
    """
    c, n = abs(int(c)), 0
    while c:
        if c & 1:
            c -= 2 - (c & 3)
            n += 1
        c >>= 1
    return n


def _default_gauss_taps(g: int, weight_bits: int) -> list[int]:
    """Integer Gaussian taps (sigma = g / 5, summing to ``2**weight_bits``), for sizing only."""
    r = g // 2
    w = [math.exp(-0.5 * (k / max(g / 5.0, 0.5)) ** 2) for k in range(-r, r + 1)]
    q = [round(v / sum(w) * 2**weight_bits) for v in w]
    q[r] += 2**weight_bits - sum(q)
    return q


@_estimator_doc
def estimate_harris(width, height, gauss_window=5, cameras=2, multipliers_available=None, separable=False,
                    product_bits=20, acc_bits=32, response_bits=32, clock_hz=50e6, pixels_per_clock=1,
                    h_blank=0, v_blank=0, *, hard_multipliers=True, gauss_taps=None, weight_bits=12,
                    k_q=164) -> ResourceEstimate:
    """Harris–Stephens pipeline of ChipVision2 with its three window generators.

    Multiplications per pixel: 3 products (X², Y², XY), the Gaussian weighting of three channels
    (``3·g²``, or ``3·2g`` when ``separable``) and 4 in the response (A·B, C², (A+B)², k·(A+B)²).
    With ``multipliers_available`` hard multipliers shared by ``cameras`` images, a pixel takes
    ``ceil(cameras · mults_per_pixel / multipliers_available)`` clocks; ``None`` = fully parallel.

    The logic is that of :mod:`stereoslam.hw.rtl.harris`: WG1 (3x3 pixels, border selects,
    derivative adders, the three products); WG2 with the Gaussian as constant-weight shifted adds
    (one adder per canonical-signed-digit term, symmetric taps pre-added), a column sum of the
    ``g`` rows then a row sum of ``g`` column sums (``separable``), or one ``g x g`` weighted sum;
    rounding and saturating into A, B, C; the products A·B, C², (A+B)² and the constant k term;
    WG3 (3x3 responses, threshold and 3x3 maximum); each window stage with its raster counters,
    border control and border selects. With ``hard_multipliers=False`` (a fabric without DSPs, such
    as iCE40) every product of two signals is built in logic, :func:`soft_multiplier_les`. The
    earlier model (no border selects, counters, rounding or k term; every multiplier hard) was
    65 % below Yosys synthesis for iCE40 at 320x240.

    Parameters
    ----------
    {size}
    gauss_window : int
        Odd side of the Gaussian window.
    cameras : int
        Images processed.
    multipliers_available : int or None
        Hard multipliers shared by all cameras; None = one per multiplication.
    separable : bool
        Gaussian weighting as two 1-D passes.
    product_bits, acc_bits, response_bits : int
        Register widths: each of X², Y² (XY one more), A/B/C, and the response.
    {stream}
    hard_multipliers : bool
        Products of two signals on hard multipliers (no LEs, Cyclone II); False: in logic.
    gauss_taps : sequence of int, optional
        The integer 1-D Gaussian weights (their CSD digits give the adders); default: a sampled
        Gaussian of ``weight_bits`` fractional bits.
    weight_bits : int
        Fractional bits of the weights (the weighted sums grow by this many bits).
    k_q : int
        Harris's ``k`` as an integer constant (the k term's shifted adds).

    Returns
    -------
    ResourceEstimate
        The three window generators; ``params`` gains ``mults_per_pixel_per_camera`` and
        ``clocks_per_pixel``, ``paper`` holds ChipVision2's 13.7 frames/s with a comparing note.
    """
    _check_common(width, height, None, gauss_window, clock_hz, pixels_per_clock)
    g, cam = gauss_window, cameras
    per_px = 3 + (3 * 2 * g if separable else 3 * g * g) + 4
    taps = list(gauss_taps) if gauss_taps is not None else _default_gauss_taps(g, weight_bits)
    if len(taps) != g:
        raise ConfigError(f"gauss_taps needs {g} weights for gauss_window={g}; got {len(taps)}")
    e = ResourceEstimate("harris", dict(width=width, height=height, gauss_window=g, cameras=cameras,
                                        separable=separable, multipliers_available=multipliers_available,
                                        hard_multipliers=hard_multipliers), clock_hz=clock_hz)
    word = 3 * product_bits + 1  # X², XY (signed, one bit more), Y² packed in one line-buffer word
    e.add_ram("WG1 line buffers (pixels, 3x3)", width, 8, 2 * cam)
    e.add_ram(f"WG2 line buffers (X², Y², XY, {g}x{g})", width, word, (g - 1) * cam)
    e.add_ram("WG3 line buffers (response, 3x3)", width, response_bits, 2 * cam)
    grad = bits_for_signed(-4 * 255, 4 * 255)
    wsum_bits = bits_for_unsigned(2**weight_bits)  # growth of a weighted sum of taps summing to 2**wb
    col_bits = product_bits + 1 + wsum_bits
    s_bits = col_bits + wsum_bits
    e.add_reg("WG1 window registers", cam * 9 * 8)
    if separable:
        e.add_reg("WG2 column-sum window registers", cam * 3 * g * col_bits)
    else:
        e.add_reg("WG2 window registers", cam * 3 * g * g * product_bits)
    e.add_reg("WG3 window registers", cam * 9 * response_bits)
    e.processing_elements = cam * 4
    # window stages: raster counters, line-buffer addressing, border control; border selects
    bx, by = bits_for_unsigned(width - 1), bits_for_unsigned(height - 1)
    e.add_op("raster counters and border control (per window stage)", cam * 3, 4 * (bx + by))
    e.add_op("muxes (WG1 border selects, pixels)", cam * 6, 8)
    e.add_op(f"muxes (WG2 border selects, {g} taps)", cam * (g - 1) * (2 if separable else g), word)
    e.add_op("AND gates (WG3 zero border)", cam * 8, response_bits)
    e.add_op("adders/subtractors (derivatives)", cam * 2 * 5, grad)
    # Gaussian: on hard multipliers (ChipVision2, counted in mults_per_pixel) an adder tree of the
    # weighted taps; in logic, shifted adds of the constant weights (symmetric taps pre-added, one
    # adder per canonical-signed-digit term beyond the first), as the RTL builds it
    half = taps[: g // 2 + 1]
    terms = sum(csd_weight(w) for w in half)
    pre = g // 2
    if hard_multipliers:
        n_add, _, _ = adder_tree(2 * g if separable else g * g, product_bits)
        e.add_op("adders (Gaussian sums of the weighted taps)", cam * 3 * n_add, s_bits)
    elif separable:
        e.add_op("adders (Gaussian column sums: pre-adds)", cam * 3 * pre, product_bits + 1)
        e.add_op("adders (Gaussian column sums: shifted adds)", cam * 3 * max(terms - 1, 0), col_bits)
        e.add_op("adders (Gaussian row sums: pre-adds)", cam * 3 * pre, col_bits)
        e.add_op("adders (Gaussian row sums: shifted adds)", cam * 3 * max(terms - 1, 0), s_bits)
    else:
        terms2 = sum(csd_weight(a * b) for a in taps for b in taps)
        e.add_op("adders (Gaussian window sums)", cam * 3 * max(terms2 - 1, 0), s_bits)
    e.add_op("adders + comparators + muxes (round and saturate A, B, C)", cam * 3, s_bits * 3 + acc_bits)
    e.add_op("adders (A + B, AB - C²)", cam * 2, 2 * acc_bits + 1)
    tt_bits = 2 * (acc_bits + 1)
    e.add_op("adders (k term, shifted adds)", cam * max(csd_weight(k_q) - 1, 0), tt_bits)
    e.add_op("adders + comparators + muxes (R = AB - C² - k (A + B)², saturate)", cam, 4 * response_bits)
    e.add_op("comparators (threshold + 3x3 maximum)", cam * 9, response_bits)
    e.add_op("comparators (border)", cam * 4, max(bx, by))
    products = [(grad, grad)] * 3 + [(acc_bits, acc_bits)] * 2 + [(acc_bits + 1, acc_bits + 1)]
    full = cam * per_px
    if hard_multipliers:
        if multipliers_available is None:
            n_mult, clk_per_px = full, 1
        else:
            if multipliers_available < 1:
                raise ConfigError(f"multipliers_available must be >= 1; got {multipliers_available}")
            n_mult = min(full, int(multipliers_available))
            clk_per_px = math.ceil(full / n_mult)
        e.add_op("multipliers", n_mult, 18)
    else:
        clk_per_px = 1
        for (a, b), nm in zip(products, ("gx²", "gx gy", "gy²", "A B", "C²", "(A + B)²"), strict=True):
            e.add_op(f"multiplier in logic ({nm}, {a}x{b} bits)", cam, soft_multiplier_les(a, b))
    e.finish_logic(e.registers["WG1 window registers"] + e.registers["WG3 window registers"])
    e.latency_clocks = (1 + g // 2 + 1) * width + 1 + g // 2 + 1 + 8 + tree_depth(g * g)
    e.cycles_per_frame = _frame_cycles(width, height, pixels_per_clock, h_blank, v_blank) * clk_per_px
    e.params["mults_per_pixel_per_camera"] = per_px
    e.params["clocks_per_pixel"] = clk_per_px
    e.paper = {"paper": CHIPVISION2, "fps": 13.7, "clock_mhz": 50, "limit": "hardware multipliers"}
    frame_px = (width + h_blank) * (height + v_blank) / pixels_per_clock
    implied_cpp = clock_hz / (13.7 * frame_px)
    implied_m = full / implied_cpp
    e.notes.append(
        f"ChipVision2: both cameras at 13.7 frames/s on 50 MHz, limited by multipliers. At {width}x{height} "
        f"that is {implied_cpp:.1f} clocks per pixel, i.e. about {implied_m:.1f} multipliers shared by "
        f"{full} multiplications per pixel clock under this model; this estimate gives {e.fps:.1f} frames/s"
    )
    if not hard_multipliers:
        e.notes.append("no hard multipliers: the six products of two signals per camera are built in logic "
                       f"({SOFT_MULT_LES_PER_BIT} LEs per partial-product bit)")
    return e


@_estimator_doc
def estimate_mldp(width, height, max_disparity=64, cost_bits=16, double_buffer=False, clock_hz=50e6,
                  pixels_per_clock=1, h_blank=0, v_blank=0, *, min_disparity=0, lut_bits=15,
                  occlusion_cost=81) -> ResourceEstimate:
    """ML-DP stereo accelerator of Kalomiros and Lygouras (Fig. 3): D cost states, tag RAM D x N x 2 bits.

    The logic is that of :mod:`stereoslam.hw.rtl.mldp`: per PE the absolute difference addressing
    its match-cost ROM (one 256-entry ROM in block RAM per pair of PEs), the match and
    left-occlusion add-compare-select, the right-occlusion recursion as a suffix-minimum scan of
    ``ceil(log2 D)`` compare-select levels (offset by ``d`` occlusion costs on the way in and out),
    the column-minimum tree, normalisation and saturation into ``cost_bits``; the backtracker's
    priority encoder; a 3-bank reorder buffer. The earlier model (three adders, two comparators
    and a hard multiplier per PE, no scan, no minimum tree) counted about a third of that logic.

    Parameters
    ----------
    {size}
    max_disparity : int
        Exclusive end of the searched range (``D = max_disparity - min_disparity`` states).
    cost_bits : int
        Width of each cost-state register.
    double_buffer : bool
        Two tag-RAM banks, so the forward pass of row y+1 overlaps the backtracking of row y.
    {stream}
    {min_disparity}
    lut_bits : int
        Width of a match cost (the ROM word).
    occlusion_cost : int
        The occlusion cost (the widest sum before normalisation grows by ``D`` of them).

    Returns
    -------
    ResourceEstimate
        The tag RAM (``D`` banks per buffer), match-cost ROMs, reorder buffer and cost-state
        registers; ``cycles_per_frame`` counts forward pass and backtracking one after the other
        unless ``double_buffer``.
    """
    D = _check_common(width, height, (min_disparity, max_disparity), 1, clock_hz, pixels_per_clock)
    N = width - min_disparity
    e = ResourceEstimate("mldp", dict(width=width, height=height, **_range_params(min_disparity, max_disparity),
                                      cost_bits=cost_bits, double_buffer=double_buffer), clock_hz=clock_hz)
    banks = 2 if double_buffer else 1
    dbits = max(1, bits_for_unsigned(D - 1))
    out_bits = bits_for_unsigned(max_disparity - 1) + 1
    nbits = bits_for_unsigned((1 << cost_bits) - 1 + (1 << lut_bits) - 1 + D * occlusion_cost)
    e.add_ram("tag RAM (one per disparity, N deep, 2 bits)", N, 2, D * banks)
    e.add_ram("match-cost ROMs (256 entries, one per PE pair)", 256, lut_bits, (D + 1) // 2)
    e.add_ram("reorder buffer (3 row banks)", N, out_bits, 3)
    e.add_reg("cost state registers", D * (cost_bits + 1))
    e.add_reg(f"right pixel shift register ({min_disparity + D - 1} deep)", (min_disparity + D - 1) * 8)
    e.add_reg("backtracking disparity + column registers", 2 * dbits + 2 * bits_for_unsigned(N))
    e.processing_elements = D
    e.add_op("subtractors + comparators + muxes (|l - r| ROM address)", D * 4, 8)
    e.add_op("adders (match, left occlusion)", D * 2, nbits)
    e.add_op("comparators + muxes (match or left occlusion, tag)", D, 2 * nbits + 2)
    e.add_op("adders (+ d occ into the scan, - d occ out of it)", D * 2, nbits)
    levels = tree_depth(D)
    scan_nodes = sum(D - (1 << k) for k in range(levels))
    e.add_op(f"comparators + muxes (right-occlusion scan, {levels} levels)", scan_nodes, 2 * nbits)
    e.add_op("comparators + muxes (right-occlusion tag)", D, nbits + 2)
    e.add_op("comparators + muxes (column-minimum tree)", D - 1, 2 * nbits)
    e.add_op("subtractors + comparators + muxes (normalise, saturate)", D, nbits + 1 + 2 * cost_bits)
    e.add_op("muxes (backtracking priority encoder)", D, dbits + 2)
    e.add_op("adders + counters (backtracking, banks, reorder addresses)", 6, bits_for_unsigned(3 * N))
    e.finish_logic(e.registers[f"right pixel shift register ({min_disparity + D - 1} deep)"])
    e.latency_clocks = width + N + 3
    e.cycles_per_frame = _frame_cycles(width, height, pixels_per_clock, h_blank, v_blank) * (1 if double_buffer else 2)
    e.notes.append(f"tag RAM = D x N x 2 = {D} x {N} x 2 = {D * N * 2:,} bits per bank ({banks} bank(s): forward "
                   "pass of row y+1 overlaps backtracking of row y when double-buffered)")
    return e


@_estimator_doc
def estimate_colour(width, height, majority_n=3, n_classes=9, fifo_depth=64, cam_entries=8, clock_hz=50e6,
                    pixels_per_clock=1, h_blank=0, v_blank=0) -> ResourceEstimate:
    """Colour pipeline of ChipVision2: hue, classes, majority filter, ball/line finders, CAM stereo.

    Parameters
    ----------
    {size}
    majority_n : int
        Odd majority window side.
    n_classes : int
        Colour classes.
    fifo_depth : int
        Depth of each FIFO.
    cam_entries : int
        CAM entries of the transition stereo.
    {stream}

    Returns
    -------
    ResourceEstimate
        Majority line buffers, FIFOs and CAM of both cameras; ``paper`` holds ChipVision2's
        15-30 Hz target.
    """
    _check_common(width, height, None, majority_n, clock_hz, pixels_per_clock)
    xb, yb = bits_for_unsigned(width - 1), bits_for_unsigned(height - 1)
    cb = bits_for_unsigned(n_classes - 1)
    e = ResourceEstimate("colour", dict(width=width, height=height, majority_n=majority_n, n_classes=n_classes,
                                        fifo_depth=fifo_depth, cam_entries=cam_entries), clock_hz=clock_hz)
    e.add_ram("majority line buffers (class ids)", width, cb, 2 * (majority_n - 1))
    e.add_ram("FIFO_l + FIFO_r (row, x, colours)", fifo_depth, yb + xb + 2 * cb, 2)
    e.add_ram("FIFO_res (row, disparity, mean x)", fifo_depth, yb + 2 * xb, 1)
    e.add_ram("line FIFO (row, centre, width)", fifo_depth, yb + 2 * xb, 2)
    e.add_reg("CAM entries (x, from, to colour)", cam_entries * (xb + 2 * cb))
    e.add_reg("majority window registers", 2 * majority_n * majority_n * cb)
    e.add_reg("ball finder (min/max x, y, flags)", 2 * (2 * xb + 2 * yb + 2))
    e.processing_elements = 2 * 5
    e.add_op("comparators (RGB sort)", 2 * 3, 8)
    e.add_op("subtractors (mid-min, max-min)", 2 * 2, 8)
    e.add_op("dividers (42·(mid-min)/C, LUT)", 2, 8)
    e.add_op("comparators (class thresholds)", 2 * 2 * n_classes, 8)
    e.add_op("counters (majority votes)", 2 * n_classes, bits_for_unsigned(majority_n**2))
    e.add_op("comparators (majority)", 2 * (n_classes - 1), bits_for_unsigned(majority_n**2))
    e.add_op("comparators (CAM match)", cam_entries, 2 * cb)
    e.add_op("subtractors (disparity, range check)", 2, xb)
    e.finish_logic(e.register_bits)
    e.latency_clocks = (majority_n // 2) * width + majority_n // 2 + 6
    e.cycles_per_frame = _frame_cycles(width, height, pixels_per_clock, h_blank, v_blank)
    e.paper = {"paper": CHIPVISION2, "target_hz": "15-30"}
    return e


def _mux_tree_nodes(tol: int, dbits: int, n_inputs: int) -> int:
    """2:1 multiplexers of the disk taps of :func:`estimate_consistency`: per right row, one
    ``n_inputs``:1 tree per tap indexed by ``d``, the taps of a row reading the same shift register
    from bases ``tol - dx``; two trees whose bases differ by a multiple of ``2**(l + 1)`` share their
    level-``l`` nodes (Yosys merges them), so the nodes are counted once."""
    from stereoslam.hw.consistency import disk_offsets

    bases: dict[int, set] = {}
    for dx, dy in disk_offsets(tol):
        bases.setdefault(dy, set()).add(tol - dx)
    total = 0
    for row in bases.values():
        for level in range(max(1, dbits)):
            span = 1 << (level + 1)
            nodes = {(b % span, j + b // span) for b in row for j in range(max(1, n_inputs // span))}
            total += len(nodes)
    return total


@_estimator_doc
def estimate_consistency(width, height, max_disparity=64, tol=1, clock_hz=50e6, pixels_per_clock=1, h_blank=0,
                         v_blank=0, *, min_disparity=0) -> ResourceEstimate:
    """Left/right feature consistency check of Kalomiros and Lygouras (:mod:`stereoslam.hw.consistency`).

    Parameters
    ----------
    {size}
    max_disparity : int
        Exclusive end of the disparity range of the stereo block feeding it (fixes the disparity word
        ``valid << dbits | d``).
    tol : int
        Euclidean tolerance in pixels, 0..3 (the disk ``dx² + dy² <= tol²`` of taps).
    {stream}
    {min_disparity}

    Returns
    -------
    ResourceEstimate
        ``2 tol`` one-bit right-corner line buffers and ``tol`` rows of left flag + disparity word in
        block RAM; ``2 tol + 1`` right-corner shift registers of ``max_disparity + 2 tol`` flags; one
        ``2**dbits``:1 multiplexer tree per disk tap (2:1 nodes shared between the taps of a row, as
        Yosys shares them), the column-inside comparators and the raster counters of
        :mod:`stereoslam.hw.rtl.consistency`. Every flip-flop packs into an LE of the multiplexer trees
        or the control (the shift-register bits feed those trees directly: Cyclone II register chains,
        iCE40 logic cells), so LEs = max(logic, registers); against Yosys synthesis for iCE40 at
        640x480, ``[0, 64)``, ``tol = 1`` the estimate is within 10 % (LUTs and flip-flops).
    """
    from stereoslam.hw.consistency import MAX_TOL, disk_offsets

    _check_common(width, height, (min_disparity, max_disparity), 1, clock_hz, pixels_per_clock)
    t = check_int("tol", tol, 0, MAX_TOL)
    if 2 * t + 1 > min(width, height):
        raise ConfigError(f"the consistency disk of tol={t} ({2 * t + 1}x{2 * t + 1}) is larger than the image "
                          f"{width}x{height}")
    db = bits_for_unsigned(max_disparity - 1)
    item = 1 + db + 1  # left flag + the disparity word valid << dbits | d
    sr = max_disparity + 2 * t
    taps = len(disk_offsets(t))
    bx, by = bits_for_unsigned(width - 1), bits_for_unsigned(height - 1)
    e = ResourceEstimate("consistency", dict(width=width, height=height,
                                             **_range_params(min_disparity, max_disparity), tol=t,
                                             disk_taps=taps, disparity_word_bits=db + 1), clock_hz=clock_hz)
    if t:
        e.add_ram("right-corner line buffer (packed)", width, 2 * t)  # 2 tol one-bit rows in one word
        e.add_ram("left flag + disparity delay rows", width, item * t)
    e.add_reg("right-corner shift registers", (2 * t + 1) * sr)
    e.add_reg("left flag + disparity column delay", (t + 1) * item)
    e.add_reg("raster counters + pipeline control", 2 * (bx + by) + bx + 8)
    e.processing_elements = 1
    e.add_op("muxes (disk taps, shared 2:1 trees)", _mux_tree_nodes(t, db, min(1 << db, sr)), 1)
    e.add_op("counters (raster, output position)", 4, (bx + by) // 2)
    e.add_op("subtractor (xo - d)", 1, bx + 1)
    e.add_op("comparators (tap column inside the image, constants)", 2 * (2 * t + 1), 4)
    e.add_op("comparators (min_disparity <= d < max_disparity)", 2, db)
    e.add_op("AND/OR (taps, flag, valid)", taps + 2, 1)
    logic = sum(op["count"] * op["bits_each"] for op in e.operators.values())
    e.finish_logic(max(0, e.register_bits - logic))
    e.latency_clocks = t * (width + 1) + 3
    e.cycles_per_frame = _frame_cycles(width, height, pixels_per_clock, h_blank, max(v_blank, t)) + t
    e.notes.append(f"{taps} disk taps of radius {t}: a left corner passes when a right corner lies within {t} px "
                   f"(Euclidean) of (u - d, v); the output lags {t} row(s) and {t} column(s)")
    return e


KALOMIROS_LYGOURAS = {"paper": KALOMIROS_LYGOURAS_CITE, "logic_elements": 27500, "memory_bits": 413632,
                      "device": "Cyclone II EP2C35", "device_le": 33216, "device_memory_bits": 483840,
                      "device_m4k": 105}
"""The Cyclone II figures Kalomiros and Lygouras report for their whole system-on-chip."""


@_estimator_doc
def kalomiros_lygouras_system(width=640, height=480, max_disparity=64, window=3, clock_hz=50e6) -> dict:
    """The vision datapath of Kalomiros and Lygouras's stereo sensor and its comparison with the
    paper's Cyclone II figures.

    The datapath is SAD and ML-DP stereo, Prewitt corners and thinning for both images and the
    left/right feature consistency check (:func:`estimate_consistency`, ``tol = 1``), fed by a delay
    line that aligns the SAD disparity words with the corner flags (the Prewitt chain lags
    ``1 + thinning_passes`` rows, the SAD block ``window // 2``).

    Parameters
    ----------
    {size}
    max_disparity : int
        Exclusive end of the searched range ``0 <= d < max_disparity`` (``D`` PEs).
    window : int
        SAD window side.
    clock_hz : float
        Clock, Hz.

    Returns
    -------
    dict
        ``memory_bits_breakdown`` (name -> bits), ``parts`` (estimate dicts, the consistency check
        included), ``consistency_delay_bits`` (the alignment delay line),
        ``datapath_memory_bits``, ``datapath_logic_elements``, ``paper`` (:data:`KALOMIROS_LYGOURAS`),
        ``unexplained_memory_bits``.
    """
    sad = estimate_sad(width, height, max_disparity, window, clock_hz=clock_hz)
    mldp = estimate_mldp(width, height, max_disparity, clock_hz=clock_hz)
    corners = estimate_prewitt(width, height, clock_hz=clock_hz)
    check = estimate_consistency(width, height, max_disparity, tol=1, clock_hz=clock_hz)
    parts = {"sad": sad, "mldp": mldp, "prewitt": corners, "consistency": check}
    # the disparity words wait for the corner flags: the Prewitt chain lags 1 + P rows, the SAD block window // 2
    lag_rows = max(0, 1 + corners.params["thinning_passes"] - window // 2)
    delay_bits = lag_rows * width * check.params["disparity_word_bits"]
    mem = sum(p.memory_bits for p in parts.values()) + delay_bits
    le = sum(p.logic_elements for p in parts.values())
    breakdown = {
        "SAD line buffers + shift registers": parts["sad"].memory_bits,
        "ML-DP tag RAM + scanline + states": parts["mldp"].memory_bits,
        "Prewitt corners + thinning (2 images)": parts["prewitt"].memory_bits,
        "consistency check (line buffers + shift registers)": parts["consistency"].memory_bits,
        "disparity delay line (aligns SAD with the corners)": delay_bits,
        "total vision datapath": mem,
        "paper (whole system-on-chip)": KALOMIROS_LYGOURAS["memory_bits"],
        "not modelled (Nios II, DMA, USB, ...)": KALOMIROS_LYGOURAS["memory_bits"] - mem,
    }
    return {
        "memory_bits_breakdown": breakdown,
        "parts": {k: v.to_dict() for k, v in parts.items()},
        "consistency_delay_bits": delay_bits,
        "datapath_memory_bits": mem,
        "datapath_logic_elements": le,
        "paper": KALOMIROS_LYGOURAS,
        "unexplained_memory_bits": KALOMIROS_LYGOURAS["memory_bits"] - mem,
    }


STEREO_BLOCKS = ("sad", "census", "mldp")


@_estimator_doc
def estimate(block: str, width: int, height: int, max_disparity: int | None = None, window: int | None = None,
             *, min_disparity: int | None = None, **kw) -> ResourceEstimate:
    """Estimate a block by name.

    Parameters
    ----------
    block : str
        One of :data:`BLOCKS`.
    {size}
    max_disparity : int, optional
        Stereo blocks (:data:`STEREO_BLOCKS`) and ``"consistency"`` (the range of the stereo block feeding
        it): exclusive end of the searched range, as :func:`stereoslam.stereo.compute_disparity`'s
        ``max_disparity`` (default 64).
    window : int, optional
        SAD window, census aggregation window, Harris Gaussian window or majority ``n``.
    min_disparity : int, optional
        Stereo blocks: smallest searched disparity (default 0); ``D = max_disparity - min_disparity``.
    **kw
        Passed to the block's estimator (``clock_hz``, ``pixels_per_clock``, ...).

    Returns
    -------
    ResourceEstimate
        The block estimator's result; for ``"sad"`` at 640x480, ``[0, 64)`` and a 3x3 window it also
        carries the Kalomiros and Lygouras system comparison (``paper``, ``comparison`` and a note).

    Raises
    ------
    ConfigError
        An unknown block, impossible sizes, or a disparity range given for a block without one.
    """
    if block not in BLOCKS:
        raise ConfigError(f"unknown block {block!r}; known blocks: {', '.join(BLOCKS)}")
    if block not in (*STEREO_BLOCKS, "consistency") and (max_disparity is not None or min_disparity is not None):
        raise ConfigError(f"a disparity range applies to the stereo blocks ({', '.join(STEREO_BLOCKS)}) and "
                          f"consistency only; got one for {block!r}")
    if window is not None and block not in WINDOW_DEFAULTS:
        raise ConfigError(f"a window applies to the blocks {', '.join(WINDOW_DEFAULTS)} only; got one for {block!r}")
    hi = 64 if max_disparity is None else max_disparity
    lo = 0 if min_disparity is None else min_disparity
    # `window or default` would turn an explicit 0 into the default: None alone means "not given"
    win = WINDOW_DEFAULTS.get(block) if window is None else window
    if block == "sad":
        e = estimate_sad(width, height, hi, win, min_disparity=lo, **kw)
        if (width, height, lo, hi, win) == (640, 480, 0, 64, 3):
            _kalomiros_lygouras_note(e)
        return e
    if block == "census":
        return estimate_census(width, height, hi, agg_window=win, min_disparity=lo, **kw)
    if block == "prewitt":
        return estimate_prewitt(width, height, **kw)
    if block == "harris":
        return estimate_harris(width, height, gauss_window=win, **kw)
    if block == "mldp":
        return estimate_mldp(width, height, hi, min_disparity=lo, **kw)
    if block == "consistency":
        return estimate_consistency(width, height, hi, min_disparity=lo, **kw)
    return estimate_colour(width, height, majority_n=win, **kw)


def _kalomiros_lygouras_note(e: ResourceEstimate) -> None:
    p = e.params
    sysd = kalomiros_lygouras_system(p["width"], p["height"], p["max_disparity"], p["window"])
    e.paper = dict(KALOMIROS_LYGOURAS)
    e.comparison = {k: sysd[k] for k in ("memory_bits_breakdown", "datapath_memory_bits",
                                         "datapath_logic_elements", "unexplained_memory_bits")}
    e.notes.append(
        f"Kalomiros and Lygouras report ~27,500 LEs and 413,632 memory bits for the whole system-on-chip. This SAD "
        f"processor: {e.logic_elements:,} LEs, {e.memory_bits:,} memory bits ({e.ram_bits:,} RAM + "
        f"{e.register_bits:,} registers). The whole vision datapath (SAD + ML-DP tag RAM + corners/thinning for "
        f"two images + consistency check and its delay line) comes to {sysd['datapath_memory_bits']:,} bits and "
        f"{sysd['datapath_logic_elements']:,} LEs; the remaining {sysd['unexplained_memory_bits']:,} bits "
        f"are outside the vision datapath: the Nios II processor's on-chip program/data memory and caches, "
        f"the DMA and USB 2.0 FIFOs and the frame grabber, which this model does not size (a 32 KiB Nios "
        f"on-chip RAM alone is 262,144 bits). The paper's LE figure likewise includes the Nios II, DDR2 and "
        f"USB controllers, while the SAD and ML-DP stages were alternatives, not both present at once"
    )

"""Census stereo RTL: a census transform per camera, then D Hamming processing elements with the
aggregation window and the winner-take-all comparator tree, bit-exact with
:class:`stereoslam.hw.census.CensusBlock` ("Stereo Calculation of Significant Points Using a
FPGA", after Zabih and Woodfill).

Datapath, one pixel pair per clock:

1. census window generator of both cameras (:class:`~stereoslam.hw.rtl._window.WindowGenerator`,
   ``census_h - 1`` rows of line buffer in block RAM, ``census_border``), and
   ``census_w·census_h - 1`` comparators per camera: bit ``k`` (MSB first, raster order of the
   window skipping the centre) is ``I(neighbour) < I(centre)`` -- registered codes;
2. a second window generator on the two code streams (``agg - 1`` rows of codes in block RAM,
   ``agg_border``), column vectors only;
3. :func:`stereoslam.hw.rtl.sad.matcher_datapath` with ``popcount(l ^ r)`` (a pipelined
   adder tree of the XOR bits) as the element cost: cost columns, cost-domain column border,
   aggregation adder tree, ``acc_bits`` accumulators, comparator tree (ties to the smaller d),
   edge rule and the registry's ``valid << dbits | d`` encoding.

``border_domain="pixel"`` uses :func:`stereoslam.hw.rtl.sad.pixel_matcher_datapath` on the code
streams instead (full aggregation windows of both cameras, ``agg²`` popcounts per PE).

The code stream of a frame ends before the second window generator has flushed its last
``agg // 2`` rows; the block holds ``i_ready`` low from the end of the first stage's frame until
the second stage has flushed, so frames never overlap inside. Clocks per frame without stalls:
``width * (height + ry1 + ry2) + rx1 + rx2 + 3`` (``ry``/``rx`` the radii of the census and
aggregation windows), :attr:`CensusRTL.clocks_per_frame`.

Deliberately broken variants (``_fault``): ``"wta_tie"`` and ``"short_linebuffer"`` (the census
line buffers one row short).
"""

from __future__ import annotations

try:
    from amaranth.hdl import Cat, Module, Signal
    from amaranth.lib import wiring
except ImportError:  # the 'hw' extra is missing: one clear line
    from stereoslam.hw.rtl import require_amaranth

    require_amaranth(__name__)
    raise

from stereoslam.hw.rtl._window import Pipe, SkidOutput, WindowGenerator
from stereoslam.hw.rtl.sad import init_matcher, matcher_datapath, pixel_matcher_datapath

__all__ = ["CensusRTL", "popcount_xor_cost"]


def popcount_xor_cost(pipe: Pipe, left, right, name: str):
    """``popcount(left ^ right)`` as a pipelined adder tree (a register every 2 levels).

    Returns
    -------
    value : Signal
    latency : int
    """
    x = Signal(len(left), name=f"{name}_x")  # a net, so the bit slices below do not copy the XOR
    pipe.m.d.comb += x.eq(left ^ right)
    return pipe.tree_sum([x[i] for i in range(len(x))], name, regs_every=2)


def _popcount_latency(bits: int) -> int:
    levels = max(0, (bits - 1).bit_length())
    return max(1, -(-levels // 2))


class CensusRTL(wiring.Component):
    """Census stereo matcher in RTL, equal to :class:`stereoslam.hw.census.CensusBlock`.

    Ports: ``i_valid``, ``i_ready``, ``i_left``, ``i_right`` (8 bits), ``o_valid``, ``o_ready``,
    ``o_data`` (``out_bits``: ``valid << dbits | d``).

    Parameters
    ----------
    width, height : int
        Frame size.
    config : CensusBlockConfig, optional
        The golden config (validated by building the golden block: same errors and messages).
    _fault : {"wta_tie", "short_linebuffer"}, optional
        A deliberately broken variant.

    Attributes
    ----------
    latency_clocks : int
        Clocks from the clock on which the input pixel completing output ``(x, y)`` is taken
        (pixel ``(x + rx1 + rx2, y + ry1 + ry2)``; or the flush step standing in for it, in
        the first stage's raster) to the clock on which that word is first on ``o_data``, without
        back-pressure, when the completing step is a pixel of the first stage's raster
        (rows ``< height - ry2``); outputs of the last ``ry2`` rows leave during the second
        stage's flush instead.
    latency_rows, latency_cols : int
        ``census_h // 2 + agg // 2`` and ``census_w // 2 + agg // 2``, as the golden model's.
    pipeline_note : str
    out_bits : int
    """

    def __init__(self, width: int, height: int, config=None, *, _fault: str | None = None):
        from stereoslam.hw.census import CensusBlock, CensusBlockConfig

        config = init_matcher(self, width, height, config, _fault, CensusBlock, CensusBlockConfig)
        cw, ch = config.census_window
        a = config.agg_window
        self._r1 = (ch // 2, cw // 2)
        self._r2 = (a // 2, a // 2)
        self.latency_rows = ch // 2 + a // 2  # as the golden CensusBlock
        self.latency_cols = cw // 2 + a // 2
        D = config.num_disparities
        tl = max(1, (a - 1).bit_length())
        pc, wta = _popcount_latency(config.code_bits), max(0, (D - 1).bit_length())
        if config.border_domain == "pixel":  # aggregation windows, slots, one tree over agg²
            self._lat_match = 1 + (pc + max(1, (a * a - 1).bit_length())) + 1 + wta + 1
        else:
            self._lat_match = (pc + tl) + (1 + tl) + 1 + wta + 1
        # census window (2) + code register (1) + second window generator (1) + matcher + output register (1)
        self.latency_clocks = 2 + 1 + 1 + self._lat_match + 1
        self.pipeline_note = (
            f"{D} Hamming PEs on {config.code_bits}-bit codes; census window generator 2, code register 1, "
            f"aggregation window generator 1, popcount tree {_popcount_latency(config.code_bits)}, "
            f"column adder tree {tl}, tap select 1, row adder tree {tl}, accumulator 1, "
            f"WTA {max(0, (D - 1).bit_length())}, encode 1, output register 1")

    @property
    def clocks_per_frame(self) -> int:
        """Clocks of one frame without stalls (frames back to back, steady state)."""
        (ry1, rx1), (ry2, rx2) = self._r1, self._r2
        W, H = self.width, self.height
        # the first stage's raster, 3 clocks of codes in flight, the second stage's flush
        return W * (H + ry1) + rx1 + 3 + ry2 * W + rx2

    def elaborate(self, platform):
        m = Module()
        c = self.config
        cw, ch = c.census_window
        nb = c.code_bits
        m.submodules.out = out = SkidOutput(self.out_bits)
        en = out.en
        m.submodules.wg1 = wg1 = WindowGenerator(
            self.width, self.height, ch, cw, c.census_border, 0, (8, 8), name="cen",
            _fault="short_linebuffer" if self._fault == "short_linebuffer" else None)
        m.submodules.wg2 = wg2 = WindowGenerator(
            self.width, self.height, c.agg_window, c.agg_window, c.agg_border, 0, (nb, nb),
            horizontal=c.border_domain == "pixel",
            name="agg")
        pipe = Pipe(m, en, "cen")
        # ---- census transform: comparators against the centre, MSB = first neighbour -------------
        ry, rx = ch // 2, cw // 2
        codes = []
        for s in range(2):
            win = wg1.o_window[s]
            centre = win[ry][rx]
            bits = [win[r][q] < centre for r in range(ch) for q in range(cw) if (r, q) != (ry, rx)]
            codes.append(pipe.reg(Cat(*reversed(bits)), name=f"code{s}"))  # bits[0] is the MSB
        code_valid = pipe.reg(wg1.o_valid, name="code_valid")
        # ---- frame hand-over between the two stages ------------------------------------------
        hold = Signal()
        with m.If(wg2.ctl.step & wg2.ctl.last):
            m.d.sync += hold.eq(0)
        with m.If(wg1.ctl.step & wg1.ctl.last):
            m.d.sync += hold.eq(1)
        m.d.comb += [
            wg1.en.eq(en), wg1.i_valid.eq(self.i_valid & ~hold), self.i_ready.eq(wg1.i_ready & ~hold),
            wg1.i_data[0].eq(self.i_left), wg1.i_data[1].eq(self.i_right),
            wg2.en.eq(en), wg2.i_valid.eq(code_valid),
            wg2.i_data[0].eq(codes[0]), wg2.i_data[1].eq(codes[1]),
        ]
        datapath = pixel_matcher_datapath if c.border_domain == "pixel" else matcher_datapath
        valid, word, lat = datapath(m, pipe, wg2, c, popcount_xor_cost, c.agg_border,
                                            tie_to_larger=self._fault == "wta_tie", name="hpe")
        assert lat == self._lat_match, (lat, self._lat_match)
        m.d.comb += [
            out.p_valid.eq(valid), out.p_data.eq(word),
            self.o_valid.eq(out.o_valid), self.o_data.eq(out.o_data), out.o_ready.eq(self.o_ready),
        ]
        return m

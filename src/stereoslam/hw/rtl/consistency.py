"""Left/right feature consistency check RTL (Kalomiros and Lygouras), bit-exact with
:class:`stereoslam.hw.consistency.ConsistencyBlock`.

A left corner ``(u, v)`` with a valid disparity word ``d`` passes when a right corner lies in the
disk ``dx² + dy² <= tol²`` around ``(u - d, v)`` (see :mod:`stereoslam.hw.consistency`). Ports:
``i_left`` (1 bit), ``i_right`` (1 bit), ``i_disparity`` (8 bits: the stereo blocks' word
``valid << dbits | d``, zero-extended; the bits above ``dbits + 1`` are ignored), ``o_data``
(1 bit), plus the shared handshakes of :mod:`stereoslam.hw.rtl`.

Datapath, one pixel per clock (every register on the global enable of
:class:`~._window.SkidOutput`):

1. :class:`~._window.WindowGenerator` on the right flags (column vectors only, zero border):
   ``2 tol`` one-bit rows in one block-RAM line buffer, giving rows ``v - tol .. v + tol`` of each
   column; beside it one more :class:`~amaranth.lib.memory.Memory` (depth ``W``, ``tol`` packed
   rows of ``2 + dbits`` bits) delays the left flag and disparity word by ``tol`` rows, and
   ``tol`` registers by ``tol`` columns, so that the item of output pixel ``(xo, yo)`` meets the
   right flags of input column ``xo + tol``;
2. per right row a shift register of ``max_disparity + 2 tol`` flags (tap ``k`` = column
   ``xo + tol - k``); each disk offset ``(dx, dy)`` reads its row's register at ``d + tol - dx``
   (a ``max_disparity``-to-1 multiplexer indexed by ``d``) and qualifies it with
   ``0 <= xo - d + dx < W``; the OR of the taps, the left flag and ``min_disparity <= d <
   max_disparity`` with the valid bit -> one registered bit;
3. the output register.

Timing: the raster of the window generator, ``W (H + tol) + tol`` clocks per frame back to back
without stalls (:attr:`ConsistencyRTL.clocks_per_frame`; the last ``tol`` rows flush with
``i_ready`` low). Output ``(xo, yo)`` is completed by input pixel ``(xo + tol, yo + tol)`` (raster
order), and leaves ``latency_clocks = 3`` clocks after it is taken (window-generator column
stage 1, datapath 1, output register 1).

Deliberately broken variants (``_fault``): ``"off_by_one"`` (reads column ``u - d - 1 + dx``),
``"short_linebuffer"`` (the right-flag line buffer one row short; needs ``tol >= 1``) and
``"short_shiftreg"`` (the shift registers one flag short, so ``d = max_disparity - 1`` reads
nothing).
"""

from __future__ import annotations

try:
    from amaranth.hdl import Cat, Const, Module, Signal, signed
    from amaranth.lib import wiring
    from amaranth.lib.memory import Memory
    from amaranth.lib.wiring import In, Out
except ImportError:  # the 'hw' extra is missing: one clear line
    from stereoslam.hw.rtl import require_amaranth

    require_amaranth(__name__)
    raise

from stereoslam.errors import ConfigError
from stereoslam.hw.consistency import DISPARITY_STREAM_BITS, ConsistencyBlock, ConsistencyBlockConfig
from stereoslam.hw.rtl._window import Pipe, SkidOutput, WindowGenerator, silence_unused

__all__ = ["FAULTS", "ConsistencyRTL"]

#: deliberately broken variants (``_fault=``)
FAULTS = ("off_by_one", "short_linebuffer", "short_shiftreg")


class ConsistencyRTL(wiring.Component):
    """Streaming left/right corner consistency check (Amaranth component).

    Parameters
    ----------
    width, height : int
        Frame size, pixels.
    config : ConsistencyBlockConfig, optional
        The golden model's config (``ConsistencyBlockConfig()`` when None); validated by building
        the golden block, so bad values raise its :class:`~stereoslam.errors.ConfigError`.
    _fault : str, optional
        One of :data:`FAULTS`: a deliberately broken variant for tests.

    Attributes
    ----------
    latency_clocks : int
        3: clocks from the input pixel that completes an output (``tol`` rows and ``tol`` columns
        further in raster order) to that output word.
    clocks_per_frame : int
        ``W (H + tol) + tol`` without stalls, frames back to back.
    memory_bits : int
        Block-RAM bits: ``2 tol W`` right flags + ``tol W (2 + dbits)`` left flag and disparity word.
    shift_register_bits : int
        ``(2 tol + 1)(max_disparity + 2 tol)`` right flags + ``tol (2 + dbits)`` column delay.
    pipeline_note : str

    Ports
    -----
    ``i_valid`` (in), ``i_ready`` (out), ``i_left`` (in, 1), ``i_right`` (in, 1), ``i_disparity``
    (in, 8), ``o_valid`` (out), ``o_ready`` (in), ``o_data`` (out, 1).
    """

    config_cls = ConsistencyBlockConfig

    def __init__(self, width: int, height: int, config: ConsistencyBlockConfig | None = None, *,
                 _fault: str | None = None):
        try:
            self.config = config or ConsistencyBlockConfig()
            if not isinstance(self.config, ConsistencyBlockConfig):
                raise ConfigError(f"ConsistencyRTL needs a ConsistencyBlockConfig; got {type(self.config).__name__}")
            if _fault is not None and _fault not in FAULTS:
                raise ConfigError(f"unknown ConsistencyRTL fault {_fault!r}; known: {', '.join(FAULTS)}")
            self.golden = ConsistencyBlock(width, height, self.config)  # the golden model's checks and messages
            if _fault == "short_linebuffer" and self.config.tol == 0:
                raise ConfigError("the short_linebuffer fault needs tol >= 1 (tol=0 has no line buffer); got tol=0")
        except ConfigError:
            silence_unused(self)
            raise
        self.width, self.height = int(width), int(height)
        self._fault = _fault
        c = self.config
        t = c.tol
        self.item_bits = 1 + c.disparity_bits + 1
        self.sr_length = c.max_disparity + 2 * t
        self.latency_clocks = 3
        self.memory_bits = 2 * t * self.width + t * self.width * self.item_bits
        self.shift_register_bits = (2 * t + 1) * self.sr_length + t * self.item_bits
        self.pipeline_note = (f"window generator column stage 1, datapath 1 ({len(self.golden.offsets)} disk taps, "
                              f"{2 * t + 1} shift registers of {self.sr_length} flags), output register 1; "
                              f"{self.clocks_per_frame} clocks per frame")
        super().__init__({
            "i_valid": In(1), "i_ready": Out(1),
            "i_left": In(1), "i_right": In(1), "i_disparity": In(DISPARITY_STREAM_BITS),
            "o_valid": Out(1), "o_ready": In(1), "o_data": Out(1),
        })

    @property
    def clocks_per_frame(self) -> int:
        """Clocks of one frame without stalls, frames back to back: ``W (H + tol) + tol``."""
        t = self.config.tol
        return self.width * (self.height + t) + t

    def elaborate(self, platform):
        m = Module()
        W, H, c = self.width, self.height, self.config
        t, db, B = c.tol, c.disparity_bits, self.item_bits
        m.submodules.out = out = SkidOutput(1)
        en = out.en
        pipe = Pipe(m, en, "p")
        n = 2 * t + 1
        short = "short_linebuffer" if self._fault == "short_linebuffer" else None
        m.submodules.wg = wg = WindowGenerator(W, H, n, n, "constant", 0, (1,), horizontal=False, _fault=short,
                                               name="wg")
        ctl = wg.ctl
        m.d.comb += [wg.en.eq(en), wg.i_valid.eq(self.i_valid), self.i_ready.eq(wg.i_ready),
                     wg.i_data[0].eq(self.i_right)]

        # ---- stage 1: the left flag and disparity word of row y - tol, beside the right column vector
        item_in = Cat(self.i_left, self.i_disparity[: db + 1])
        if t:
            mem = Memory(shape=B * t, depth=W, init=[])
            m.submodules.ld_lb = mem
            wr = mem.write_port()
            rd = mem.read_port()
            m.d.comb += [
                wr.addr.eq(ctl.u), wr.en.eq(ctl.step),
                wr.data.eq(item_in if t == 1 else Cat(item_in, rd.data[: B * (t - 1)])),
                rd.addr.eq(ctl.next_u), rd.en.eq(ctl.step),
            ]
            item_row = rd.data[B * (t - 1): B * t]  # row y - tol, column u
        else:
            item_row = item_in
        ld1 = Signal(B, name="ld1")
        with m.If(en):
            m.d.sync += ld1.eq(item_row)

        # ---- stage 2: shift registers, the disk taps, the decision ---------------------------------
        shift = en & wg.c_valid
        L = self.sr_length - (1 if self._fault == "short_shiftreg" else 0)
        rows = []
        for r in range(n):
            sr = [Signal(name=f"sr{r}_{i}") for i in range(L - 1)]
            taps = [wg.c_col[0][r]] + sr  # taps[k] = column c_u - k = xo + tol - k
            with m.If(shift):
                for i in range(L - 1):
                    m.d.sync += sr[i].eq(taps[i])
            rows.append(Cat(*taps))
        ldsr = [Signal(B, name=f"ldsr{i}") for i in range(t)]
        ld_taps = [ld1] + ldsr  # ld_taps[k] = item of column c_u - k
        with m.If(shift):
            for i in range(t):
                m.d.sync += ldsr[i].eq(ld_taps[i])
        cur = ld_taps[t]  # the item of the output pixel (xo, yo) = (c_xo, c_yo)
        left, word = cur[0], cur[1:]
        d = word[:db]
        valid = word[db] & left & (d >= c.min_disparity) & (d < c.max_disparity)
        xo_d = Signal(signed(max(len(wg.c_xo), db) + 2), name="xo_minus_d")
        m.d.comb += xo_d.eq(wg.c_xo - d)
        extra = 1 if self._fault == "off_by_one" else 0
        hits = []
        for dx, dy in self.golden.offsets:
            base = t - dx + extra  # tap index d + base
            vec = rows[t + dy]
            bit = vec[base:].bit_select(d, 1) if base < len(vec) else Const(0, 1)
            col_ok = (xo_d >= -dx) & (xo_d <= W - 1 - dx)
            hits.append(bit & col_ok)
        hit = Signal(name="hit")
        m.d.comb += hit.eq(Cat(*hits).any())
        value = pipe.reg(valid & hit, name="pass")
        ovalid = pipe.reg(wg.c_valid & wg.c_out_valid, name="pass_v")
        m.d.comb += [
            out.p_valid.eq(ovalid), out.p_data.eq(value),
            self.o_valid.eq(out.o_valid), self.o_data.eq(out.o_data), out.o_ready.eq(self.o_ready),
        ]
        return m

"""Harris–Stephens corners in fixed point, in Amaranth HDL.

The clock-level twin of the golden model :class:`stereoslam.hw.harris.HarrisBlock` with
``arithmetic="fixed"`` (ChipVision2's three window generators; Harris and Stephens' corner
strength) and equal to it bit for bit: the same output words as the ``"harris"`` entry of
:mod:`stereoslam.hw.registry` (1 = corner: threshold and 3x3 maximum). ``output="response"``
builds WG1 + WG2 only and outputs the response register ``R`` (``response_bits`` two's-complement
bits), the words of :class:`stereoslam.hw.harris.HarrisResponseBlock`.

Architecture (one global enable, :mod:`._features`)
-----------------------------------------------------
WG1 (3x3 pixels, ``reflect101``; 2 line buffers of 8 bits)
    Derivative masks with side weights ``1, cw, 1`` (Prewitt ``cw = 1``, Sobel ``cw = 2``) by
    adders, registered; then the three products ``X² , XY, Y²`` on multipliers (``gx * gx``,
    ``gx * gy``, ``gy * gy``: plain products of Signals, which Yosys maps to DSP blocks),
    registered and packed into one word.
WG2 (``n x n`` products, ``reflect101``; ``n - 1`` line buffers of the packed product word)
    Separable Gaussian with the golden model's integer weights ``wq``: each border-mapped column is
    first reduced to ``v = sum_i wq_i p_i`` per product, a ``2r``-deep shift register of these
    column sums with the column border (:func:`~._features.column_window`) gives the window, and
    ``S = sum_j wq_j v_j``. The weights are constants, so both sums are shifted adds of their
    canonical signed digits, symmetric taps pre-added, in adder trees with a register every two
    levels (:func:`~._features.weighted_sum`); DSP blocks are left to the signal products. Exact
    integers, so the column-first order equals the golden row-first order. Then
    ``A, B, C = round(S / 2^(2 weight_bits - frac_bits))`` into ``acc_bits`` registers (saturate or
    wrap); the multipliers ``A * B``, ``C * C`` and ``t = A + B``; ``t * t`` and ``AB - C²``; the
    constant ``kq (t² >> k_bits)``; and ``R = AB - C² - kq (t² >> k_bits)`` into the
    ``response_bits`` register, a pipeline register after each step.
WG3 (3x3 responses, zero outside; 2 line buffers of ``response_bits``)
    ``R > threshold_q`` and a 3x3 maximum (strictly greater than the earlier raster neighbours,
    at least the later ones: a plateau keeps its first pixel), at least ``border`` pixels inside.

Timing
------
A pixel per clock while ``o_ready`` is high; :class:`~._features.FrameGate` holds ``i_ready`` low
from a frame's last pixel until the chain has flushed it. ``latency_clocks`` (from the input pixel
that completes an output, ``2 + r`` rows and columns later in raster order, to the output word) is
``4 + wg2_clocks + 3 + 1`` (WG1 2 + 2, WG2 ``1 + 2 L + 5 + Lk`` with ``L`` the adder-tree stages
of a window sum and ``Lk`` those of the k term, WG3 2 + 1, output register 1): 19 clocks for the
default 7-tap Gaussian, 16 with ``output="response"`` (no WG3). Frames back to back cost
``W H + sum_k (r_k W + r_k) + latency_clocks - 1`` clocks each without stalls
(:attr:`HarrisRTL.clocks_per_frame`; ``r_k`` = 1, ``r``, 1).

Hardware-only limits: ``arithmetic="fixed"`` (a float datapath is not built), ``acc_bits <= 31``
and window sums below ``2**62`` (the golden model computes in int64; wider registers would leave
its exact range).

Faults (for the must-show tests): ``"short_linebuffer"`` (WG1's line buffers hold one row fewer),
``"nms_ties"`` (the plateau rule reversed: ties go to the later raster neighbour).
"""

from __future__ import annotations

import numpy as np

from stereoslam.errors import ConfigError
from stereoslam.hw.harris import HarrisBlock, HarrisBlockConfig, HarrisResponseBlock, quantized_weights
from stereoslam.hw.rtl import require_amaranth

require_amaranth("stereoslam.hw.rtl.harris")

from amaranth import Cat, Const, Module, Mux, signed  # noqa: E402
from amaranth.lib import wiring  # noqa: E402
from amaranth.lib.wiring import In, Out  # noqa: E402

from stereoslam.hw.rtl._features import FrameGate, Item, column_window, weighted_sum, weighted_sum_latency  # noqa: E402
from stereoslam.hw.rtl._window import Pipe, SkidOutput, WindowGenerator, silence_unused  # noqa: E402

__all__ = ["FAULTS", "OUTPUTS", "HarrisRTL"]

#: deliberately broken variants (``_fault=``)
FAULTS = ("short_linebuffer", "nms_ties")
#: what the block outputs
OUTPUTS = ("corners", "response")

_WG1_CLOCKS, _WG3_CLOCKS = 4, 3
#: largest A/B/C register for which the golden model's int64 response stays exact
MAX_ACC_BITS = 31


def round_shift(v, s: int):
    """``round(v / 2**s)``, ties away from zero (the golden ``_round_shift``), as logic: one adder,
    ``(v + 2**(s-1) - [v < 0]) >> s`` (arithmetic shift), equal to ``-((-v + half) >> s)`` for
    negative ``v`` without negating twice."""
    if s == 0:
        return v
    return (v + (1 << (s - 1)) - (v < 0)) >> s


def store(v, bits: int, wrap: bool):
    """Value ``v`` in a signed ``bits``-bit register: saturated, or its low bits (wrap)."""
    shape = v.shape()
    if shape.width <= bits - (0 if shape.signed else 1):
        return v  # every value fits
    if wrap:
        return v[:bits].as_signed()
    lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
    return Mux(v > hi, hi, Mux(v < lo, lo, v))


def check_hardware(config: HarrisBlockConfig) -> None:
    """Reject configs the RTL does not build (hardware-only limits), with the reason.

    Raises
    ------
    ConfigError
        ``arithmetic="float"``, ``acc_bits > 31`` or window sums reaching ``2**62``.
    """
    if config.arithmetic != "fixed":
        raise ConfigError(f"HarrisRTL builds the fixed-point datapath; got arithmetic={config.arithmetic!r} "
                          f"(expected arithmetic='fixed')")
    if config.bits_acc > MAX_ACC_BITS:
        raise ConfigError(f"HarrisRTL needs acc_bits <= {MAX_ACC_BITS} (the golden int64 response is exact only "
                          f"then); got {config.bits_acc}{' (exact width)' if config.acc_bits is None else ''}")
    gain = config.gain * 255
    wsum = int(np.abs(quantized_weights(config.window_1d(), config.weight_bits)).sum())
    if gain * gain * wsum * wsum >= 1 << 62:
        raise ConfigError(f"HarrisRTL needs window sums below 2**62 (golden int64); got up to "
                          f"{gain * gain * wsum * wsum} with weight_bits={config.weight_bits} and a "
                          f"{len(config.window_1d())}-tap window")


class HarrisRTL(wiring.Component):
    """Streaming fixed-point Harris corners (Amaranth component).

    Parameters
    ----------
    width, height : int
        Frame size, pixels.
    config : HarrisBlockConfig, optional
        The golden model's config (``HarrisBlockConfig(arithmetic="fixed")`` when None); bad
        values raise the golden model's :class:`~stereoslam.errors.ConfigError`, and
        :func:`check_hardware` adds the hardware-only limits.
    output : {"corners", "response"}
        Corner flags (the block, 1-bit words), or the response register (WG1 + WG2,
        ``response_bits``-bit two's-complement words).
    _fault : str, optional
        One of :data:`FAULTS`: a deliberately broken variant for tests.

    Attributes
    ----------
    latency_clocks : int
        Clocks from the input pixel that completes an output to that output word (19 for the
        default config, 16 with ``output="response"``).
    wg2_clocks : int
        Pipeline clocks of WG2 (window generator column stage to the ``R`` register).
    out_bits : int
        Output word width.
    memory_bits : int
        Line-buffer bits (block RAM).
    pipeline_note : str

    Ports
    -----
    ``i_valid`` (in), ``i_ready`` (out), ``i_image`` (in, 8), ``o_valid`` (out), ``o_ready`` (in),
    ``o_data`` (out, ``out_bits``): the contract of :mod:`stereoslam.hw.rtl`.
    """

    config_cls = HarrisBlockConfig

    def __init__(self, width: int, height: int, config: HarrisBlockConfig | None = None, *,
                 output: str = "corners", _fault: str | None = None):
        try:
            self.config = config or HarrisBlockConfig(arithmetic="fixed")
            if not isinstance(self.config, HarrisBlockConfig):
                raise ConfigError(f"HarrisRTL needs a HarrisBlockConfig; got {type(self.config).__name__}")
            if output not in OUTPUTS:
                raise ConfigError(f"output must be one of {OUTPUTS}; got {output!r}")
            if _fault is not None and _fault not in FAULTS:
                raise ConfigError(f"unknown HarrisRTL fault {_fault!r}; known: {', '.join(FAULTS)}")
            golden = HarrisBlock if output == "corners" else HarrisResponseBlock
            self.golden = golden(width, height, self.config)  # the golden model's checks and messages
            check_hardware(self.config)
        except ConfigError:
            silence_unused(self)  # rejected: never elaborated, no "created but never used" warning
            raise
        self.width, self.height = int(width), int(height)
        self.output, self._fault = output, _fault
        c = self.config
        self.cw = 1 if c.derivative == "prewitt" else 2
        gmax = (2 + self.cw) * 255
        self.pbits = (gmax * gmax).bit_length()  # X², Y² unsigned
        self.xybits = self.pbits + 1  # XY signed
        self.word_bits = 2 * self.pbits + self.xybits
        self.wq = [int(v) for v in quantized_weights(c.window_1d(), c.weight_bits)]
        self.r = len(self.wq) // 2
        self.out_bits = 1 if output == "corners" else c.bits_response
        n = 2 * self.r
        self.memory_bits = self.width * (2 * 8 + n * self.word_bits + (2 * c.bits_response if output == "corners"
                                                                       else 0))
        kq = int(round(c.k * 2**c.k_bits))
        lat_w, lat_k = weighted_sum_latency(self.wq), weighted_sum_latency([kq])
        self.wg2_clocks = 1 + lat_w + 1 + lat_w + 3 + lat_k + 1
        clocks = _WG1_CLOCKS + self.wg2_clocks + (_WG3_CLOCKS if output == "corners" else 0)
        self.latency_clocks = clocks + 1
        self.pipeline_note = (f"WG1 2+2 clocks (window, gradients, products), WG2 {self.wg2_clocks} (column, "
                              f"column sums {lat_w}, window, S {lat_w}, A/B/C, AB/C²/t, t²/AB-C², k-term {lat_k}, R), "
                              + ("WG3 2+1 (window, NMS), " if output == "corners" else "")
                              + "output register 1; frames do not overlap inside the chain")
        super().__init__({
            "i_valid": In(1), "i_ready": Out(1), "i_image": In(8),
            "o_valid": Out(1), "o_ready": In(1), "o_data": Out(self.out_bits),
        })

    @property
    def stage_radii(self) -> list[int]:
        """Window radius of each window stage."""
        return [1, self.r] + ([1] if self.output == "corners" else [])

    @property
    def clocks_per_frame(self) -> int:
        """Clocks of one frame without stalls (back to back): input, chain flush, latency."""
        W, H = self.width, self.height
        return W * H + sum(r * W + r for r in self.stage_radii) + self.latency_clocks - 1

    # -- datapath pieces -------------------------------------------------------------------
    def _gradients(self, win):
        a, b, cc = win[0]
        d, _, f = win[1]
        g, hh, ii = win[2]
        cw = self.cw
        gx = (cc - a) + cw * (f - d) + (ii - g)
        gy = (g - a) + cw * (hh - b) + (ii - cc)
        return gx, gy

    def _channels(self, word):
        p, q = self.pbits, self.xybits
        return word[:p], word[p:p + q].as_signed(), word[p + q:]

    def elaborate(self, platform):
        m = Module()
        W, H, c = self.width, self.height, self.config
        m.submodules.out = out = SkidOutput(self.out_bits)
        en = out.en
        pipe = Pipe(m, en, "p")
        short = "short_linebuffer" if self._fault == "short_linebuffer" else None

        # ---- WG1: derivative masks and products ---------------------------------------------
        wg1 = WindowGenerator(W, H, 3, 3, "reflect101", 0, (8,), _fault=short, name="wg1")
        m.submodules.wg1 = wg1
        m.d.comb += [wg1.en.eq(en), wg1.i_data[0].eq(self.i_image)]
        gx, gy = self._gradients(wg1.o_window[0])
        gx, gy = pipe.reg(gx, name="gx"), pipe.reg(gy, name="gy")
        p, q = self.pbits, self.xybits
        prod = pipe.reg(Cat((gx * gx).as_unsigned()[:p], (gx * gy)[:q], (gy * gy).as_unsigned()[:p]), name="prod")
        v1 = pipe.delay(wg1.o_valid, 2, name="wg1_v")

        # ---- WG2: Gaussian window and corner strength ---------------------------------------
        wg2 = WindowGenerator(W, H, 2 * self.r + 1, 2 * self.r + 1, "reflect101", 0, (self.word_bits,),
                              horizontal=False, name="wg2")
        m.submodules.wg2 = wg2
        m.d.comb += [wg2.en.eq(en), wg2.i_valid.eq(v1), wg2.i_data[0].eq(prod)]
        wq = self.wq

        def col_sums(rows):  # XX, XY, YY column sums and their register stages
            ch = [self._channels(w) for w in rows]
            sums = [weighted_sum(pipe, [ch[i][e] for i in range(len(wq))], wq, f"v{e}") for e in range(3)]
            return [v for v, _ in sums], sums[0][1]

        item = Item(wg2.c_valid, wg2.c_out_valid, wg2.c_last, wg2.c_xo, wg2.c_yo)
        vsum, lat = col_sums(wg2.c_col[0])
        for k in range(lat):
            item = item.delay(pipe, [], name=f"colsum{k}")
        item.data = vsum  # registered by the adder trees, aligned with the item
        zeros = [Const(0, 1)] * 3  # a constant column: all products 0
        win = column_window(m, pipe, item, W, self.r, "reflect101", zeros, "wg2h")
        S = [weighted_sum(pipe, win.data[e], wq, f"S{e}") for e in range(3)]
        lat = S[0][1]
        S = [v for v, _ in S]
        sh = 2 * c.weight_bits - c.frac_bits
        wrap = c.overflow == "wrap"
        acc = signed(c.bits_acc)  # the value fits: the register is exactly acc_bits wide
        A, C, B = (pipe.reg(store(round_shift(s, sh), c.bits_acc, wrap), shape=acc, name=nm)
                   for s, nm in zip(S, "ACB", strict=True))
        AB, CC, t = pipe.reg(A * B, name="AB"), pipe.reg(C * C, name="CC"), pipe.reg(A + B, name="t")
        tt, D = pipe.reg(t * t, name="tt"), pipe.reg(AB - CC, name="D")
        kq = int(round(c.k * 2**c.k_bits))
        K, klat = weighted_sum(pipe, [tt >> c.k_bits], [kq], "K")
        D2 = pipe.delay(D, klat, name="D2")
        rbits = c.bits_response
        R = pipe.reg(store(D2 - K, rbits, wrap), shape=signed(rbits), name="R")  # sign-extended when narrower
        v2 = pipe.delay(win.valid, lat + 4 + klat, name="wg2_v")
        last = pipe.delay(win.last, lat + 4 + klat, name="wg2_last")

        if self.output == "corners":
            # ---- WG3: threshold and 3x3 maximum ---------------------------------------------
            wg3 = WindowGenerator(W, H, 3, 3, "constant", 0, (rbits,), name="wg3")
            m.submodules.wg3 = wg3
            m.d.comb += [wg3.en.eq(en), wg3.i_valid.eq(v2), wg3.i_data[0].eq(R)]
            w = [[x.as_signed() for x in row] for row in wg3.o_window[0]]
            cen = w[1][1]
            bd = c.border_px
            xo, yo = wg3.o_x, wg3.o_y
            ok = (cen > c.threshold_q) & (xo >= bd) & (xo < W - bd) & (yo >= bd) & (yo < H - bd)
            for i in range(3):
                for j in range(3):
                    if (i, j) == (1, 1):
                        continue
                    earlier = i < 1 or (i == 1 and j < 1)
                    if self._fault == "nms_ties":
                        earlier = not earlier
                    ok = ok & ((w[i][j] < cen) if earlier else (w[i][j] <= cen))
            value = pipe.reg(ok, name="corner")
            valid, last = pipe.reg(wg3.o_valid, name="wg3_v"), pipe.reg(wg3.o_last, name="wg3_last")
        else:
            value, valid = R, v2

        m.submodules.gate = gate = FrameGate()
        m.d.comb += [
            gate.en.eq(en), gate.i_valid.eq(self.i_valid), self.i_ready.eq(gate.i_ready),
            wg1.i_valid.eq(gate.g_valid), gate.g_ready.eq(wg1.i_ready),
            gate.take_last.eq((wg1.ctl.u == W - 1) & (wg1.ctl.y == H - 1)),
            gate.done.eq(valid & last),
            out.p_valid.eq(valid), out.p_data.eq(value),
            self.o_valid.eq(out.o_valid), self.o_data.eq(out.o_data), out.o_ready.eq(self.o_ready),
        ]
        return m

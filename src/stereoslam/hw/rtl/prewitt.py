"""Prewitt AND-corners with unrolled thinning passes in Amaranth HDL.

The clock-level twin of the golden model :class:`stereoslam.hw.prewitt.PrewittBlock`
(Kalomiros and Lygouras, §III.C) and equal to it bit for bit: the same output words as the
``"prewitt"`` entry of :mod:`stereoslam.hw.registry` (1 = corner pixel after thinning).

Architecture
------------
A chain of ``1 + thinning_passes`` window stages under one global enable (see
:mod:`._features`), each a :class:`~._window.WindowGenerator` (two line buffers on one
:class:`amaranth.lib.memory.Memory`, border logic, flush) and one register of datapath:

AND stage (8-bit pixels, ``reflect101`` border)
    ``gx`` = right minus left column, ``gy`` = bottom minus top row (adders only), ``|gx| > T``
    and ``|gy| > T`` and their AND; with ``zero_frame`` the outermost rows and columns are 0.
Thinning stage ``p`` (1-bit map, zero outside the image)
    ``cx`` = ones of the right column minus ones of the left column, ``cy`` = bottom minus top row
    (the 3x3 correlations with the Prewitt masks); the centre stays 1 unless ``cx > 1`` or
    ``cy > 1`` (``rule="signed"``), or ``|cx| > 1`` or ``|cy| > 1`` (``"absolute"``).

Memory: ``2 * 8 * W`` bits for the AND stage plus ``2 * W`` bits per thinning pass.

Timing
------
A pixel per clock while ``o_ready`` is high. :class:`~._features.FrameGate` holds ``i_ready`` low
from a frame's last pixel until the chain has flushed it (with thinning passes), so frames back
to back cost ``W H + (1 + P)(W + 1) + 3 (1 + P)`` clocks each without stalls
(``P = thinning_passes``; ``W (H + 1) + 1`` for ``P = 0``, where frames overlap:
:attr:`PrewittRTL.clocks_per_frame`). The latency from the input pixel that completes an output
(``1 + P`` rows and columns later in the stream, as the golden model's) to the output word is
``latency_clocks = 3 (1 + P) + 1``: per stage two clocks of window generator and one of datapath,
plus the output register.

Faults (for the must-show tests): ``"short_linebuffer"`` (the AND stage's line buffers hold one
row fewer), ``"thinning_rule"`` (the thinning passes remove at ``> 0`` instead of ``> 1``).
"""

from __future__ import annotations

from stereoslam.errors import ConfigError
from stereoslam.hw.prewitt import PrewittBlock, PrewittBlockConfig
from stereoslam.hw.rtl import require_amaranth

require_amaranth("stereoslam.hw.rtl.prewitt")

from amaranth import Module  # noqa: E402
from amaranth.lib import wiring  # noqa: E402
from amaranth.lib.wiring import In, Out  # noqa: E402

from stereoslam.hw.rtl._features import FrameGate  # noqa: E402
from stereoslam.hw.rtl._window import Pipe, SkidOutput, WindowGenerator, silence_unused  # noqa: E402

__all__ = ["FAULTS", "PrewittRTL"]

#: deliberately broken variants (``_fault=``)
FAULTS = ("short_linebuffer", "thinning_rule")

#: clocks of one window stage: two of window generator, one datapath register
_STAGE_CLOCKS = 3


def _sum3(a, b, c):
    return a + b + c


def and_map(win, xo, yo, width, height, threshold, zero_frame):
    """The AND-stage datapath on a 3x3 window ``win[row][col]`` of 8-bit pixels (a 1-bit Value)."""
    gx = _sum3(win[0][2], win[1][2], win[2][2]) - _sum3(win[0][0], win[1][0], win[2][0])
    gy = _sum3(win[2][0], win[2][1], win[2][2]) - _sum3(win[0][0], win[0][1], win[0][2])
    hit = (abs(gx) > threshold) & (abs(gy) > threshold)
    if zero_frame:
        hit = hit & ~((xo == 0) | (xo == width - 1) | (yo == 0) | (yo == height - 1))
    return hit


def thin(win, absolute, limit=1):
    """One thinning pass on a 3x3 window ``win[row][col]`` of 1-bit values (a 1-bit Value)."""
    cx = _sum3(win[0][2], win[1][2], win[2][2]) - _sum3(win[0][0], win[1][0], win[2][0])
    cy = _sum3(win[2][0], win[2][1], win[2][2]) - _sum3(win[0][0], win[0][1], win[0][2])
    if absolute:
        remove = (cx > limit) | (cx < -limit) | (cy > limit) | (cy < -limit)
    else:
        remove = (cx > limit) | (cy > limit)
    return win[1][1] & ~remove


class PrewittRTL(wiring.Component):
    """Streaming Prewitt AND-corners + ``thinning_passes`` thinning stages (Amaranth component).

    Parameters
    ----------
    width, height : int
        Frame size, pixels.
    config : PrewittBlockConfig, optional
        The golden model's config (``PrewittBlockConfig()`` when None); validated by building the
        golden block, so bad values raise its :class:`~stereoslam.errors.ConfigError`.
    _fault : str, optional
        One of :data:`FAULTS`: a deliberately broken variant for tests.

    Attributes
    ----------
    latency_clocks : int
        ``3 (1 + thinning_passes) + 1`` clocks from the input pixel that completes an output
        (``1 + thinning_passes`` rows and columns further in raster order) to that output word.
    memory_bits : int
        Line-buffer bits (block RAM).
    pipeline_note : str

    Ports
    -----
    ``i_valid`` (in), ``i_ready`` (out), ``i_image`` (in, 8), ``o_valid`` (out), ``o_ready`` (in),
    ``o_data`` (out, 1): the contract of :mod:`stereoslam.hw.rtl`.
    """

    config_cls = PrewittBlockConfig

    def __init__(self, width: int, height: int, config: PrewittBlockConfig | None = None, *,
                 _fault: str | None = None):
        try:
            self.config = config or PrewittBlockConfig()
            if not isinstance(self.config, PrewittBlockConfig):
                raise ConfigError(f"PrewittRTL needs a PrewittBlockConfig; got {type(self.config).__name__}")
            if _fault is not None and _fault not in FAULTS:
                raise ConfigError(f"unknown PrewittRTL fault {_fault!r}; known: {', '.join(FAULTS)}")
            self.golden = PrewittBlock(width, height, self.config)  # the golden model's checks and messages
        except ConfigError:
            silence_unused(self)  # rejected: never elaborated, no "created but never used" warning
            raise
        self.width, self.height = int(width), int(height)
        self._fault = _fault
        n = 1 + self.config.thinning_passes
        self.latency_clocks = _STAGE_CLOCKS * n + 1
        self.memory_bits = 2 * 8 * self.width + 2 * self.width * self.config.thinning_passes
        self.pipeline_note = (f"{n} window stage(s) of 3 clocks each (window generator 2, datapath 1) + output "
                              f"register; frames do not overlap inside the chain")
        super().__init__({
            "i_valid": In(1), "i_ready": Out(1), "i_image": In(8),
            "o_valid": Out(1), "o_ready": In(1), "o_data": Out(1),
        })

    @property
    def clocks_per_frame(self) -> int:
        """Clocks of one frame without stalls (back to back): input, chain flush, latency."""
        W, H, n = self.width, self.height, 1 + self.config.thinning_passes
        if n == 1:
            return W * (H + 1) + 1
        return W * H + n * (W + 1) + self.latency_clocks - 1

    def elaborate(self, platform):
        m = Module()
        W, H, c = self.width, self.height, self.config
        m.submodules.out = out = SkidOutput(1)
        en = out.en
        pipe = Pipe(m, en, "p")
        short = "short_linebuffer" if self._fault == "short_linebuffer" else None
        limit = 0 if self._fault == "thinning_rule" else 1

        wg = WindowGenerator(W, H, 3, 3, "reflect101", 0, (8,), _fault=short, name="wg_and")
        m.submodules.wg_and = wg
        first = wg
        m.d.comb += [wg.en.eq(en), wg.i_data[0].eq(self.i_image)]
        value = and_map(wg.o_window[0], wg.o_x, wg.o_y, W, H, c.edge_threshold, c.zero_frame)
        valid, last = pipe.reg(wg.o_valid, name="and_v"), pipe.reg(wg.o_last, name="and_last")
        value = pipe.reg(value, name="and_map")
        for p in range(c.thinning_passes):
            wg = WindowGenerator(W, H, 3, 3, "constant", 0, (1,), name=f"wg_thin{p}")
            m.submodules[f"wg_thin{p}"] = wg
            m.d.comb += [wg.en.eq(en), wg.i_valid.eq(valid), wg.i_data[0].eq(value)]
            value = pipe.reg(thin(wg.o_window[0], c.rule == "absolute", limit), name=f"thin{p}")
            valid, last = pipe.reg(wg.o_valid, name=f"thin{p}_v"), pipe.reg(wg.o_last, name=f"thin{p}_last")

        if c.thinning_passes:
            m.submodules.gate = gate = FrameGate()
            m.d.comb += [
                gate.en.eq(en), gate.i_valid.eq(self.i_valid), self.i_ready.eq(gate.i_ready),
                first.i_valid.eq(gate.g_valid), gate.g_ready.eq(first.i_ready),
                gate.take_last.eq((first.ctl.u == W - 1) & (first.ctl.y == H - 1)),
                gate.done.eq(valid & last),
            ]
        else:
            m.d.comb += [first.i_valid.eq(self.i_valid), self.i_ready.eq(first.i_ready)]
        m.d.comb += [
            out.p_valid.eq(valid), out.p_data.eq(value),
            self.o_valid.eq(out.o_valid), self.o_data.eq(out.o_data), out.o_ready.eq(self.o_ready),
        ]
        return m

"""Shared streaming infrastructure of the RTL blocks: raster counters with flush, border logic,
line buffers on block RAM, the window generator, the output skid buffer and pipeline helpers.

Every block here follows one pipeline discipline, so that the pieces compose:

* A single **global enable** ``en`` advances every pipeline register of a block (``en = 1``: all
  stages move one place; ``en = 0``: everything holds). :class:`SkidOutput` drives ``en`` from a
  *register* (its skid slot is empty), so no combinational path runs from ``o_ready`` to
  ``i_ready`` or to the datapath, and the enable is one flip-flop's fan-out.
* Data travels as **items** tagged with a ``valid`` bit. Stateful elements (shift registers,
  latches, counters) update only on ``en & valid`` of the stage they belong to.
* The front end (:class:`RasterControl`) walks a *virtual raster* of ``width x (height + ry)``
  steps plus ``rx`` more: the first ``width * height`` steps take an input pixel each
  (``i_valid & i_ready``), the remaining ``ry * width + rx`` are flush steps with ``i_ready``
  low (vertical blanking). Step ``n`` completes output pixel ``n - (ry * width + rx)`` in raster
  order, so a frame costs ``width * (height + ry) + rx`` clocks without stalls, the output lags
  the input by ``ry`` rows and ``rx`` columns exactly as the golden
  :class:`stereoslam.hw.stream.WindowStage` does, and the last ``rx`` outputs of a row leave while
  the first ``rx`` pixels of the next row come in.

Public API (stable; other blocks import it)
-------------------------------------------
:func:`border_offsets`
    Python-side: the window offsets a border mode reads at a position (pure integers).
:func:`border_select`
    Hardware: per window tap, the offset select and "constant" flag for a position counter, for
    every mode of :data:`stereoslam.hw.stream.BORDER_MODES`.
:class:`Pipe`
    ``reg`` / ``delay`` / ``tree_sum`` helpers: registers that advance on ``en``.
:class:`RasterControl`
    Input/flush/output counters: ``step``, ``u``, ``y``, ``next_u``, ``out_valid``, ``xo``,
    ``yo``, ``last``.
:class:`WindowGenerator`
    ``n`` synchronous pixel streams in; column vectors (``c_*``, 1 register stage after the step)
    and full ``(2ry+1) x (2rx+1)`` windows (``o_*``, 2 stages) out, border applied, line buffers
    on :class:`amaranth.lib.memory.Memory` (one packed word of ``2·ry`` rows per column).
:class:`SkidOutput`
    ``o_valid``/``o_ready``/``o_data`` with a one-word skid slot; produces ``en``.
:func:`silence_unused`
    Call on ``self`` before re-raising a constructor's ConfigError (no "never used" warning).

A typical block::

    m.submodules.wg = wg = WindowGenerator(W, H, 3, 3, "replicate", data_bits=(8,))
    m.submodules.out = out = SkidOutput(out_bits)
    m.d.comb += [wg.en.eq(out.en), wg.i_valid.eq(self.i_valid), self.i_ready.eq(wg.i_ready),
                 wg.i_data[0].eq(self.i_image)]
    pipe = Pipe(m, out.en)
    value = pipe.reg(f(wg.o_window[0]))          # one stage
    m.d.comb += [out.p_valid.eq(pipe.delay(wg.o_valid, 1)), out.p_data.eq(value)]
    # connect o_valid / o_ready / o_data of the component to out.o_valid / o_ready / o_data

The latency of such a block, from the clock on which the input pixel completing an output is
taken to the clock on which that output word is first presented on ``o_data``, is
``WindowGenerator.latency + (stages of the datapath) + 1`` (the output register).
"""

from __future__ import annotations

try:
    from amaranth.hdl import Array, Cat, Const, Elaboratable, Module, Mux, Signal, Value, signed
    from amaranth.lib.memory import Memory
except ImportError:  # the 'hw' extra is missing: one clear line
    from stereoslam.hw.rtl import require_amaranth

    require_amaranth(__name__)
    raise

from stereoslam.errors import ConfigError
from stereoslam.hw.stream import BORDER_MODES, border_index, check_geometry

__all__ = [
    "FAULTS_WINDOW",
    "Pipe",
    "RasterControl",
    "SkidOutput",
    "WindowGenerator",
    "border_offsets",
    "border_select",
    "silence_unused",
]

#: Faults of the window generator that the must-show tests use.
FAULTS_WINDOW = ("short_linebuffer",)


def silence_unused(obj) -> None:
    """Mark an Elaboratable as used, so that one whose constructor rejects its configuration
    (and is never elaborated) does not also print Amaranth's "created but never used" warning."""
    obj._MustUse__used = True


def border_offsets(pos: int, n: int, r: int, mode: str) -> list[int | None]:
    """Offsets that window taps ``-r..r`` read at ``pos`` of an axis of length ``n``.

    Parameters
    ----------
    pos : int
        Centre position, ``0 <= pos < n``.
    n : int
        Axis length, ``>= 2r + 1``.
    r : int
        Window radius.
    mode : str
        One of :data:`stereoslam.hw.stream.BORDER_MODES`.

    Returns
    -------
    list of (int or None), length ``2r + 1``
        Entry ``k + r`` is the offset ``t`` in ``[-r, r]`` such that tap ``k`` reads position
        ``pos + t`` (``border_index(pos + k, n, mode) == pos + t``), or None for the constant.
    """
    out = []
    for k in range(-r, r + 1):
        j = border_index(pos + k, n, mode)
        out.append(None if j < 0 else j - pos)
    return out


def border_select(m: Module, pos: Value, n: int, r: int, mode: str, name: str):
    """Hardware border logic for one axis: per tap, an offset select and a constant flag.

    Only the ``r`` positions at each end of the axis differ from the identity, so this is a
    ``2r``-way case on the position counter (``n >= 2r + 1`` keeps the two ends apart).

    Parameters
    ----------
    m : Module
        Module that gets the combinational logic.
    pos : Value
        Centre position counter (any width/signedness; values outside ``[0, n)`` select the
        identity, i.e. don't-care).
    n, r : int
        Axis length and window radius.
    mode : str
        Border mode.
    name : str
        Signal name prefix.

    Returns
    -------
    list of (Signal, Signal), length ``2r + 1``
        For tap ``k + r``: ``sel`` in ``[0, 2r]`` (the tap reads position ``pos + sel - r``) and
        ``const`` (1: the tap reads the constant value instead).
    """
    if mode not in BORDER_MODES:
        raise ConfigError(f"border must be one of {BORDER_MODES}; got {mode!r}")
    if r == 0:
        return [(Const(0, 1), Const(0, 1))]
    sels = [Signal(range(2 * r + 1), name=f"{name}_sel{i}", init=i) for i in range(2 * r + 1)]
    consts = [Signal(name=f"{name}_const{i}") for i in range(2 * r + 1)]
    edges = sorted({e for e in range(r)} | {n - 1 - e for e in range(r)})
    with m.Switch(pos):
        for p in edges:
            offs = border_offsets(p, n, r, mode)
            stmts = []
            for i, t in enumerate(offs):
                if t is None:
                    stmts.append(consts[i].eq(1))
                elif t + r != i:
                    stmts.append(sels[i].eq(t + r))
            if stmts:
                with m.Case(p):
                    m.d.comb += stmts
    return list(zip(sels, consts, strict=True))


class Pipe:
    """Pipeline registers that advance on a global enable.

    Parameters
    ----------
    m : Module
    en : Value
        Global enable (1 = every stage moves).
    prefix : str
        Name prefix of the registers.
    """

    def __init__(self, m: Module, en: Value, prefix: str = "p"):
        self.m, self.en, self.prefix = m, en, prefix
        self._n = 0

    def _name(self, name):
        self._n += 1
        return name or f"{self.prefix}{self._n}"

    def reg(self, value, shape=None, name: str | None = None, init=0) -> Signal:
        """A register loaded with ``value`` on every enabled clock.

        Parameters
        ----------
        value : Value-castable
        shape : Shape, optional
            Register shape; the value's shape when None.
        name : str, optional
        init : int
            Reset value.

        Returns
        -------
        Signal
        """
        v = Value.cast(value)
        s = Signal(shape if shape is not None else v.shape(), name=self._name(name), init=init)
        with self.m.If(self.en):
            self.m.d.sync += s.eq(v)
        return s

    def delay(self, value, n: int, name: str | None = None) -> Value:
        """``value`` delayed by ``n`` enabled clocks (``n = 0``: the value itself)."""
        v = Value.cast(value)
        for i in range(n):
            v = self.reg(v, name=None if name is None else f"{name}_d{i + 1}")
        return v

    def tree_sum(self, terms, name: str, regs_every: int = 1):
        """Pipelined balanced adder tree over unsigned ``terms``.

        Parameters
        ----------
        terms : list of Value
            At least one term.
        name : str
        regs_every : int
            A register level after every ``regs_every`` adder levels (and one at the end).

        Returns
        -------
        total : Signal
            The registered sum (full width, no overflow).
        latency : int
            Register stages from the terms to ``total`` (>= 1).
        """
        level = [Value.cast(t) for t in terms]
        lat, depth = 0, 0
        while len(level) > 1:
            nxt = [level[i] + level[i + 1] for i in range(0, len(level) - 1, 2)]
            if len(level) % 2:
                nxt.append(level[-1])
            level = nxt
            depth += 1
            if depth % regs_every == 0 or len(level) == 1:
                level = [self.reg(v, name=f"{name}_l{depth}_{i}") for i, v in enumerate(level)]
                lat += 1
        if lat == 0:
            level = [self.reg(level[0], name=f"{name}_l0")]
            lat = 1
        return level[0], lat


class RasterControl(Elaboratable):
    """Counters of the virtual raster of a window stage (see the module docstring).

    Parameters
    ----------
    width, height : int
        Frame size.
    ry, rx : int
        Window radii (output lag in rows and columns).

    Attributes
    ----------
    en : Signal, in
        Global enable.
    i_valid : Signal, in
        An input pixel is offered.
    i_ready : Signal, out
        ``en`` and not flushing (a pixel is taken when ``i_valid & i_ready``).
    step : Signal, out
        This clock is a step of the raster (an input taken or a flush step).
    flushing : Signal, out
        The current step has no input pixel (row ``y >= height``).
    u, y : Signal, out
        Column and virtual row of the current step (``y`` up to ``height + ry``).
    next_u : Signal, out
        Column of the following step (the line-buffer prefetch address).
    out_valid : Signal, out
        The current step completes an output pixel (qualify with ``step``).
    xo, yo : Signal, out
        Coordinates of that output pixel.
    last : Signal, out
        ``out_valid`` and it is the last pixel of the frame; the counters restart after it.
    """

    def __init__(self, width: int, height: int, ry: int, rx: int):
        self.width, self.height, self.ry, self.rx = int(width), int(height), int(ry), int(rx)
        W, H = self.width, self.height
        self.en = Signal()
        self.i_valid = Signal()
        self.i_ready = Signal()
        self.step = Signal()
        self.flushing = Signal()
        self.u = Signal(range(W), name="u")
        self.y = Signal(range(H + self.ry + 1), name="y")
        self.next_u = Signal(range(W), name="next_u")
        self.out_valid = Signal()
        self.xo = Signal(range(W), name="xo")
        self.yo = Signal(range(H), name="yo")
        self.last = Signal()

    @property
    def steps_per_frame(self) -> int:
        """Steps of one frame: ``width * (height + ry) + rx``."""
        return self.width * (self.height + self.ry) + self.rx

    def elaborate(self, platform):
        m = Module()
        W, H, ry, rx = self.width, self.height, self.ry, self.rx
        end_u = self.u == W - 1
        m.d.comb += [
            self.flushing.eq(self.y >= H),
            self.i_ready.eq(self.en & ~self.flushing),
            self.step.eq(self.en & (self.i_valid | self.flushing)),
            self.next_u.eq(Mux(end_u, 0, self.u + 1)),
            self.out_valid.eq((self.y > ry) | ((self.y == ry) & (self.u >= rx))),
            self.last.eq(self.out_valid & (self.xo == W - 1) & (self.yo == H - 1)),
        ]
        with m.If(self.step):
            m.d.sync += self.u.eq(self.next_u)
            with m.If(end_u):
                m.d.sync += self.y.eq(self.y + 1)
            with m.If(self.out_valid):
                with m.If(self.xo == W - 1):
                    m.d.sync += [self.xo.eq(0), self.yo.eq(self.yo + 1)]
                with m.Else():
                    m.d.sync += self.xo.eq(self.xo + 1)
            with m.If(self.last):
                m.d.sync += [self.u.eq(0), self.y.eq(0), self.xo.eq(0), self.yo.eq(0)]
        return m


class WindowGenerator(Elaboratable):
    """Window generator of ``len(data_bits)`` synchronous streams, with border logic and flush.

    Stage 1 (column vectors, registered one enabled clock after the step): the ``2·ry`` previous
    rows come from one :class:`~amaranth.lib.memory.Memory` per stream (depth ``width``, one
    packed word of ``2·ry`` rows per column, synchronous read prefetched one step ahead), the
    row border is applied per tap (:func:`border_select` on the column vector's row). Stage 2
    (windows, one more clock): ``2·rx`` column vectors in shift registers, the column border
    applied on the output column ``xo``.

    Parameters
    ----------
    width, height : int
        Frame size (the window must fit: the golden model's check and message).
    win_h, win_w : int
        Odd window size.
    border : str
        One of :data:`stereoslam.hw.stream.BORDER_MODES`.
    cval : int
        Value read outside the frame in ``"constant"`` mode.
    data_bits : tuple of int
        Bit width of each stream.
    horizontal : bool
        Build stage 2 (the full windows); False for consumers of column vectors only.
    _fault : str or None
        ``"short_linebuffer"``: the line buffers hold one row fewer (the oldest row is lost and
        its tap reads the next one) -- a deliberately broken variant.

    Attributes
    ----------
    en, i_valid : Signal, in
    i_ready : Signal, out
    i_data : list of Signal, in
        One pixel per stream.
    ctl : RasterControl
        The counters (``ctl.step``, ``ctl.u``, ...).
    c_valid, c_out_valid, c_last : Signal
        Stage-1 item valid; it completes an output pixel; it is the frame's last.
    c_u, c_xo, c_yo : Signal
        Stage-1 item column and its output pixel's coordinates.
    c_col : list (stream) of list (row ``-ry..ry``) of Signal
        Stage-1 column vectors, border applied (rows of the column vector's row ``y - ry``).
    o_valid, o_last : Signal
        Stage-2 window valid (every valid window is an output pixel), last of frame.
    o_x, o_y : Signal
    o_window : list (stream) of list (row) of list (column) of Signal
        ``(2ry+1) x (2rx+1)`` windows, ``o_window[s][ry][rx]`` the centre.
    latency : int
        Enabled clocks from the step to ``o_valid`` (2), or to ``c_valid`` (1) without stage 2.
    """

    def __init__(self, width, height, win_h, win_w, border="constant", cval=0, data_bits=(8,), *,
                 horizontal=True, _fault=None, name="wg"):
        try:
            check_geometry(width, height, win_h, win_w)
            if border not in BORDER_MODES:
                raise ConfigError(f"border must be one of {BORDER_MODES}; got {border!r}")
            if _fault is not None and _fault not in FAULTS_WINDOW:
                raise ConfigError(f"unknown window-generator fault {_fault!r}; known: {FAULTS_WINDOW}")
        except ConfigError:
            silence_unused(self)
            raise
        self.width, self.height = int(width), int(height)
        self.ry, self.rx = int(win_h) // 2, int(win_w) // 2
        self.border, self.cval = border, int(cval)
        self.data_bits = tuple(int(b) for b in data_bits)
        self.horizontal = bool(horizontal)
        self._fault = _fault
        self.name = name
        self.ctl = RasterControl(self.width, self.height, self.ry, self.rx)
        self.en = self.ctl.en
        self.i_valid = self.ctl.i_valid
        self.i_ready = self.ctl.i_ready
        ns = len(self.data_bits)
        self.i_data = [Signal(b, name=f"{name}_i{s}") for s, b in enumerate(self.data_bits)]
        W, H = self.width, self.height
        self.c_valid = Signal(name=f"{name}_c_valid")
        self.c_out_valid = Signal(name=f"{name}_c_out_valid")
        self.c_last = Signal(name=f"{name}_c_last")
        self.c_u = Signal(range(W), name=f"{name}_c_u")
        self.c_xo = Signal(range(W), name=f"{name}_c_xo")
        self.c_yo = Signal(range(H), name=f"{name}_c_yo")
        self.c_col = [[Signal(self.data_bits[s], name=f"{name}_c{s}_r{r}") for r in range(2 * self.ry + 1)]
                      for s in range(ns)]
        self.o_valid = Signal(name=f"{name}_o_valid")
        self.o_last = Signal(name=f"{name}_o_last")
        self.o_x = Signal(range(W), name=f"{name}_o_x")
        self.o_y = Signal(range(H), name=f"{name}_o_y")
        self.o_window = [[[Signal(self.data_bits[s], name=f"{name}_w{s}_r{r}c{c}")
                           for c in range(2 * self.rx + 1)] for r in range(2 * self.ry + 1)]
                         for s in range(ns)]
        self.latency = 2 if self.horizontal else 1

    @property
    def steps_per_frame(self) -> int:
        """Clocks of one frame without stalls: ``width * (height + ry) + rx``."""
        return self.ctl.steps_per_frame

    def elaborate(self, platform):
        m = Module()
        m.submodules.ctl = ctl = self.ctl
        W, H, ry, rx = self.width, self.height, self.ry, self.rx
        en = self.en
        # ---- stage 1: line buffers and the row border -----------------------------------
        yc = Signal(signed(len(ctl.y) + 1), name=f"{self.name}_yc")
        m.d.comb += yc.eq(ctl.y - ry)
        vsel = border_select(m, yc, H, ry, self.border, f"{self.name}_v")
        for s, bits in enumerate(self.data_bits):
            phys = [self.i_data[s]]  # phys[j] = row y - j
            if ry > 0:
                n_rows = 2 * ry - (1 if self._fault == "short_linebuffer" else 0)
                mem = Memory(shape=bits * n_rows, depth=W, init=[])
                m.submodules[f"{self.name}_lb{s}"] = mem
                wr = mem.write_port()
                rd = mem.read_port(transparent_for=(wr,) if W == 1 else ())
                # Packed word: row y-1 in the low bits, row y-n_rows in the high bits.
                m.d.comb += [
                    wr.addr.eq(ctl.u), wr.en.eq(ctl.step),
                    wr.data.eq(self.i_data[s] if n_rows == 1 else
                               Cat(self.i_data[s], rd.data[: bits * (n_rows - 1)])),
                    rd.addr.eq(ctl.next_u), rd.en.eq(ctl.step),
                ]
                for j in range(n_rows):
                    phys.append(rd.data[j * bits: (j + 1) * bits])
                while len(phys) < 2 * ry + 1:
                    phys.append(phys[-1])  # the short line buffer: the oldest row is lost
            rev = Array(phys[2 * ry - i] for i in range(2 * ry + 1))  # rev[sel] = row yc + sel - ry
            with m.If(en):
                for r, (sel, const) in enumerate(vsel):
                    src = phys[ry - r] if ry == 0 else rev[sel]
                    m.d.sync += self.c_col[s][r].eq(Mux(const, self.cval, src) if ry else src)
        with m.If(en):
            m.d.sync += [
                self.c_valid.eq(ctl.step),
                self.c_out_valid.eq(ctl.step & ctl.out_valid),
                self.c_last.eq(ctl.step & ctl.last),
                self.c_u.eq(ctl.u), self.c_xo.eq(ctl.xo), self.c_yo.eq(ctl.yo),
            ]
        if not self.horizontal:
            return m
        # ---- stage 2: column shift registers and the column border -----------------------
        hsel = border_select(m, self.c_xo, W, rx, self.border, f"{self.name}_h")
        shift = en & self.c_valid
        for s, bits in enumerate(self.data_bits):
            for r in range(2 * ry + 1):
                sr = [Signal(bits, name=f"{self.name}_sr{s}_r{r}_{i}") for i in range(2 * rx)]
                taps = [self.c_col[s][r]] + sr  # taps[i] = column c_u - i
                with m.If(shift):
                    for i in range(2 * rx):
                        m.d.sync += sr[i].eq(taps[i])
                arr = Array(taps[2 * rx - i] for i in range(2 * rx + 1))  # arr[sel] = column xo + sel - rx
                with m.If(en):
                    for c, (sel, const) in enumerate(hsel):
                        src = taps[rx - c] if rx == 0 else arr[sel]
                        m.d.sync += self.o_window[s][r][c].eq(Mux(const, self.cval, src) if rx else src)
        with m.If(en):
            m.d.sync += [
                self.o_valid.eq(self.c_valid & self.c_out_valid),
                self.o_last.eq(self.c_valid & self.c_last),
                self.o_x.eq(self.c_xo), self.o_y.eq(self.c_yo),
            ]
        return m


class SkidOutput(Elaboratable):
    """Output register with a one-word skid slot; the source of the global enable.

    ``en`` is the registered "skid slot empty": while it is 1 the pipeline moves and its last
    stage's item (``p_valid``, ``p_data``) goes to the output register, or into the skid slot
    when the output is stalled (``o_valid & ~o_ready``); while the slot is full (``en = 0``)
    the pipeline holds, and the slot drains into the output register on the next ``o_ready``.
    No word is lost or duplicated under any ``o_ready`` pattern.

    Parameters
    ----------
    bits : int
        Output word width.

    Attributes
    ----------
    p_valid, p_data : Signal, in
        The pipeline's last stage (sampled on ``en``).
    o_valid, o_data : Signal, out
    o_ready : Signal, in
    en : Signal, out
        Global enable of the pipeline.
    """

    def __init__(self, bits: int):
        self.bits = int(bits)
        self.p_valid = Signal()
        self.p_data = Signal(self.bits)
        self.o_valid = Signal()
        self.o_data = Signal(self.bits)
        self.o_ready = Signal()
        self.en = Signal()

    def elaborate(self, platform):
        m = Module()
        s_valid = Signal()
        s_data = Signal(self.bits)
        m.d.comb += self.en.eq(~s_valid)
        with m.If(s_valid):
            with m.If(self.o_ready):
                m.d.sync += [self.o_data.eq(s_data), s_valid.eq(0)]
        with m.Else():
            with m.If(self.o_valid & ~self.o_ready):
                with m.If(self.p_valid):
                    m.d.sync += [s_data.eq(self.p_data), s_valid.eq(1)]
            with m.Else():
                m.d.sync += [self.o_valid.eq(self.p_valid), self.o_data.eq(self.p_data)]
        return m

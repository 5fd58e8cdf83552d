"""Private helpers of the feature-detector RTL (:mod:`.prewitt`, :mod:`.harris`): chaining
window stages under one global enable, and a horizontal window over a stream of column values.

Chaining
--------
A feature block is a chain of :class:`~._window.WindowGenerator` stages under the one global
enable of its :class:`~._window.SkidOutput`: stage ``k``'s registered result (an item with a
valid bit) is stage ``k + 1``'s input pixel, taken on the clock it is offered (a stage that is
not flushing always takes its input). A later stage cannot refuse an item, so it must never be
flushing the end of frame ``f`` while its predecessor already emits items of frame ``f + 1``:
:class:`FrameGate` holds the block's input (``i_ready`` low, vertical blanking) from the last
pixel of a frame until the chain's last stage has produced the frame's last item, so frames do
not overlap inside the chain. It costs the chain's flush once per frame.

Constant multipliers
--------------------
Filter weights are constants: :func:`csd_digits` writes one in canonical signed digits and
:func:`weighted_sum` builds ``sum_i w_i x_i`` from shifted adds (pre-adding the two taps of a
symmetric window first) in a pipelined adder tree (:func:`adder_tree`), so that DSP blocks are
left to the products of two signals. :func:`weighted_sum_latency` gives its register stages
without building it.

Column windows
--------------
:func:`column_window` is stage 2 of :class:`~._window.WindowGenerator` for one value per column
(e.g. the weighted vertical sum of a separable filter): a ``2 rx``-deep shift register and the
column border of :func:`~._window.border_select`, with the same item timing, so a separable
window needs ``2 rx + 1`` column values in registers instead of the whole window.
"""

from __future__ import annotations

from amaranth.hdl import Array, Const, Elaboratable, Module, Mux, Signal

from stereoslam.hw.rtl._window import Pipe, border_select

__all__ = ["FrameGate", "Item", "adder_tree", "adder_tree_latency", "column_window", "csd_digits", "weighted_sum",
           "weighted_sum_latency"]


def csd_digits(c: int) -> list[tuple[int, int]]:
    """Canonical signed-digit form of a non-negative integer: ``c = sum(sign * 2**shift)``.

    Parameters
    ----------
    c : int
        Any integer (a negative one gets the digits of ``-c`` with the signs flipped).

    Returns
    -------
    list of (shift, sign)
        Non-adjacent nonzero digits, fewest adders (empty for 0).

    Examples
    --------
    >>> csd_digits(7)
    [(0, -1), (3, 1)]
    """
    if c < 0:
        return [(k, -d) for k, d in csd_digits(-c)]
    out, k, c = [], 0, int(c)
    while c:
        if c & 1:
            d = 2 - (c & 3)  # +1 or -1
            out.append((k, d))
            c -= d
        c >>= 1
        k += 1
    return out


def adder_tree_latency(n: int, regs_every: int = 2) -> int:
    """Register stages of :func:`adder_tree` over ``n`` terms (0 terms: 1, a zero register)."""
    lat, depth = 0, 0
    while n > 1:
        n = (n + 1) // 2
        depth += 1
        if depth % regs_every == 0 or n == 1:
            lat += 1
    return max(lat, 1)


def adder_tree(pipe: Pipe, terms, name: str, regs_every: int = 2):
    """Balanced adder tree over signed or unsigned ``terms`` with a register after every
    ``regs_every`` adder levels and at the end (exact widths).

    Returns
    -------
    total : Signal
    latency : int
        ``adder_tree_latency(len(terms), regs_every)``.
    """
    return pipe.tree_sum(list(terms) or [Const(0, 1)], name, regs_every)  # signed terms keep their sign


def _pairs(weights):
    """``(weight, [tap indices])`` groups: symmetric taps share one weight (pre-added)."""
    w = [int(v) for v in weights]
    n = len(w)
    if w == w[::-1]:
        return [(w[i], [i, n - 1 - i]) for i in range(n // 2)] + ([(w[n // 2], [n // 2])] if n % 2 else [])
    return [(wi, [i]) for i, wi in enumerate(w)]


def weighted_sum_latency(weights, regs_every: int = 2) -> int:
    """Register stages of :func:`weighted_sum` with these ``weights``."""
    return adder_tree_latency(sum(len(csd_digits(w)) for w, _ in _pairs(weights)), regs_every)


def weighted_sum(pipe: Pipe, values, weights, name: str, regs_every: int = 2):
    """``sum_i weights[i] * values[i]`` exactly, from shifted adds of the canonical signed digits
    of each constant integer weight (symmetric taps pre-added), in a pipelined adder tree.

    Returns
    -------
    total : Signal
    latency : int
        :func:`weighted_sum_latency`.
    """
    terms = []
    for w, idx in _pairs(weights):
        x = values[idx[0]] if len(idx) == 1 else values[idx[0]] + values[idx[1]]
        for shift, sign in csd_digits(w):
            t = x << shift
            terms.append(t if sign > 0 else -t)
    return adder_tree(pipe, terms, name, regs_every)


class Item:
    """One pipeline item: ``valid``, ``out_valid`` (it completes an output pixel), ``last``
    (last of the frame), output coordinates ``xo``, ``yo`` and the data Values of a stage."""

    def __init__(self, valid, out_valid, last, xo, yo, data=()):
        self.valid, self.out_valid, self.last, self.xo, self.yo = valid, out_valid, last, xo, yo
        self.data = list(data)

    def delay(self, pipe: Pipe, data=None, name: str = "it") -> Item:
        """The item one enabled clock later (registers), with new ``data`` Values if given."""
        d = self.data if data is None else data
        return Item(pipe.reg(self.valid, name=f"{name}_v"), pipe.reg(self.out_valid, name=f"{name}_ov"),
                    pipe.reg(self.last, name=f"{name}_last"), pipe.reg(self.xo, name=f"{name}_xo"),
                    pipe.reg(self.yo, name=f"{name}_yo"), [pipe.reg(v, name=f"{name}_d{i}") for i, v in enumerate(d)])


def column_window(m: Module, pipe: Pipe, item: Item, width: int, rx: int, border: str, cval_values,
                  name: str):
    """Horizontal ``2 rx + 1`` window over an item stream of column values, border applied.

    Parameters
    ----------
    m : Module
    pipe : Pipe
        Registers on the global enable.
    item : Item
        Column items, one per raster step (``item.valid``), ``item.data`` the column's values;
        ``item.xo`` is the output column of the step (valid when ``item.out_valid``).
    width : int
        Frame width.
    rx : int
        Window radius.
    border : str
        Border mode of the columns.
    cval_values : list of Value
        The column values of a constant column (``"constant"`` mode).
    name : str

    Returns
    -------
    Item
        One register stage later: ``valid`` = a window of an output pixel, ``data[e][c]`` the
        value ``e`` of window column ``c`` (``c = rx`` the centre).
    """
    hsel = border_select(m, item.xo, width, rx, border, f"{name}_h")
    shift = pipe.en & item.valid
    window = []
    for e, v in enumerate(item.data):
        sr = [Signal(v.shape(), name=f"{name}_sr{e}_{i}") for i in range(2 * rx)]
        taps = [v] + sr  # taps[i] = column u - i
        with m.If(shift):
            for i in range(2 * rx):
                m.d.sync += sr[i].eq(taps[i])
        arr = Array(taps[2 * rx - i] for i in range(2 * rx + 1))  # arr[sel] = column xo + sel - rx
        cols = []
        for c, (sel, const) in enumerate(hsel):
            src = taps[rx - c] if rx == 0 else arr[sel]
            cols.append(pipe.reg(Mux(const, cval_values[e], src) if rx else src, name=f"{name}_w{e}_{c}"))
        window.append(cols)
    return Item(pipe.reg(item.valid & item.out_valid, name=f"{name}_v"), pipe.reg(item.out_valid, name=f"{name}_ov"),
                pipe.reg(item.valid & item.last, name=f"{name}_last"), pipe.reg(item.xo, name=f"{name}_xo"),
                pipe.reg(item.yo, name=f"{name}_yo"), window)


class FrameGate(Elaboratable):
    """Holds a chain's input from the last pixel of a frame until its last output item.

    Attributes
    ----------
    en : Signal, in
        Global enable.
    i_valid, i_ready : Signal, in/out
        The block's input handshake (outside).
    g_valid, g_ready : Signal, out/in
        The first stage's handshake (inside).
    take_last : Signal, in
        The pixel taken on this clock is the frame's last (``g_valid & g_ready`` qualified here).
    done : Signal, in
        The chain's last stage emits the frame's last item on this enabled clock.
    busy : Signal, out (register)
        The chain is flushing a frame; the input is held.
    """

    def __init__(self):
        self.en = Signal()
        self.i_valid = Signal()
        self.i_ready = Signal()
        self.g_valid = Signal()
        self.g_ready = Signal()
        self.take_last = Signal()
        self.done = Signal()
        self.busy = Signal()

    def elaborate(self, platform):
        m = Module()
        m.d.comb += [
            self.g_valid.eq(self.i_valid & ~self.busy),
            self.i_ready.eq(self.g_ready & ~self.busy),
        ]
        with m.If(self.g_valid & self.g_ready & self.take_last):
            m.d.sync += self.busy.eq(1)
        with m.Elif(self.en & self.done):
            m.d.sync += self.busy.eq(0)
        return m

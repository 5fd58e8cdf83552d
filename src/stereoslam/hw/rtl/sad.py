"""SAD stereo RTL: D window-level-parallel processing elements and a pipelined winner-take-all
comparator tree (Kalomiros and Lygouras, Fig. 2), bit-exact with
:class:`stereoslam.hw.sad.SADBlock`.

Datapath, one pixel pair per clock (every stage a register on the global enable):

1. :class:`~stereoslam.hw.rtl._window.WindowGenerator` (column vectors only): ``window - 1``
   rows of each camera in one block-RAM line buffer each, the row border applied;
2. the right column vectors of the last ``max_disparity - 1`` columns in a shift register, and
   the right column 0 of the row (the cost-domain border pairs ``L[u]`` with
   ``R[clamp(u - d)]``, as the golden model and the dense frame API do);
3. per PE ``d``: ``window`` absolute differences of column ``u`` (registered) and their
   pipelined adder tree -> the cost column ``cc_d(u)``;
4. per PE: ``window - 1`` cost columns in a shift register, the column border selecting the
   taps of output column ``xo`` (mapped columns repeat cost columns; ``"constant"`` reads the
   golden model's ``sum |0 - R[0]|`` column), a pipelined adder tree -> the window SAD;
5. the accumulator register of ``acc_bits`` (saturate or wrap, as ``overflow``) and the
   candidate-valid flag ``xo >= d``;
6. :func:`~stereoslam.hw.rtl._wta.wta_tree` (ties to the smaller d), then the edge rule and the
   golden registry's encoding ``valid << dbits | d``.

``border_domain="pixel"`` (the border applied to each pixel stream, the right window the left
one shifted by ``d``) uses :func:`pixel_matcher_datapath` instead of steps 2-4: full windows of
both cameras and ``window²`` element costs per PE (no column reuse).

Deliberately broken variants (``_fault``): ``"wta_tie"`` (ties go to the larger d) and
``"short_linebuffer"`` (line buffers one row short).

:func:`matcher_datapath` (steps 2-6) is shared with the census block, whose PEs compare census
codes with ``popcount(l ^ r)`` instead of ``|l - r|``.
"""

from __future__ import annotations

try:
    from amaranth.hdl import Array, Const, Module, Mux, Signal
    from amaranth.lib import wiring
    from amaranth.lib.wiring import In, Out
except ImportError:  # the 'hw' extra is missing: one clear line
    from stereoslam.hw.rtl import require_amaranth

    require_amaranth(__name__)
    raise

from stereoslam.errors import ConfigError
from stereoslam.hw.fixed_point import bits_for_unsigned
from stereoslam.hw.rtl._window import Pipe, SkidOutput, WindowGenerator, border_select, silence_unused
from stereoslam.hw.rtl._wta import wta_tree

__all__ = ["FAULTS", "SADRTL", "matcher_datapath", "pixel_matcher_datapath"]

FAULTS = ("wta_tie", "short_linebuffer")


def disparity_bits(config) -> int:
    """Output word width: the largest disparity's bits plus the valid bit (the registry's)."""
    return bits_for_unsigned(config.max_disparity - 1) + 1


def check_matcher_hw(config, fault, what: str) -> None:
    """The fault name of a matcher block (no other hardware-only limit: every golden config builds)."""
    if fault is not None and fault not in FAULTS:
        raise ConfigError(f"unknown fault {fault!r} of {what}; known: {', '.join(FAULTS)}")


def init_matcher(block: wiring.Component, width: int, height: int, config, fault, golden_cls, config_cls):
    """Check a stereo block's config as its golden model does, then give it the stereo ports.

    Parameters
    ----------
    block : wiring.Component
        The block being built (``SADRTL``, ``CensusRTL``): gains ``width``, ``height``,
        ``config``, ``_fault`` and ``out_bits``, and the ports ``i_valid``, ``i_ready``,
        ``i_left``, ``i_right`` (8 bits), ``o_valid``, ``o_ready``, ``o_data`` (``out_bits``).
    width, height : int
        Frame size, pixels.
    config : frozen dataclass or None
        ``config_cls`` (its defaults when None).
    fault : str or None
        A deliberately broken variant (:data:`FAULTS`).
    golden_cls, config_cls : type
        The golden block (built once for its checks and messages) and its config class.

    Returns
    -------
    config
        The checked config.

    Raises
    ------
    ConfigError
        The golden model's reason, a config of another class or an unknown fault.
    """
    name = type(block).__name__
    try:
        config = config or config_cls()
        if not isinstance(config, config_cls):
            raise ConfigError(f"{name} needs a {config_cls.__name__}; got {type(config).__name__}")
        golden_cls(width, height, config)  # the golden model's checks and messages
        check_matcher_hw(config, fault, name)
    except ConfigError:
        silence_unused(block)
        raise
    block.width, block.height, block.config, block._fault = int(width), int(height), config, fault
    block.out_bits = disparity_bits(config)
    wiring.Component.__init__(block, {"i_valid": In(1), "i_ready": Out(1), "i_left": In(8), "i_right": In(8),
                                      "o_valid": Out(1), "o_ready": In(1), "o_data": Out(block.out_bits)})
    return config


def absdiff_cost(pipe: Pipe, left, right, name: str):
    """``|left - right|`` of two pixels, registered; returns (value, latency 1)."""
    diff = Mux(left >= right, left - right, right - left)
    return pipe.reg(diff[: len(left)], name=name), 1


def matcher_datapath(m: Module, pipe: Pipe, wg: WindowGenerator, config, elem_cost, border: str, *,
                     tie_to_larger: bool = False, name: str = "pe"):
    """The D PEs, accumulators, comparator tree and output encoding of a matcher block.

    Parameters
    ----------
    m : Module
    pipe : Pipe
        On the block's global enable.
    wg : WindowGenerator
        Two streams (left, right), ``horizontal=False``; its column vectors feed the PEs.
    config : SADBlockConfig or CensusBlockConfig
        Disparity range, ``bits``, ``overflow``, ``edge``.
    elem_cost : callable ``(pipe, l, r, name) -> (Value, latency)``
        Cost of one element pair (registered inside); the same latency for every call.
    border : str
        Column border mode of the aggregation window.
    tie_to_larger : bool
        The broken WTA tie rule.
    name : str

    Returns
    -------
    valid : Value
        An output word is at the end of the datapath.
    word : Value
        The encoded disparity ``valid << dbits | d`` (0 for invalid).
    latency : int
        Enabled clocks from ``wg.c_valid`` to ``valid``.
    """
    W = wg.width
    ry, rx = wg.ry, wg.rx
    lo, hi = config.min_disparity, config.max_disparity
    D = hi - lo
    rows = 2 * ry + 1
    Lc, Rc = wg.c_col[0], wg.c_col[1]
    rbits = wg.data_bits[1]
    item = wg.c_valid & pipe.en
    # ---- right column vectors: columns u - i, i < max_disparity; and column 0 of the row ----
    taps_r = [Rc]
    for i in range(1, hi):
        regs = [Signal(rbits, name=f"{name}_rsr{i}_r{r}") for r in range(rows)]
        with m.If(item):
            m.d.sync += [regs[r].eq(taps_r[-1][r]) for r in range(rows)]
        taps_r.append(regs)
    col0_reg = [Signal(rbits, name=f"{name}_rcol0_r{r}") for r in range(rows)]
    # Column flags are registered beside wg.c_u from the raster counter (short paths at D = 64).
    at0 = pipe.reg(wg.ctl.u == 0, name=f"{name}_at0")
    with m.If(item & at0):
        m.d.sync += [col0_reg[r].eq(Rc[r]) for r in range(rows)]
    col0 = [Signal(rbits, name=f"{name}_rcol0_now_r{r}") for r in range(rows)]
    m.d.comb += [col0[r].eq(Mux(at0, Rc[r], col0_reg[r])) for r in range(rows)]
    # ---- cost columns cc_d(u) ------------------------------------------------------------
    cc, lat_cc = [], None
    for k in range(D):
        d = lo + k
        use = pipe.reg(wg.ctl.u >= d, name=f"{name}{d}_use")  # column u pairs with u - d, else column 0
        terms = []
        for r in range(rows):
            if d > 0:
                rsel = Signal(rbits, name=f"{name}{d}_r{r}")
                m.d.comb += rsel.eq(Mux(use, taps_r[d][r], col0[r]))
            else:
                rsel = taps_r[0][r]
            t, lat_e = elem_cost(pipe, Lc[r], rsel, f"{name}{d}_e{r}")
            terms.append(t)
        s, lat_t = pipe.tree_sum(terms, f"{name}{d}_col")
        cc.append(s)
        lat_cc = lat_e + lat_t
    const = border == "constant" and rx > 0
    if const:  # the golden cost-domain constant column: left 0 against right column 0
        terms = [elem_cost(pipe, Const(0, len(Lc[r])), col0[r], f"{name}_k_e{r}")[0] for r in range(rows)]
        ccc, _ = pipe.tree_sum(terms, f"{name}_k_col")
    valid_h = pipe.delay(wg.c_valid, lat_cc, f"{name}_vh")
    outv_h = pipe.delay(wg.c_out_valid, lat_cc, f"{name}_ovh")
    u_h = pipe.delay(wg.c_u, lat_cc, f"{name}_uh")
    xo_h = pipe.delay(wg.c_xo, lat_cc, f"{name}_xoh")
    item_h = valid_h & pipe.en
    # ---- horizontal: cost-column shift registers and the column border ----------------------
    hsel = border_select(m, xo_h, W, rx, border, f"{name}_h")
    if const:
        ccc_row = Signal.like(ccc, name=f"{name}_k_row")  # the constant of the row being output
        with m.If(item_h & (u_h == W - 1)):
            m.d.sync += ccc_row.eq(ccc)
    sums = []
    lat_sum = None
    for k in range(D):
        taps = [cc[k]]
        for i in range(2 * rx):
            reg = Signal.like(cc[k], name=f"{name}{lo + k}_hsr{i}")
            with m.If(item_h):
                m.d.sync += reg.eq(taps[-1])
            taps.append(reg)
        arr = Array(taps[2 * rx - i] for i in range(2 * rx + 1)) if rx else None
        sel_terms = []
        for c, (sel, is_const) in enumerate(hsel):
            src = arr[sel] if rx else taps[0]
            if const:
                side = ccc if c < rx else ccc_row  # left border: this row; right border: the latched row
                src = Mux(is_const, side, src)
            sel_terms.append(pipe.reg(src, name=f"{name}{lo + k}_tap{c}"))
        s, lat_t = pipe.tree_sum(sel_terms, f"{name}{lo + k}_win")
        sums.append(s)
        lat_sum = 1 + lat_t
    xo_q = pipe.delay(xo_h, lat_sum, f"{name}_xoq")
    outv_q = pipe.delay(valid_h & outv_h, lat_sum, f"{name}_ovq")
    valid, word, lat_c = _choose(pipe, sums, xo_q, outv_q, config, tie_to_larger, name)
    return valid, word, lat_cc + lat_sum + lat_c


def _choose(pipe: Pipe, sums, xo, outv, config, tie_to_larger: bool, name: str):
    """Accumulators (``acc_bits``, saturate or wrap), candidate-valid ``xo >= d``, the comparator
    tree, the edge rule and the encoding; returns (valid, word, latency)."""
    lo, hi = config.min_disparity, config.max_disparity
    bits = config.bits
    max_acc = (1 << bits) - 1
    cands = []
    for k, s in enumerate(sums):
        if len(s) > bits:
            q = s[:bits] if config.overflow == "wrap" else Mux(s > max_acc, max_acc, s[:bits])
        else:
            q = s
        cands.append((pipe.reg(q, shape=bits, name=f"{name}{lo + k}_acc"),
                      pipe.reg(xo >= lo + k, name=f"{name}{lo + k}_ok")))
    xo_w = pipe.delay(xo, 1, f"{name}_xow")
    outv_w = pipe.delay(outv, 1, f"{name}_ovw")
    _, idx, found, lat_w = wta_tree(pipe, cands, f"{name}_wta", tie_to_larger=tie_to_larger)
    xo_f = pipe.delay(xo_w, lat_w, f"{name}_xof")
    outv_f = pipe.delay(outv_w, lat_w, f"{name}_ovf")
    db = disparity_bits(config) - 1
    ok = found
    if config.edge == "invalid":
        ok = ok & (xo_f >= hi - 1)
    word = pipe.reg(Mux(ok, (1 << db) | (idx + lo), 0), shape=db + 1, name=f"{name}_word")
    valid = pipe.delay(outv_f, 1, f"{name}_valid")
    return valid, word, 1 + lat_w + 1


def pixel_matcher_datapath(m: Module, pipe: Pipe, wg: WindowGenerator, config, elem_cost, border: str, *,
                           cval: int = 0, tie_to_larger: bool = False, name: str = "pe"):
    """The matcher datapath for ``border_domain="pixel"``: the border applied to each pixel stream and
    the right window the left window shifted by ``d``.

    The left windows come from ``wg`` (``horizontal=True``). The right operand of PE ``d``, tap ``j``
    is the padded right column ``xo + j - d``: one *slot* ``s = j - d`` of an extended right window of
    ``2·rx + D`` columns, read from a shift register of right column vectors at a fixed depth, or,
    where ``xo + s`` leaves the frame, from the column vectors the border maps to (captured per row;
    the constant for ``"constant"``). Each PE sums all ``win_h·win_w`` element costs in one pipelined
    tree (no column reuse: the border makes each padded column's cost depend on the output column).

    Parameters and returns as :func:`matcher_datapath`; ``wg`` must be built with ``horizontal=True``.
    """
    from stereoslam.hw.stream import border_index

    W = wg.width
    ry, rx = wg.ry, wg.rx
    lo, hi = config.min_disparity, config.max_disparity
    D = hi - lo
    rows = 2 * ry + 1
    Rc = wg.c_col[1]
    rbits = wg.data_bits[1]
    item = wg.c_valid & pipe.en
    n_sr = 2 * rx + hi  # taps_r[i] = right column c_u - i
    taps_r = [Rc]
    for i in range(1, n_sr):
        regs = [Signal(rbits, name=f"{name}_rsr{i}_r{r}") for r in range(rows)]
        with m.If(item):
            m.d.sync += [regs[r].eq(taps_r[-1][r]) for r in range(rows)]
        taps_r.append(regs)
    const = border == "constant"
    # the item is in the next row, its output in the previous one (flags registered beside wg.c_u)
    wrap = pipe.reg(wg.ctl.xo > wg.ctl.u, name=f"{name}_wrap")
    last_col = pipe.reg(wg.ctl.u == W - 1, name=f"{name}_lastcol")
    left_pad, right_pad = {}, {}
    if not const:
        for k in range(1, rx + 1):
            mk = border_index(-k, W, border)
            reg = [Signal(rbits, name=f"{name}_lp{k}_r{r}") for r in range(rows)]
            out = [Signal(rbits, name=f"{name}_lpo{k}_r{r}") for r in range(rows)]
            now = [Signal(rbits, name=f"{name}_lpn{k}_r{r}") for r in range(rows)]
            use = [Signal(rbits, name=f"{name}_lpu{k}_r{r}") for r in range(rows)]
            hit = pipe.reg(wg.ctl.u == mk, name=f"{name}_lphit{k}")
            with m.If(item & hit):
                m.d.sync += [reg[r].eq(Rc[r]) for r in range(rows)]
            m.d.comb += [now[r].eq(Mux(hit, Rc[r], reg[r])) for r in range(rows)]
            with m.If(item & last_col):
                m.d.sync += [out[r].eq(now[r]) for r in range(rows)]
            m.d.comb += [use[r].eq(Mux(wrap, out[r], now[r])) for r in range(rows)]
            left_pad[k] = use
            nk = border_index(W - 1 + k, W, border)
            rp = [Signal(rbits, name=f"{name}_rp{k}_r{r}") for r in range(rows)]
            with m.If(item & pipe.reg(wg.ctl.u == nk, name=f"{name}_rphit{k}")):
                m.d.sync += [rp[r].eq(Rc[r]) for r in range(rows)]
            right_pad[k] = rp
    at = {}

    def xo_is(v):
        if v not in at:
            at[v] = pipe.reg(wg.ctl.xo == v, name=f"{name}_xo_is{v}")  # == (wg.c_xo == v)
        return at[v]

    slots = {}
    for sl in range(-rx - (hi - 1), rx - lo + 1):
        regs = []
        for r in range(rows):
            expr = taps_r[rx - sl][r]
            for k in range(1, rx + 1):
                for xv, pad in ((-k - sl, left_pad.get(k)), (W - 1 + k - sl, right_pad.get(k))):
                    if 0 <= xv <= W - 1:
                        expr = Mux(xo_is(xv), cval if const else pad[r], expr)
            regs.append(pipe.reg(expr, shape=rbits, name=f"{name}_slot{sl - (-rx - (hi - 1))}_r{r}"))
        slots[sl] = regs
    # ---- PEs: element costs over the whole window, one adder tree each -----------------------
    Lw = wg.o_window[0]
    sums, lat_pe = [], None
    for k in range(D):
        d = lo + k
        terms = []
        for r in range(rows):
            for j in range(-rx, rx + 1):
                t, lat_e = elem_cost(pipe, Lw[r][j + rx], slots[j - d][r], f"{name}{d}_e{r}_{j + rx}")
                terms.append(t)
        s, lat_t = pipe.tree_sum(terms, f"{name}{d}_win")
        sums.append(s)
        lat_pe = lat_e + lat_t
    # slots are one register after the column stage, in step with wg.o_window (wg.latency 2)
    xo = pipe.delay(wg.o_x, lat_pe, f"{name}_xoq")
    outv = pipe.delay(wg.o_valid, lat_pe, f"{name}_ovq")
    valid, word, lat_c = _choose(pipe, sums, xo, outv, config, tie_to_larger, name)
    return valid, word, 1 + lat_pe + lat_c


class SADRTL(wiring.Component):
    """SAD stereo matcher in RTL, equal to :class:`stereoslam.hw.sad.SADBlock` word for word.

    Ports: ``i_valid``, ``i_ready``, ``i_left``, ``i_right`` (8 bits), ``o_valid``, ``o_ready``,
    ``o_data`` (``out_bits``: the registry's ``valid << dbits | d``).

    Clocks per frame without stalls: ``width * (height + r) + r`` with ``r = window // 2``
    (the last ``r`` rows are flushed with ``i_ready`` low).

    Parameters
    ----------
    width, height : int
        Frame size.
    config : SADBlockConfig, optional
        The golden config (``SADBlockConfig()`` when None); validated by building the golden
        block, so bad configurations raise the golden model's ConfigError.
    _fault : {"wta_tie", "short_linebuffer"}, optional
        A deliberately broken variant for the must-show tests.

    Attributes
    ----------
    latency_clocks : int
        Clocks from the clock on which the input pixel completing output ``(x, y)`` (pixel
        ``(x + r, y + r)``, or the flush step standing in for it) is taken to the clock on which
        that output word is first presented on ``o_data``, without back-pressure.
    latency_rows, latency_cols : int
        ``window // 2``: output ``(x, y)`` is completed by input ``(x + r, y + r)``, as the golden
        model's ``latency_rows``/``latency_cols``.
    pipeline_note : str
    out_bits : int
    """

    def __init__(self, width: int, height: int, config=None, *, _fault: str | None = None):
        from stereoslam.hw.sad import SADBlock, SADBlockConfig

        config = init_matcher(self, width, height, config, _fault, SADBlock, SADBlockConfig)
        self.latency_clocks = self._compute_latency()
        self.latency_rows = self.latency_cols = config.window // 2  # as the golden SADBlock
        w, D = config.window, config.num_disparities
        wta = max(0, (D - 1).bit_length())
        if config.border_domain == "pixel":
            stages = (f"window generator 2, right slots (in step with the left window), absolute differences 1, "
                      f"window adder tree {_tree_lat(w * w)}")
        else:
            stages = (f"window generator 1, absolute differences 1, column adder tree {_tree_lat(w)}, tap select 1, "
                      f"row adder tree {_tree_lat(w)}")
        self.pipeline_note = (f"{D} PEs ({config.border_domain} domain); {stages}, accumulator 1, WTA {wta}, "
                              f"encode 1, output register 1; {self.clocks_per_frame} clocks per frame")

    def _compute_latency(self) -> int:
        w = self.config.window
        wta = max(0, (self.config.num_disparities - 1).bit_length())
        if self.config.border_domain == "pixel":  # window stage, slots, |l - r|, one tree over w²
            return 1 + 1 + (1 + _tree_lat(w * w)) + 1 + wta + 1 + 1
        return 1 + (1 + _tree_lat(w)) + (1 + _tree_lat(w)) + 1 + wta + 1 + 1

    @property
    def clocks_per_frame(self) -> int:
        """Clocks of one frame without stalls (steady state, frames back to back)."""
        r = self.config.window // 2
        return self.width * (self.height + r) + r

    def elaborate(self, platform):
        m = Module()
        c = self.config
        m.submodules.wg = wg = WindowGenerator(
            self.width, self.height, c.window, c.window, c.border, 0, (8, 8), horizontal=c.border_domain == "pixel",
            _fault="short_linebuffer" if self._fault == "short_linebuffer" else None)
        m.submodules.out = out = SkidOutput(self.out_bits)
        pipe = Pipe(m, out.en, "sad")
        datapath = pixel_matcher_datapath if c.border_domain == "pixel" else matcher_datapath
        valid, word, lat = datapath(m, pipe, wg, c, absdiff_cost, c.border,
                                            tie_to_larger=self._fault == "wta_tie", name="pe")
        assert 1 + lat + 1 == self.latency_clocks, (lat, self.latency_clocks)
        m.d.comb += [
            wg.en.eq(out.en), wg.i_valid.eq(self.i_valid), self.i_ready.eq(wg.i_ready),
            wg.i_data[0].eq(self.i_left), wg.i_data[1].eq(self.i_right),
            out.p_valid.eq(valid), out.p_data.eq(word),
            self.o_valid.eq(out.o_valid), self.o_data.eq(out.o_data), out.o_ready.eq(self.o_ready),
        ]
        return m


def _tree_lat(n: int) -> int:
    """Register stages of :meth:`Pipe.tree_sum` over ``n`` terms (regs_every=1)."""
    return max(1, (n - 1).bit_length())

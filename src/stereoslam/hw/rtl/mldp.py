"""ML-DP stereo in Amaranth HDL: D cost-state PEs, a double-buffered D x N x 2-bit tag RAM and a
backtracker that walks one column per clock.

The block is the clock-level twin of the golden model :class:`stereoslam.hw.mldp.MLDPBlock`
(Kalomiros and Lygouras's ML-DP after Cox et al.) and equals it bit for bit: same recursion, same
strict tie rule (match, then left occlusion, then right occlusion), same column-minimum
normalisation and saturating ``cost_bits`` registers, same backtracking and the same output words
as the ``"mldp"`` entry of :mod:`stereoslam.hw.registry` (``valid << dbits | d``).

Architecture
------------
Forward pass (one clock per accepted pixel pair, two pipeline stages)
    A ``min_disparity + D - 1`` deep shift register of right pixels gives PE ``d`` the right pixel
    ``j = i - d`` of state column ``i``. Stage 0, the clock the pixel pair is taken: each PE
    addresses its match-cost ROM (256 entries over ``|l - r|``) with a synchronous read, one ROM
    :class:`~amaranth.lib.memory.Memory` for each pair of PEs (two read ports), so that the ROMs
    map to block RAM (a true dual-port DP16KD per pair on ECP5, one 4-kbit RAM per PE on iCE40)
    instead of ``D`` copies of a 256 x 15-bit function in LUTs (with one ROM of ``D``
    asynchronous ports the LUT ROMs were half the iCE40 logic at ``D = 8``). Stage 1, the next
    clock: each PE adds the match cost read to its own cost, adds the occlusion cost to its left
    neighbour's cost, and takes the strict minimum. The right-occlusion candidate of the golden
    model's loop (``new[d+1] + occ``, PE ``D-1`` down to PE 0 within the clock) is computed either
    as that ripple of ``D`` add-compare levels (``occlusion_chain="ripple"``) or, by default, as a
    suffix-minimum scan in ``log2(D)`` levels: with ``b[k] = base[k] + k occ`` (``base`` the match
    or left-occlusion winner of PE ``k``), ``new[d] = min_{k >= d} b[k] - d occ``, and PE ``d``'s tag
    is -1 exactly when the scan of the PEs above it is strictly below ``b[d]``, the loop's own test,
    so both give the same costs and tags. A comparator tree gives the column minimum, which is
    subtracted (``normalize``); the result saturates at ``2**cost_bits - 1``. The ``D`` 2-bit tags
    of the column are written as one ``2 D``-bit word into the tag RAM at address ``i - 1``.
Tag RAM
    One :class:`amaranth.lib.memory.Memory` of ``2 N`` words of ``2 D`` bits: two banks of
    ``D x N x 2`` bits, so that the forward pass of row ``y + 1`` fills one bank while row ``y`` is
    backtracked out of the other (block RAM, one write and one synchronous read port).
Backtracking (one clock per column)
    The column word is read at addresses ``N-1 .. 0``; a priority encoder climbs from the current
    ``d`` to the first state whose tag is not -1, a 0 tag gives the pixel that disparity, a +1
    marks it occluded and lowers ``d``.
Reorder buffer
    Backtracking runs right to left, so the row's output words go into a three-bank row memory
    (``3 N`` words of ``out_bits``, block RAM) and leave in raster order; columns
    ``x < min_disparity`` leave as 0 (invalid) without being stored. Three banks let the
    backtracker of row ``y + 2`` start while row ``y`` is still being read out when
    ``N = W``.

Timing
------
With ``o_ready`` high the block takes one pixel per clock forever (``i_ready`` stays high): a frame
of ``W x H`` pixels takes ``W H`` input clocks, and the last row leaves ``W + N + 3`` clocks after its
last pixel entered, so one frame alone takes ``W (H + 1) + N + 3`` clocks and frames back to back
cost ``W H`` clocks each. Latency from input pixel ``(x, y)`` to output pixel ``(x, y)`` is
``W + N + 3`` clocks (the golden model's ``W + N`` plus one clock of match-cost ROM read, one of
tag-RAM read and one for the row-memory write to settle). ``o_ready`` low stalls the reader;
when all three output banks and both tag banks are full, ``i_ready`` goes low.

The critical path is the match/left-occlusion add-compare, the right-occlusion chain (``log2 D``
levels with the scan, ``D`` with the ripple) and the ``log2 D``-level minimum tree, all within one
clock because each column's costs feed the next column's.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
.. [2] I. J. Cox, S. L. Hingorani, S. B. Rao and B. M. Maggs, "A maximum likelihood stereo
   algorithm", CVIU 63(3), 1996.
"""

from __future__ import annotations

from stereoslam._validate import check_choice
from stereoslam.errors import ConfigError
from stereoslam.hw.fixed_point import bits_for_unsigned
from stereoslam.hw.mldp import MLDPBlock, MLDPBlockConfig
from stereoslam.hw.registry import get_spec
from stereoslam.hw.rtl import require_amaranth
from stereoslam.hw.rtl._window import silence_unused

require_amaranth("stereoslam.hw.rtl.mldp")

from amaranth import Cat, Module, Mux, Signal, unsigned  # noqa: E402
from amaranth.lib import wiring  # noqa: E402
from amaranth.lib.memory import Memory  # noqa: E402
from amaranth.lib.wiring import In, Out  # noqa: E402

__all__ = ["MLDPRTL", "FAULTS", "OCCLUSION_CHAINS"]

#: how the right-occlusion recursion within a column is built: ``"scan"`` (log2(D) levels of
#: add-compare, the default) or ``"ripple"`` (D levels, the golden model's loop written out)
OCCLUSION_CHAINS = ("scan", "ripple")

#: deliberately broken variants for the must-show tests
FAULTS = {
    "tag_tie": "an occlusion that ties the best transition so far wins (<= instead of <)",
    "backtrack_off_by_one": "the backtracker stores column i's disparity at column i + 1",
}

_TAG_MATCH, _TAG_LEFT, _TAG_RIGHT = 0b00, 0b01, 0b11  # 0, +1, -1 as 2-bit two's complement


def _min_tree(pairs):
    """``(ok, value)`` of the minimum over the ``ok`` values of ``pairs`` (a balanced tree)."""
    while len(pairs) > 1:
        nxt = []
        for k in range(0, len(pairs) - 1, 2):
            (oa, va), (ob, vb) = pairs[k], pairs[k + 1]
            take_b = ob & (~oa | (vb < va))
            nxt.append((oa | ob, Mux(take_b, vb, va)))
        if len(pairs) % 2:
            nxt.append(pairs[-1])
        pairs = nxt
    return pairs[0]


class MLDPRTL(wiring.Component):
    """Streaming ML-DP stereo: two 8-bit pixel streams in, disparity words out (one row latency).

    Parameters
    ----------
    width, height : int
        Frame size, pixels.
    config : MLDPBlockConfig, optional
        The golden model's config (disparity range, cost model, ``cost_bits``, ``normalize``).
    occlusion_chain : {"scan", "ripple"}
        How the right-occlusion recursion of a column is built (same result; see the module docstring).
    _fault : str, optional
        A deliberately broken variant (:data:`FAULTS`), for tests that must see it differ.

    Attributes
    ----------
    latency_clocks : int
        ``W + N + 3``: clocks from input pixel ``(x, y)`` to output word ``(x, y)``.
    out_bits : int
        Output word width (the registry's ``mldp`` encoding).
    tag_ram_bits, row_buffer_bits : int
        Memory bits of the tag RAM (two banks) and of the reorder buffer (three banks).

    Raises
    ------
    ConfigError
        What the golden model rejects (``D >= width``, an impossible cost model, ...), or an
        unknown ``_fault``.
    """

    def __init__(self, width: int, height: int, config: MLDPBlockConfig | None = None, *,
                 occlusion_chain: str = "scan", _fault: str | None = None):
        try:
            golden = MLDPBlock(width, height, config)  # validates exactly as the golden model
            if _fault is not None and _fault not in FAULTS:
                raise ConfigError(f"unknown fault {_fault!r}; known: {', '.join(FAULTS)}")
            self.occlusion_chain = check_choice("occlusion_chain", occlusion_chain, OCCLUSION_CHAINS)
        except Exception:
            silence_unused(self)  # rejected: never elaborated, no "created but never used" warning
            raise
        self.golden = golden
        self.config = c = golden.config
        self._fault = _fault
        self.width, self.height = golden.width, golden.height
        self.D, self.N = golden.D, golden.N
        self.dmin = c.min_disparity
        self.lut = [int(v) for v in golden.lut]
        self.occ = int(golden.occ)
        self.max_cost = (1 << c.cost_bits) - 1
        spec = get_spec("mldp")
        self.out_bits = spec.out_bits(c)
        self.dbits = self.out_bits - 1
        # widest value of a PE's sum before normalisation (the right-occlusion ripple adds occ per PE)
        self.new_bits = bits_for_unsigned(self.max_cost + max(max(self.lut), self.occ) + self.D * self.occ)
        self.lut_bits = bits_for_unsigned(max(self.lut))
        super().__init__({
            "i_valid": In(1), "i_ready": Out(1), "i_left": In(8), "i_right": In(8),
            "o_valid": Out(1), "o_ready": In(1), "o_data": Out(self.out_bits),
        })

    @property
    def latency_clocks(self) -> int:
        """``W + N + 3`` clocks from input pixel ``(x, y)`` to output word ``(x, y)``."""
        return self.width + self.N + 3

    @property
    def pipeline_note(self) -> str:
        return (f"forward pass 1 pixel/clock with {self.D} PEs (right-occlusion {self.occlusion_chain}); "
                f"tag RAM 2 banks x {self.D}x{self.N}x2 bits; backtracking {self.N} clocks/row overlapped "
                f"with the next row's forward pass; 3-bank reorder buffer; match-cost ROMs in block RAM "
                f"(one per PE pair); latency W+N+3 = {self.latency_clocks}")

    @property
    def tag_ram_bits(self) -> int:
        return 2 * 2 * self.D * self.N

    @property
    def row_buffer_bits(self) -> int:
        return 3 * self.N * self.out_bits

    def cycles_per_frame(self, frames: int = 1) -> int:
        """Clocks to stream ``frames`` frames in and out with ``o_ready`` always high."""
        return frames * self.width * self.height + self.latency_clocks

    def elaborate(self, platform):  # noqa: C901 - one datapath, kept in one place
        m = Module()
        W, N, D, dmin = self.width, self.N, self.D, self.dmin
        cb, nbits = self.config.cost_bits, self.new_bits
        fault = self._fault

        # ---------------- memories
        m.submodules.tags = tags = Memory(shape=unsigned(2 * D), depth=2 * N, init=[])
        # one match-cost ROM per pair of PEs (two synchronous read ports: block RAM, not LUTs)
        luts = []
        for k in range(0, D, 2):
            rom = Memory(shape=unsigned(self.lut_bits), depth=256, init=self.lut)
            m.submodules[f"lut{k // 2}"] = rom
            luts += [rom, rom][: D - k]
        m.submodules.rowbuf = rowbuf = Memory(shape=unsigned(self.out_bits), depth=3 * N, init=[])
        tag_w = tags.write_port()
        tag_r = tags.read_port()
        row_w = rowbuf.write_port()
        row_r = rowbuf.read_port()

        # ---------------- bank bookkeeping
        tfull = Signal(2)  # tag bank holds a finished row not yet fully read by the backtracker
        ofull = Signal(3)  # output bank holds a finished row not yet fully read out
        fb = Signal()  # tag bank the forward pass writes
        bb = Signal()  # tag bank the backtracker reads next
        wb = Signal(range(3))  # output bank the backtracker writes next
        rb = Signal(range(3))  # output bank the reader reads

        # ---------------- forward pass, stage 0 (the clock a pixel pair is taken): column counter, right
        # pixel history, match-cost ROM addresses; stage 1 (the next clock): the PEs
        x = Signal(range(W))
        s1_valid = Signal()  # stage 1 holds a pixel pair
        s1_last = Signal()  # ... the row's last one
        s1_in_range = Signal()  # ... of a column x >= min_disparity (a state column)
        s1_fb = Signal()  # ... written into this tag bank
        icol = Signal(range(N + 1))  # state columns done in this row (the current one is icol + 1)
        nhist = dmin + D - 1
        hist = [Signal(8, name=f"rhist{k}") for k in range(nhist)]  # hist[k] = R[x - 1 - k]
        cost = [Signal(cb, name=f"cost{d}") for d in range(D)]
        reach = [Signal(1, name=f"reach{d}", init=1 if d == 0 else 0) for d in range(D)]

        fire_in = Signal()
        # bank fb is free, or the backtracker reads its address 0 this clock: stage 1 writes that
        # address (the first state column) one clock after the first pixel pair of the row is taken,
        # after the read (so the ROM stage costs no input stall)
        iss_active = Signal()
        iss_col = Signal(range(N))
        iss_bank = Signal()
        last_read = iss_active & (iss_col == 0) & (iss_bank == fb)
        m.d.comb += [
            self.i_ready.eq(~tfull.bit_select(fb, 1) | last_read),
            fire_in.eq(self.i_valid & self.i_ready),
        ]

        def rsh(d):
            k = dmin + d
            return self.i_right if k == 0 else hist[k - 1]

        new = [Signal(nbits, name=f"new{d}") for d in range(D)]
        newok = [Signal(name=f"newok{d}") for d in range(D)]
        tag = [Signal(2, name=f"tag{d}") for d in range(D)]
        occ = self.occ

        def less(v, best):
            return (v <= best) if fault == "tag_tie" else (v < best)

        # match and left occlusion of every PE (independent of the other PEs of this column)
        base, bok_, btag_, jge0_, jge1_ = [], [], [], [], []
        for d in range(D):
            rp = luts[d].read_port()  # data one clock after the address: stage 1
            l, r = self.i_left, rsh(d)
            m.d.comb += rp.addr.eq(Mux(l >= r, l - r, r - l))
            jge1 = icol >= d  # j = i - d >= 1
            jge0 = (icol + 1) >= d  # j >= 0
            best = Signal(nbits, name=f"best_m{d}")
            bok = Signal(name=f"bok_m{d}")
            btag = Signal(2, name=f"btag_m{d}")
            m.d.comb += [best.eq(cost[d] + rp.data), bok.eq(jge1 & reach[d]), btag.eq(_TAG_MATCH)]
            if d >= 1:
                v = cost[d - 1] + occ
                ok = reach[d - 1]
                take = ok & (~bok | less(v, best))
                b2, k2, t2 = Signal(nbits, name=f"best_l{d}"), Signal(name=f"bok_l{d}"), Signal(2, name=f"btag_l{d}")
                m.d.comb += [b2.eq(Mux(take, v, best)), k2.eq(bok | ok), t2.eq(Mux(take, _TAG_LEFT, btag))]
                best, bok, btag = b2, k2, t2
            base.append(best)
            bok_.append(bok)
            btag_.append(btag)
            jge0_.append(jge0)
            jge1_.append(jge1)

        if self.occlusion_chain == "ripple":
            # the golden model's loop: the right-occlusion candidate ripples from PE D-1 down to PE 0
            for d in range(D - 1, -1, -1):
                best, bok, btag = base[d], bok_[d], btag_[d]
                if d + 1 < D:
                    v = new[d + 1] + occ
                    ok = jge1_[d] & newok[d + 1]
                    take = ok & (~bok | less(v, best))
                    b2, k2 = Signal(nbits, name=f"best_r{d}"), Signal(name=f"bok_r{d}")
                    t2 = Signal(2, name=f"btag_r{d}")
                    m.d.comb += [b2.eq(Mux(take, v, best)), k2.eq(bok | ok), t2.eq(Mux(take, _TAG_RIGHT, btag))]
                    best, bok, btag = b2, k2, t2
                m.d.comb += [new[d].eq(best), newok[d].eq(bok & jge0_[d]), tag[d].eq(Mux(jge0_[d], btag, _TAG_MATCH))]
        else:
            # the same recursion as a suffix-minimum scan in log2(D) levels: with b'[k] = base[k] + k occ,
            # new[d] = min_{k >= d} b'[k] - d occ (a right occlusion adds occ per state), so the minimum is
            # exact; the tag compares the scan of the PEs above with PE d's own candidate, as the loop does
            sv = []
            sk = []
            for d in range(D):
                v = Signal(nbits, name=f"bsh{d}")
                k = Signal(name=f"bshok{d}")
                m.d.comb += [v.eq(base[d] + d * occ), k.eq(bok_[d] & jge0_[d])]
                sv.append(v)
                sk.append(k)
            own_v, own_k = list(sv), list(sk)
            stride = 1
            while stride < D:
                nv, nk = [], []
                for d in range(D):
                    if d + stride < D:
                        a_v, a_k, b_v, b_k = sv[d], sk[d], sv[d + stride], sk[d + stride]
                        take_b = b_k & (~a_k | (b_v < a_v))
                        v = Signal(nbits, name=f"scan{stride}_{d}")
                        k = Signal(name=f"scanok{stride}_{d}")
                        m.d.comb += [v.eq(Mux(take_b, b_v, a_v)), k.eq(a_k | b_k)]
                        nv.append(v)
                        nk.append(k)
                    else:
                        nv.append(sv[d])
                        nk.append(sk[d])
                sv, sk = nv, nk
                stride *= 2
            for d in range(D):
                btag = btag_[d]
                if d + 1 < D:
                    # right candidate new[d+1] + occ < base[d]  <=>  S[d+1] < base[d] + d occ
                    take = sk[d + 1] & (~bok_[d] | less(sv[d + 1], own_v[d]))
                    btag = Mux(take, _TAG_RIGHT, btag)
                m.d.comb += [new[d].eq(sv[d] - d * occ), newok[d].eq(sk[d]),
                             tag[d].eq(Mux(jge0_[d], btag, _TAG_MATCH))]
            del own_k

        colmin = Signal(nbits)
        if self.config.normalize:
            _, mv = _min_tree([(newok[d], new[d]) for d in range(D)])
            m.d.comb += colmin.eq(mv)
        in_range = Signal()
        m.d.comb += in_range.eq(x >= dmin)
        m.d.sync += [s1_valid.eq(fire_in), s1_last.eq(x == W - 1), s1_in_range.eq(in_range), s1_fb.eq(fb)]

        tag_word = Signal(2 * D)
        m.d.comb += tag_word.eq(Cat(*tag))
        m.d.comb += [
            tag_w.addr.eq(Mux(s1_fb, icol + N, icol)),
            tag_w.data.eq(tag_word),
            tag_w.en.eq(s1_valid & s1_in_range),
        ]
        with m.If(fire_in):  # stage 0
            if nhist:
                m.d.sync += hist[0].eq(self.i_right)
                m.d.sync += [hist[k].eq(hist[k - 1]) for k in range(1, nhist)]
            with m.If(x == W - 1):
                m.d.sync += [x.eq(0), fb.eq(~fb)]
            with m.Else():
                m.d.sync += x.eq(x + 1)
        with m.If(s1_valid):  # stage 1
            with m.If(s1_last):
                m.d.sync += icol.eq(0)
                m.d.sync += [cost[d].eq(0) for d in range(D)]
                m.d.sync += [reach[d].eq(1 if d == 0 else 0) for d in range(D)]
                with m.Switch(s1_fb):
                    for k in range(2):
                        with m.Case(k):
                            m.d.sync += tfull[k].eq(1)
            with m.Else():
                with m.If(s1_in_range):
                    m.d.sync += icol.eq(icol + 1)
                    for d in range(D):
                        v = Signal(nbits + 1, name=f"norm{d}")
                        m.d.comb += v.eq(new[d] - colmin)
                        m.d.sync += [cost[d].eq(Mux(v > self.max_cost, self.max_cost, v)), reach[d].eq(newok[d])]

        # ---------------- backtracking: issue stage (tag RAM read addresses N-1 .. 0)
        p_valid = Signal()
        p_col = Signal(range(N))
        p_first = Signal()
        p_obank = Signal(range(3))
        start = Signal()
        m.d.comb += start.eq(~iss_active & tfull.bit_select(bb, 1) & ~ofull.bit_select(wb, 2))
        m.d.sync += [p_valid.eq(0), p_first.eq(0)]
        with m.If(start):
            m.d.comb += tag_r.addr.eq(Mux(bb, N - 1 + N, N - 1))
            m.d.sync += [p_valid.eq(1), p_col.eq(N - 1), p_first.eq(1), p_obank.eq(wb),
                         bb.eq(~bb), wb.eq(Mux(wb == 2, 0, wb + 1))]
            if N > 1:
                m.d.sync += [iss_active.eq(1), iss_col.eq(N - 2), iss_bank.eq(bb)]
            else:
                with m.Switch(bb):
                    for k in range(2):
                        with m.Case(k):
                            m.d.sync += tfull[k].eq(0)
        with m.Elif(iss_active):
            m.d.comb += tag_r.addr.eq(Mux(iss_bank, iss_col + N, iss_col))
            m.d.sync += [p_valid.eq(1), p_col.eq(iss_col), iss_col.eq(iss_col - 1)]
            with m.If(iss_col == 0):
                m.d.sync += iss_active.eq(0)
                with m.Switch(iss_bank):
                    for k in range(2):
                        with m.Case(k):
                            m.d.sync += tfull[k].eq(0)

        # ---------------- backtracking: process stage (one column per clock)
        dreg = Signal(range(D))
        dcur = Signal(range(D))
        m.d.comb += dcur.eq(Mux(p_first, 0, dreg))
        word = tag_r.data
        dsel = Signal(range(D))
        tsel = Signal(2)
        m.d.comb += [dsel.eq(D - 1), tsel.eq(word[2 * (D - 1):2 * D])]
        for k in range(D - 1, -1, -1):  # the lowest k >= d whose tag is not -1 wins
            tk = word[2 * k:2 * k + 2]
            with m.If((dcur <= k) & (tk != _TAG_RIGHT)):
                m.d.comb += [dsel.eq(k), tsel.eq(tk)]
        out_word = Signal(self.out_bits)
        m.d.comb += out_word.eq(Mux(tsel == _TAG_MATCH, (1 << self.dbits) | (dsel + dmin), 0))
        waddr_col = Mux(p_col == N - 1, p_col, p_col + 1) if fault == "backtrack_off_by_one" else p_col
        m.d.comb += [
            row_w.addr.eq(p_obank * N + waddr_col),
            row_w.data.eq(out_word),
            row_w.en.eq(p_valid),
        ]
        done_pend = Signal()
        done_bank = Signal(range(3))
        m.d.sync += done_pend.eq(0)
        with m.If(p_valid):
            m.d.sync += dreg.eq(Mux(tsel == _TAG_MATCH, dsel, dsel - 1))
            with m.If(p_col == 0):
                m.d.sync += [done_pend.eq(1), done_bank.eq(p_obank)]

        # ---------------- reader: raster order out of the reorder buffer
        ox = Signal(range(W))
        fire_out = Signal()
        m.d.comb += [
            self.o_valid.eq(ofull.bit_select(rb, 2)),
            fire_out.eq(self.o_valid & self.o_ready),
        ]
        if dmin:
            m.d.comb += self.o_data.eq(Mux(ox < dmin, 0, row_r.data))
        else:
            m.d.comb += self.o_data.eq(row_r.data)
        ox_n = Signal(range(W))
        rb_n = Signal(range(3))
        m.d.comb += [ox_n.eq(ox), rb_n.eq(rb)]
        with m.If(fire_out):
            with m.If(ox == W - 1):
                m.d.comb += [ox_n.eq(0), rb_n.eq(Mux(rb == 2, 0, rb + 1))]
            with m.Else():
                m.d.comb += ox_n.eq(ox + 1)
        m.d.sync += [ox.eq(ox_n), rb.eq(rb_n)]
        pa = Signal(range(N))
        m.d.comb += pa.eq(Mux(ox_n >= dmin, ox_n - dmin, 0) if dmin else ox_n)
        m.d.comb += row_r.addr.eq(rb_n * N + pa)

        # ofull: set one clock after a bank's last write, cleared after its last word left
        for k in range(3):
            with m.If(done_pend & (done_bank == k)):
                m.d.sync += ofull[k].eq(1)
            with m.Elif(fire_out & (ox == W - 1) & (rb == k)):
                m.d.sync += ofull[k].eq(0)
        return m

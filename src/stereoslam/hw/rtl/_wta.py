"""Pipelined winner-take-all comparator tree: the minimum of ``n`` costs and its index, ties to
the smaller index (the smaller disparity), invalid candidates never win.

This is the comparator array of Kalomiros and Lygouras (Fig. 2): a balanced binary tree of
``ceil(log2 n)`` levels, each a comparator and two multiplexers, with a register after every
``levels_per_reg`` levels so the critical path stays one (or a few) comparator(s) long at any
``n`` (D = 64 is 6 levels). Used by the SAD and census blocks and reusable by others.

Public API: :func:`wta_tree` (inside an ``elaborate``), :class:`WTATree` (a standalone
Elaboratable with ports).
"""

from __future__ import annotations

try:
    from amaranth.hdl import Const, Elaboratable, Module, Mux, Signal, Value
except ImportError:  # the 'hw' extra is missing: one clear line
    from stereoslam.hw.rtl import require_amaranth

    require_amaranth(__name__)
    raise

from stereoslam.hw.rtl._window import Pipe

__all__ = ["WTATree", "wta_tree"]


def wta_tree(pipe: Pipe, candidates, name: str = "wta", *, tie_to_larger: bool = False, levels_per_reg: int = 1):
    """Build the comparator tree.

    Parameters
    ----------
    pipe : Pipe
        Registers advance on its enable.
    candidates : list of (cost, valid)
        In index order (index 0 = the smallest disparity); ``cost`` unsigned.
    name : str
    tie_to_larger : bool
        The deliberately broken rule (``_fault="wta_tie"``): equal costs go to the larger index.
    levels_per_reg : int
        Comparator levels between registers.

    Returns
    -------
    cost, index, valid : Value
        The winner (``valid`` = 0 when no candidate is valid; then cost and index are don't-care).
    latency : int
        Register stages from the candidates to the outputs (0 for a single candidate).
    """
    n = len(candidates)
    if n < 1:
        raise ValueError("wta_tree needs at least one candidate")
    ibits = max(1, (n - 1).bit_length())
    level = [(Value.cast(c), Const(i, ibits), Value.cast(v)) for i, (c, v) in enumerate(candidates)]
    lat, depth = 0, 0
    while len(level) > 1:
        nxt = []
        for i in range(0, len(level) - 1, 2):
            (ca, ia, va), (cb, ib, vb) = level[i], level[i + 1]
            better = (cb <= ca) if tie_to_larger else (cb < ca)
            take_b = vb & (~va | better)
            nxt.append((Mux(take_b, cb, ca), Mux(take_b, ib, ia), va | vb))
        if len(level) % 2:
            nxt.append(level[-1])
        level = nxt
        depth += 1
        if depth % levels_per_reg == 0 or len(level) == 1:
            level = [(pipe.reg(c, name=f"{name}_c{depth}_{i}"), pipe.reg(ix, name=f"{name}_i{depth}_{i}"),
                      pipe.reg(v, name=f"{name}_v{depth}_{i}")) for i, (c, ix, v) in enumerate(level)]
            lat += 1
    c, ix, v = level[0]
    return c, ix, v, lat


class WTATree(Elaboratable):
    """Standalone winner-take-all tree with ports (see :func:`wta_tree`).

    Parameters
    ----------
    n : int
        Candidates.
    cost_bits : int
    tie_to_larger : bool
    levels_per_reg : int

    Attributes
    ----------
    en : Signal, in
        Pipeline enable.
    costs, valids : list of Signal, in
    o_cost, o_index, o_valid : Signal, out
    latency : int
        Enabled clocks from the inputs to the outputs.
    """

    def __init__(self, n: int, cost_bits: int, *, tie_to_larger: bool = False, levels_per_reg: int = 1):
        self.n, self.cost_bits = int(n), int(cost_bits)
        self.tie_to_larger, self.levels_per_reg = bool(tie_to_larger), int(levels_per_reg)
        self.en = Signal()
        self.costs = [Signal(self.cost_bits, name=f"cost{i}") for i in range(self.n)]
        self.valids = [Signal(name=f"valid{i}") for i in range(self.n)]
        self.o_cost = Signal(self.cost_bits)
        self.o_index = Signal(max(1, (self.n - 1).bit_length()))
        self.o_valid = Signal()
        levels = max(0, (self.n - 1).bit_length())
        self.latency = -(-levels // self.levels_per_reg) if levels else 0

    def elaborate(self, platform):
        m = Module()
        pipe = Pipe(m, self.en, "wta")
        c, ix, v, _ = wta_tree(pipe, list(zip(self.costs, self.valids, strict=True)), tie_to_larger=self.tie_to_larger,
                               levels_per_reg=self.levels_per_reg)
        m.d.comb += [self.o_cost.eq(c), self.o_index.eq(ix), self.o_valid.eq(v)]
        return m

"""The residual-and-weight unit of semi-dense direct tracking in Amaranth HDL, one point per clock.

The clock-level twin of :func:`stereoslam.hw.residual.fixed_point_unit` (Boikos and Bouganis's
"Residual and Weight Calculation Unit", FPL 2016), equal to it bit for bit. Where the paper's
floating-point pipeline has an initiation interval of 6 clocks (shared float multipliers, dividers
and a square root), this fixed-point pipeline takes a new point on every clock: each multiplier has
registered operands and a registered product (so that synthesis maps it onto DSP blocks with their
pipeline registers), the division and square root are replaced by one reciprocal square root
(leading-one normalisation, a secant table in block RAM and one multiply).

Stages (one register each, all advancing together while the output is free or taken):

==  ==========================================================================================
1   ``r = ref - val``; ``gu ju``, ``gv jv``, ``gu^2``, ``gv^2``
2   ``p = round(gu ju + gv jv)``; ``r^2``; ``gu^2 + gv^2``
3   ``q = p^2``; ``r^2 / h^2`` (constant multiply); quality bit
4   ``var q``; ``e`` (shift, saturate)
5   ``den = sigma + var q`` (saturate); ``M = max(den, e)``
6   leading-one normalisation of ``den`` and ``M`` to 18-bit mantissas
7   mantissa product, exponent sum
8   exponent made even, table address; the table read (block RAM, registered output)
9   secant product ``b * frac``
10  ``z = a - (b frac >> 17)``
11  ``w = z << (weight_frac - z_frac) >> (E / 2)``; output register
==  ==========================================================================================

Ports: ``i_valid``/``i_ready`` and one ``i_<field>`` per input word of
:data:`stereoslam.hw.residual.FIELDS` (``ref``, ``val``, ``gu``, ``gv``, ``ju``, ``jv``, ``var``, signed
ones in two's complement); ``o_valid``/``o_ready``/``o_data`` with the packed output word of
:func:`stereoslam.hw.residual.pack_outputs` (``good << (r_bits + w_bits) | w << r_bits | r``).
``i_ready = ~o_valid | o_ready``: the whole pipeline stalls while a finished word waits.

References
----------
.. [1] K. Boikos and C.-S. Bouganis, "Semi-Dense SLAM on an FPGA SoC", FPL 2016.
"""

from __future__ import annotations

from stereoslam._validate import check_int
from stereoslam.errors import ConfigError
from stereoslam.hw.residual import (
    _MF,
    FIELDS,
    FR_BITS,
    MANT_BITS,
    RTL_LATENCY,
    RTL_STAGES,
    ResidualUnitConfig,
    ResidualWeightUnit,
)
from stereoslam.hw.rtl import require_amaranth
from stereoslam.hw.rtl._window import silence_unused

require_amaranth("stereoslam.hw.rtl.residual")

from amaranth import Cat, Module, Mux, Signal, signed, unsigned  # noqa: E402
from amaranth.lib import wiring  # noqa: E402
from amaranth.lib.memory import Memory  # noqa: E402
from amaranth.lib.wiring import In, Out  # noqa: E402

__all__ = ["ResidualWeightRTL", "ResidualRTL", "FAULTS", "CONFIG_CLS"]

#: the config class the toolchain's :func:`stereoslam.hw.rtl.registry.build_rtl` builds from parameters
CONFIG_CLS = ResidualUnitConfig

#: deliberately broken variants for the must-show tests
FAULTS = {
    "p_truncate": "p = gu ju + gv jv is truncated instead of rounded",
    "odd_exponent": "the exponent parity fix-up is left out (an odd exponent is halved as if even)",
}


def _msb(m: Module, v, width: int, name: str):
    """Index of the highest set bit of ``v`` (0 when ``v`` is 0), a priority encoder."""
    k = Signal(range(max(2, width)), name=name)
    m.d.comb += k.eq(0)
    for i in range(width):
        with m.If(v[i]):
            m.d.comb += k.eq(i)
    return k


class ResidualWeightRTL(wiring.Component):
    """Residual, Huber weight and quality bit of one point per clock.

    Parameters
    ----------
    width, height : int
        Points per run as ``width * height`` (the unit streams points; kept for the common
        ``XxxRTL(width, height, config)`` constructor, default one burst of 50).
    config : ResidualUnitConfig, optional
        Word widths and constants (``ResidualUnitConfig()`` when None).
    _fault : str, optional
        A deliberately broken variant (:data:`FAULTS`).

    Attributes
    ----------
    latency_clocks : int
        Clocks from the clock a point is taken to the clock its output word is first valid
        (:data:`stereoslam.hw.residual.RTL_LATENCY`).
    initiation_interval : int
        1: a new point every clock.
    out_bits : int
    """

    initiation_interval = 1
    config_cls = ResidualUnitConfig

    def __init__(self, width: int = 50, height: int = 1, config: ResidualUnitConfig | None = None, *,
                 _fault: str | None = None):
        try:
            unit = ResidualWeightUnit(config)
            if _fault is not None and _fault not in FAULTS:
                raise ConfigError(f"unknown fault {_fault!r}; known: {', '.join(FAULTS)}")
            self.width, self.height = check_int("width", width, 1), check_int("height", height, 1)
        except Exception:
            silence_unused(self)  # rejected: never elaborated, no "created but never used" warning
            raise
        self.config = c = unit.config
        self._fault = _fault
        self.out_bits = c.out_bits
        ports = {"i_valid": In(1), "i_ready": Out(1)}
        for f in FIELDS:
            ports[f"i_{f}"] = In(c.in_bits[f])
        ports.update({"o_valid": Out(1), "o_ready": In(1), "o_data": Out(c.out_bits)})
        super().__init__(ports)

    @property
    def latency_clocks(self) -> int:
        return RTL_LATENCY

    @property
    def pipeline_note(self) -> str:
        return (f"{RTL_LATENCY}-stage pipeline, initiation interval 1 (the paper's float unit: 6); "
                f"multipliers with registered operands and products; reciprocal square root table "
                f"{7 << self.config.table_bits} x {self._rom_bits} bits in block RAM")

    @property
    def _a_bits(self) -> int:
        return int(self.config.rsqrt_tables()[0].max()).bit_length()

    @property
    def _b_bits(self) -> int:
        return max(1, int(self.config.rsqrt_tables()[1].max()).bit_length())

    @property
    def _rom_bits(self) -> int:
        return self._a_bits + self._b_bits

    def cycles_for(self, n_points: int) -> int:
        """Clocks to stream ``n_points`` through with ``o_ready`` high: ``n + latency``."""
        return int(n_points) + RTL_LATENCY

    def elaborate(self, platform):  # noqa: C901 - one pipeline, kept in one place
        m = Module()
        c = self.config
        F = c.int_frac
        ib = c.in_bits
        NS = RTL_STAGES
        a_tab, b_tab = c.rsqrt_tables()
        ab, bbits = self._a_bits, self._b_bits
        rom_init = [int(a) | (int(b) << ab) for a, b in zip(a_tab, b_tab, strict=True)]
        m.submodules.rsqrt = rom = Memory(shape=unsigned(ab + bbits), depth=len(rom_init), init=rom_init)
        rom_r = rom.read_port()

        valid = [Signal(name=f"v{k}") for k in range(NS + 1)]  # valid[k]: stage k register holds a point
        en = Signal()
        m.d.comb += [
            en.eq(~valid[NS] | self.o_ready),
            self.i_ready.eq(en),
            self.o_valid.eq(valid[NS]),
            rom_r.en.eq(en),
        ]
        with m.If(en):
            m.d.sync += valid[0].eq(self.i_valid)
            m.d.sync += [valid[k].eq(valid[k - 1]) for k in range(1, NS + 1)]

        def reg(name, shape, value):
            s = Signal(shape, name=name)
            with m.If(en):
                m.d.sync += s.eq(value)
            return s

        # stage 0: input registers (the multipliers' operand registers)
        inp = {}
        for f in FIELDS:
            port = getattr(self, f"i_{f}")
            shape = signed(ib[f]) if c.in_signed[f] else unsigned(ib[f])
            inp[f] = reg(f"s0_{f}", shape, port.as_signed() if c.in_signed[f] else port)

        def delay(name, sig, n):
            for k in range(n):
                sig = reg(f"{name}_d{k}", sig.shape(), sig)
            return sig

        # stage 1
        r1 = reg("s1_r", signed(ib["ref"] + 1), inp["ref"] - inp["val"])
        m1 = reg("s1_guju", signed(ib["gu"] + ib["ju"]), inp["gu"] * inp["ju"])
        m2 = reg("s1_gvjv", signed(ib["gv"] + ib["jv"]), inp["gv"] * inp["jv"])
        gu2 = reg("s1_gu2", unsigned(2 * ib["gu"]), inp["gu"] * inp["gu"])
        gv2 = reg("s1_gv2", unsigned(2 * ib["gv"]), inp["gv"] * inp["gv"])
        var1 = reg("s1_var", unsigned(ib["var"]), inp["var"])
        # stage 2
        acc = Signal(signed(ib["gu"] + ib["ju"] + 1))
        m.d.comb += acc.eq(m1 + m2)
        ps = c.p_shift
        pbits = len(acc) - ps + 1
        if ps and self._fault != "p_truncate":
            p_val = (acc + (1 << (ps - 1))) >> ps
        else:
            p_val = acc >> ps
        p2 = reg("s2_p", signed(pbits), p_val)
        r2 = reg("s2_r2", unsigned(2 * len(r1)), (r1 * r1).as_unsigned())
        gsum = reg("s2_gsum", unsigned(2 * ib["gu"] + 1), gu2 + gv2)
        var2 = reg("s2_var", unsigned(ib["var"]), var1)
        # stage 3
        q3 = reg("s3_q", unsigned(2 * pbits), (p2 * p2).as_unsigned())
        hub_c = c.hub_c
        er3 = reg("s3_eraw", unsigned(len(r2) + hub_c.bit_length()), r2 * hub_c)
        kq = 6400 * (1 << (2 * F))
        good3 = reg("s3_good", 1, (r2 << 2) < (gsum + kq))
        var3 = reg("s3_var", unsigned(ib["var"]), var2)
        # stage 4
        dmax = c.den_max
        sqw = len(var3) + len(q3)
        sq_full = var3 * q3
        sq_val = sq_full >> c.sq_shift if c.sq_shift >= 0 else sq_full << (-c.sq_shift)
        sq4 = reg("s4_sq", unsigned(max(1, sqw - max(c.sq_shift, 0) - min(c.sq_shift, 0))), sq_val)
        e_sh = er3 >> c.e_shift
        e4 = reg("s4_e", unsigned(c.den_bits), Mux(e_sh > dmax, dmax, e_sh))
        good4 = reg("s4_good", 1, good3)
        # stage 5
        dsum = Signal(unsigned(len(sq4) + 1))
        m.d.comb += dsum.eq(sq4 + c.sigma_q)
        den_c = Signal(unsigned(c.den_bits))
        m.d.comb += den_c.eq(Mux(dsum > dmax, dmax, dsum))
        den5 = reg("s5_den", unsigned(c.den_bits), den_c)
        mx5 = reg("s5_m", unsigned(c.den_bits), Mux(e4 > den_c, e4, den_c))
        good5 = reg("s5_good", 1, good4)
        # stage 6: normalisation to Q1.17 mantissas
        kd = _msb(m, den5, c.den_bits, "kd")
        km = _msb(m, mx5, c.den_bits, "km")
        md6 = reg("s6_md", unsigned(MANT_BITS), (den5 << _MF) >> kd)
        mm6 = reg("s6_mm", unsigned(MANT_BITS), (mx5 << _MF) >> km)
        kd6 = reg("s6_kd", unsigned(len(kd)), kd)
        km6 = reg("s6_km", unsigned(len(km)), km)
        good6 = reg("s6_good", 1, good5)
        # stage 7: mantissa product, exponent
        prod7 = reg("s7_prod", unsigned(2 * MANT_BITS), md6 * mm6)
        ebits = len(kd6) + 2
        E7 = reg("s7_E", signed(ebits + 1), kd6 + km6 - 2 * c.den_frac)
        good7 = reg("s7_good", 1, good6)
        # stage 8: even exponent, table address (the ROM's registered output is the stage register)
        tb = c.table_bits
        odd = E7[0] if self._fault != "odd_exponent" else 0
        y = Signal(unsigned(2 * MANT_BITS + 1))
        m.d.comb += y.eq(Mux(odd, prod7 << 1, prod7))
        m.d.comb += rom_r.addr.eq((y >> (2 * _MF - tb)) - (1 << tb))
        fr8 = reg("s8_fr", unsigned(FR_BITS), (y >> (2 * _MF - tb - FR_BITS))[:FR_BITS])
        half8 = reg("s8_half", unsigned(ebits), (E7 - odd) >> 1)
        good8 = reg("s8_good", 1, good7)
        # stage 9: secant product
        a_val, b_val = rom_r.data[:ab], rom_r.data[ab:]
        bf9 = reg("s9_bf", unsigned(bbits + FR_BITS), b_val * fr8)
        a9 = reg("s9_a", unsigned(ab), a_val)
        half9 = reg("s9_half", unsigned(ebits), half8)
        good9 = reg("s9_good", 1, good8)
        # stage 10: z
        z10 = reg("s10_z", unsigned(ab), a9 - (bf9 >> FR_BITS))
        half10 = reg("s10_half", unsigned(ebits), half9)
        good10 = reg("s10_good", 1, good9)
        # stage 11: weight, output register
        wsh = c.weight_frac - c.z_frac
        w11 = reg("s11_w", unsigned(c.w_bits), (z10 << wsh) >> half10)
        good11 = reg("s11_good", 1, good10)
        # the residual travels alongside
        r_out = delay("r", r1, NS - 1)
        m.d.comb += self.o_data.eq(Cat(r_out.as_unsigned()[:c.r_bits], w11, good11))
        return m


#: the name the toolchain's registry uses
ResidualRTL = ResidualWeightRTL

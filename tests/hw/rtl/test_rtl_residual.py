"""The residual-and-weight RTL equals the fixed-point golden model bit for bit (Amaranth's
simulator), takes one point per clock, and its broken variants differ."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("amaranth")

from stereoslam.errors import ConfigError  # noqa: E402
from stereoslam.hw import residual as RW  # noqa: E402
from stereoslam.hw.rtl._window import silence_unused  # noqa: E402
from stereoslam.hw.rtl.residual import FAULTS, ResidualRTL, ResidualWeightRTL  # noqa: E402
from stereoslam.hw.rtl.simulate import simulate  # noqa: E402


def _random_inputs(c, n, seed):
    """Full-range random words (saturation paths included) mixed with small-residual points."""
    rng = np.random.default_rng(seed)
    vals = {}
    for f in RW.FIELDS:
        b = c.in_bits[f]
        lo, hi = (-(1 << (b - 1)), 1 << (b - 1)) if c.in_signed[f] else (0, 1 << b)
        vals[f] = rng.integers(lo, hi, n)
    small = rng.random(n) < 0.5  # half the points: realistic magnitudes
    vals["val"] = np.where(small, np.clip(vals["ref"] + rng.integers(-2000, 2000, n), 0, (1 << c.in_bits["val"]) - 1),
                           vals["val"])
    vals["var"] = np.where(small, vals["var"] >> 18, vals["var"])
    vals["ju"] = np.where(small, vals["ju"] >> 6, vals["ju"])
    return RW.ResidualInputs(**{f: vals[f].astype(np.int64) for f in RW.FIELDS})


def _run(c, x, **kw):
    n = len(x)
    comp = ResidualWeightRTL(n, 1, c, _fault=kw.pop("_fault", None))
    words = x.words(c)
    res = simulate(comp, {f: words[f].reshape(1, n) for f in RW.FIELDS}, **kw)
    return comp, res


@pytest.fixture(scope="module")
def room_inputs():
    c = RW.ResidualUnitConfig()
    pts = RW.room_points(size=(160, 120), level=2, seed=1)
    return RW.quantize_inputs(c, *(pts[f][:80] for f in RW.FIELDS))


def test_equals_golden_random_and_one_point_per_clock():
    c = RW.ResidualUnitConfig()
    x = _random_inputs(c, 150, seed=0)
    comp, res = _run(c, x)
    gold = RW.ResidualWeightUnit(c).process(x)["words"]
    np.testing.assert_array_equal(res.words, gold)
    # throughput, measured: n points leave in n clocks after the pipeline fills
    assert res.first_output_cycle == comp.latency_clocks == RW.RTL_LATENCY
    assert res.cycles - res.first_output_cycle == len(x)
    assert (len(x)) / (res.cycles - res.first_output_cycle) == 1.0 == 1 / comp.initiation_interval
    assert res.cycles == comp.cycles_for(len(x))
    out = RW.unpack_outputs(c, gold)
    assert 0 < out["good"].sum() < len(x) and np.any(out["r"] < 0)


def test_equals_golden_room_points_with_stalls(room_inputs):
    c = RW.ResidualUnitConfig()
    _, res = _run(c, room_inputs, o_ready_pattern=0.5, i_valid_pattern=0.7, seed=3)
    gold = RW.ResidualWeightUnit(c).process(room_inputs)["words"]
    np.testing.assert_array_equal(res.words, gold)


def test_equals_golden_other_widths():
    c = RW.ResidualUnitConfig(int_frac=4, jac_int=7, jac_frac=8, var_frac=24, p_frac=2, den_frac=6,
                              den_bits=40, table_bits=5, z_frac=16, weight_frac=30, huber_delta=2.0,
                              sigma_i2=9.0)
    x = _random_inputs(c, 60, seed=7)
    _, res = _run(c, x)
    np.testing.assert_array_equal(res.words, RW.ResidualWeightUnit(c).process(x)["words"])


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_broken_variant_differs(fault, room_inputs):
    c = RW.ResidualUnitConfig()
    # room points: half outside the Huber zone, where odd exponents occur
    x = room_inputs
    if fault == "p_truncate":  # p = 100.996 * 0.999 = 100.898 (0.75 LSB above 25829/256), s = 1
        x = _random_inputs(c, 20, seed=1)
        x.gu[:], x.ju[:], x.gv[:], x.var[:] = 25855, 1023, 0, 1 << c.var_frac
    _, res = _run(c, x, _fault=fault)
    assert not np.array_equal(res.words, RW.ResidualWeightUnit(c).process(x)["words"])


def test_constructor():
    assert ResidualRTL is ResidualWeightRTL
    comp = ResidualWeightRTL()
    silence_unused(comp)
    assert comp.out_bits == RW.ResidualUnitConfig().out_bits
    assert comp.initiation_interval == 1 and "initiation interval 1" in comp.pipeline_note
    with pytest.raises(ConfigError, match="unknown fault"):
        ResidualWeightRTL(50, 1, None, _fault="nope")
    with pytest.raises(ConfigError, match="width"):
        ResidualWeightRTL(0, 1)

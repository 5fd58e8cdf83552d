"""Fixed-point formats: widths, saturation, wrap, overflow counters."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.hw.fixed_point import FixedFormat, OverflowCounter, bits_for_signed, bits_for_unsigned


def test_widths():
    assert bits_for_unsigned(9 * 255) == 12
    assert bits_for_unsigned(25 * 255) == 13
    assert bits_for_unsigned(0) == 1
    assert bits_for_signed(-765, 765) == 11
    assert bits_for_signed(-128, 127) == 8
    assert bits_for_signed(-129, 0) == 9
    with pytest.raises(InputError):
        bits_for_unsigned(-1)


def test_saturate_and_wrap_unsigned():
    c = OverflowCounter()
    sat = FixedFormat(4, overflow="saturate")
    wrap = FixedFormat(4, overflow="wrap")
    x = np.array([0, 15, 16, 31, 40])
    assert sat.quantize_int(x, c, "s").tolist() == [0, 15, 15, 15, 15]
    assert wrap.quantize_int(x, c, "w").tolist() == [0, 15, 0, 15, 8]
    assert c.overflows == {"s": 3, "w": 3} and c.totals == {"s": 5, "w": 5}
    assert c.total == 6


def test_signed_wrap_is_twos_complement():
    f = FixedFormat(8, signed=True, overflow="wrap")
    x = np.array([127, 128, -128, -129, 300])
    expect = [((v + 128) % 256) - 128 for v in x.tolist()]
    assert f.quantize_int(x).tolist() == expect
    s = FixedFormat(8, signed=True)
    assert s.quantize_int(x).tolist() == [127, 127, -128, -128, 127]
    q = np.array([-128, -1, 0, 5, 127])
    assert np.array_equal(f.from_word(f.to_word(q)), q)
    assert f.to_word(np.array([-1]))[0] == 255


def test_float_round_trip():
    f = FixedFormat(16, frac=8, signed=True)
    x = np.array([0.5, -0.5, 1.0 / 3, -2.75, 0.001953125])
    q = f.from_float(x)
    assert q.tolist() == [128, -128, 85, -704, 1]  # ties away from zero: 0.5 LSB -> 1
    assert np.allclose(f.to_float(q), x, atol=f.resolution / 2)
    assert f.describe() == "s16.8 satu"


def test_bad_formats():
    with pytest.raises(ConfigError, match="bits"):
        FixedFormat(0)
    with pytest.raises(ConfigError, match="frac"):
        FixedFormat(8, frac=8)
    with pytest.raises(ConfigError, match="overflow"):
        FixedFormat(8, overflow="clip")
    with pytest.raises(ConfigError, match="signed"):
        FixedFormat(1, signed=True)
    with pytest.raises(InputError, match="finite"):
        FixedFormat(8).from_float([np.nan])

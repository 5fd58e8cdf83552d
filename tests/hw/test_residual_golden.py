"""The fixed-point residual-and-weight golden model: its float path is the tracker's kernel, its
error against that float path on simulated room points is small and bounded, and its vectors
folder has the layout of :mod:`stereoslam.hw.vectors`."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.hw import residual as RW
from stereoslam.hw.vectors import read_memh
from stereoslam.slam.direct.config import TrackerConfig


@pytest.fixture(scope="module")
def room():
    return RW.room_points(size=(160, 120), level=1, seed=0)


def test_float_path_is_the_tracker_kernel(room):
    cfg = TrackerConfig()
    c = RW.ResidualUnitConfig()
    assert (c.sigma_i2, c.huber_delta, c.var_weight) == (cfg.sigma_i2, cfg.huber_delta, cfg.var_weight)
    r, w, _ = RW.float_residual_weight(*(room[f] for f in RW.FIELDS), sigma_i2=cfg.sigma_i2,
                                       huber_delta=cfg.huber_delta, var_weight=cfg.var_weight)
    assert r.shape == room["r_kernel"].shape and r.size > 1000
    np.testing.assert_allclose(r, room["r_kernel"], atol=1e-4)  # float32 kernel vs float64
    np.testing.assert_allclose(w, room["w_kernel"], rtol=1e-5)
    assert np.ptp(room["ju"]) > 0.5 and np.ptp(room["var"]) > 1e-4  # the variance term is live


def test_error_against_float_is_bounded(room):
    rep = RW.error_report(points=room)
    c = RW.ResidualUnitConfig()
    assert rep.n_points == room["ref"].size
    # the residual error is the input rounding of the two intensities, at most 2 * 2^-(F+1)
    assert rep.r_max_abs <= 2.0 ** -c.int_frac + 1e-9
    assert 0 < rep.r_rms_abs < rep.r_max_abs
    # the weight: input rounding (w ~ 1/|r| outside the Huber zone) + 18-bit mantissas + the table
    assert rep.w_max_rel < 1e-3
    assert rep.w_rms_rel < 2e-4
    assert rep.good_mismatch <= rep.n_points // 1000
    assert 0.2 < rep.huber_fraction < 0.8  # both Huber zones are exercised
    assert set(rep.as_dict()) >= {"w_max_rel", "w_rms_rel", "r_max_abs"}


def test_weight_formula_on_hand_values():
    c = RW.ResidualUnitConfig()
    unit = RW.ResidualWeightUnit(c)
    # quadratic zone: r = 1.5, den = 16 + 1e-4 * (10*2 - 4*1)^2 = 16.0256 -> w = 1/den
    x = RW.quantize_inputs(c, [120.0], [118.5], [10.0], [-4.0], [2.0], [1.0], [1e-4])
    out = unit.process(x)
    r, w = unit.to_float(out)
    assert r[0] == 1.5
    assert w[0] == pytest.approx(1.0 / 16.0256, rel=2e-5)
    assert out["good"][0] == 1
    # outside the zone: r = -60, den = 16 -> w = h / (|r| sqrt(den)) = 1.5 / 240; and r^2 > 1600: bad
    x = RW.quantize_inputs(c, [60.0], [120.0], [0.0], [0.0], [0.0], [0.0], [0.0])
    out = unit.process(x)
    r, w = unit.to_float(out)
    assert r[0] == -60.0 and w[0] == pytest.approx(1.5 / 240.0, rel=2e-5)
    assert out["good"][0] == 0


def test_batches_of_50_and_packing(room):
    c = RW.ResidualUnitConfig()
    x = RW.quantize_inputs(c, *(room[f][:123] for f in RW.FIELDS))
    unit = RW.ResidualWeightUnit(c)
    out = unit.process(x)
    assert unit.batches == 3  # 50 + 50 + 23
    whole = RW.fixed_point_unit(c, x)
    for k in ("r", "w", "good"):
        np.testing.assert_array_equal(out[k], whole[k])
    back = RW.unpack_outputs(c, out["words"])
    for k in ("r", "w", "good"):
        np.testing.assert_array_equal(back[k], out[k])
    assert int(out["words"].max()) < 1 << c.out_bits
    with pytest.raises(InputError, match="at most 50 points"):
        unit.process_batch(RW.quantize_inputs(c, *(room[f][:51] for f in RW.FIELDS)))


def test_saturation_at_the_word_limits():
    c = RW.ResidualUnitConfig()
    big = [1e9]
    x = RW.quantize_inputs(c, [255.999], [0.0], big, big, big, big, big)
    assert x.gu[0] == (1 << (c.in_bits["gu"] - 1)) - 1 and x.var[0] == (1 << c.in_bits["var"]) - 1
    out = RW.fixed_point_unit(c, x)
    assert out["den"][0] == c.den_max  # den saturates, the weight stays positive and tiny
    assert 0 <= out["w"][0] < 4


def test_rsqrt_table_accuracy():
    c = RW.ResidualUnitConfig()
    a, b = c.rsqrt_tables()
    assert a.size == 7 << c.table_bits and a[0] == 1 << c.z_frac
    ys = np.linspace(1.0, 7.999, 2001)
    idx = ((ys - 1.0) * (1 << c.table_bits)).astype(int)
    fr = ((ys - 1.0) * (1 << c.table_bits) - idx) * (1 << RW.FR_BITS)
    z = (a[idx] - (b[idx] * fr.astype(np.int64) >> RW.FR_BITS)) / float(1 << c.z_frac)
    assert np.max(np.abs(z * np.sqrt(ys) - 1.0)) < 1e-5


def test_bad_config_and_inputs():
    with pytest.raises(ConfigError, match="weight_frac"):
        RW.ResidualUnitConfig(weight_frac=10, z_frac=20)
    with pytest.raises(ConfigError, match="sigma_i2"):
        RW.ResidualUnitConfig(sigma_i2=0.5)
    with pytest.raises(ConfigError, match="ResidualUnitConfig"):
        RW.ResidualWeightUnit(config={"batch": 50})
    c = RW.ResidualUnitConfig()
    with pytest.raises(InputError, match="val must be a 1-D array"):
        RW.quantize_inputs(c, [1.0, 2.0], [1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(InputError, match="finite"):
        RW.quantize_inputs(c, [math.nan], [1.0], [0.0], [0.0], [0.0], [0.0], [0.0])


def test_write_vectors_layout(room, tmp_path):
    c = RW.ResidualUnitConfig()
    pts = {f: room[f][:75] for f in RW.FIELDS}
    m = RW.write_vectors(tmp_path / "vec", c, points=pts)
    d = tmp_path / "vec"
    assert json.loads((d / "manifest.json").read_text()) == m
    assert m["block"] == "residual" and m["width"] == 75 and m["height"] == 1
    assert m["batch"] == {"points": 50, "count": 2}
    assert [i["name"] for i in m["inputs"]] == list(RW.FIELDS)
    x = RW.quantize_inputs(c, *(pts[f] for f in RW.FIELDS))
    words = x.words(c)
    for i in m["inputs"]:
        np.testing.assert_array_equal(read_memh(d / i["file"]), words[i["name"]])
    gold = RW.ResidualWeightUnit(c).process(x)["words"]
    np.testing.assert_array_equal(read_memh(d / "out.hex"), gold)
    assert m["output"]["bits"] == c.out_bits and m["latency"]["clocks"] == RW.RTL_LATENCY
    with pytest.raises(InputError):
        RW.write_vectors(d / "manifest.json" / "x", c, points=pts)

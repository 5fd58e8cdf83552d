"""Streaming Prewitt-AND corners and Harris: equal to the features frame API; fixed point."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from stereoslam.errors import ConfigError
from stereoslam.features.harris import detect_harris, harris_response
from stereoslam.features.prewitt import PrewittConfig as FramePrewitt
from stereoslam.features.prewitt import prewitt_corner_maps
from stereoslam.hw.harris import HarrisBlock, HarrisBlockConfig, HarrisResponseBlock, fixed_point_error
from stereoslam.hw.prewitt import PrewittBlock, PrewittBlockConfig


def blocky(rng, H, W, cell=4):
    img = (rng.integers(0, 2, (H // cell + 1, W // cell + 1)) * 190).astype(np.uint8)
    img = img.repeat(cell, 0).repeat(cell, 1)[:H, :W]
    return np.clip(img.astype(int) + rng.integers(0, 30, (H, W)), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("W", [23, 30, 41])
@pytest.mark.parametrize("rule", ["signed", "absolute"])
def test_prewitt_stream_equals_frame_random(W, rule):
    rng = np.random.default_rng(W)
    img = blocky(rng, 15, W)
    for passes in (0, 1, 3):
        blk = PrewittBlock(W, 15, PrewittBlockConfig(edge_threshold=96, rule=rule, thinning_passes=passes))
        maps = prewitt_corner_maps(img, FramePrewitt(edge_threshold=96, rule=rule, max_iterations=max(passes, 1)))
        ref = maps.and_map if passes == 0 else maps.thinned
        assert ref.sum() > 0 or passes > 0
        assert np.array_equal(blk.run(img), ref)
        assert np.array_equal(blk.run_pixels(img), ref)
        assert blk.latency_rows == 1 + passes


def test_prewitt_stream_equals_frame_motorcycle(motorcycle):
    L = motorcycle[0]
    H, W = L.shape
    maps = prewitt_corner_maps(L, FramePrewitt(edge_threshold=60))
    assert maps.and_map.sum() > 100
    blk = PrewittBlock(W, H, PrewittBlockConfig(edge_threshold=60, thinning_passes=max(maps.iterations, 1)))
    assert np.array_equal(blk.run(L), maps.thinned)  # until-stable result reached with that many passes


def _flag_map(feats, H, W):
    m = np.zeros((H, W), np.uint8)
    uv = feats.uv.astype(int)
    m[uv[:, 1], uv[:, 0]] = 1
    return m


@pytest.mark.parametrize("W", [21, 28, 33])
def test_harris_float_stream_bit_identical(W):
    rng = np.random.default_rng(W)
    img = blocky(rng, 17, W, cell=5)
    for cfg in (HarrisBlockConfig(threshold=1e8),
                HarrisBlockConfig(threshold=1e7, window_size=5, derivative="sobel", sigma=1.5)):
        ref = harris_response(img, cfg.frame_config())
        rb = HarrisResponseBlock(W, 17, cfg)
        assert np.array_equal(rb.run(img), ref)
        assert np.array_equal(rb.run_pixels(img), ref)
        flags = _flag_map(detect_harris(img, cfg.frame_config()), 17, W)
        hb = HarrisBlock(W, 17, cfg)
        assert np.array_equal(hb.run(img), flags)
        assert np.array_equal(hb.run_pixels(img), flags)


def test_harris_stream_equals_frame_motorcycle(motorcycle):
    L = motorcycle[0]
    H, W = L.shape
    cfg = HarrisBlockConfig(threshold=5e8)
    ref = harris_response(L, cfg.frame_config())
    assert np.array_equal(HarrisResponseBlock(W, H, cfg).run(L), ref)
    flags = HarrisBlock(W, H, cfg).run(L)
    assert np.array_equal(flags, _flag_map(detect_harris(L, cfg.frame_config()), H, W))
    assert flags.sum() > 50


def fixed_reference(img, cfg: HarrisBlockConfig):
    """Plain-numpy model of the fixed-point Harris datapath (no overflow)."""
    H, W = img.shape
    P = np.pad(img.astype(np.int64), 1, mode="reflect")
    win = np.lib.stride_tricks.sliding_window_view(P, (3, 3))
    cw = 1 if cfg.derivative == "prewitt" else 2
    mx = np.array([[-1, 0, 1], [-cw, 0, cw], [-1, 0, 1]])
    gx = (win * mx).sum(axis=(-1, -2))
    gy = (win * mx.T).sum(axis=(-1, -2))
    w = np.round(cfg.window_1d().astype(np.float64) * 2**cfg.weight_bits).astype(np.int64)
    w[len(w) // 2] += 2**cfg.weight_bits - w.sum()  # unit DC gain
    r = len(w) // 2
    sh = 2 * cfg.weight_bits - cfg.frac_bits

    def rshift(v, s):
        half = 1 << (s - 1)
        return np.where(v >= 0, (v + half) >> s, -((-v + half) >> s))

    def smooth(p):
        pp = np.pad(p, r, mode="reflect")
        h = sum(w[j] * pp[:, j : j + W] for j in range(len(w)))
        s = sum(w[i] * h[i : i + H] for i in range(len(w)))
        return rshift(s, sh)

    A, B, C = smooth(gx * gx), smooth(gy * gy), smooth(gx * gy)
    kq = int(round(cfg.k * 2**cfg.k_bits))
    t = A + B
    return A * B - C * C - kq * ((t * t) >> cfg.k_bits)


def test_harris_fixed_point_matches_reference_and_float(motorcycle):
    rng = np.random.default_rng(3)
    img = blocky(rng, 19, 27, cell=5)
    cfg = HarrisBlockConfig(threshold=1e8, arithmetic="fixed", frac_bits=4, weight_bits=10)
    out = HarrisResponseBlock(27, 19, cfg).run(img)
    assert np.array_equal(out, fixed_reference(img, cfg))
    crop = np.ascontiguousarray(motorcycle[0][100:180, 200:320])
    errs = [fixed_point_error(crop, replace(cfg, weight_bits=b, k_bits=16, threshold=5e7)) for b in (4, 8, 14)]
    assert errs[0]["max_abs_rel"] > errs[1]["max_abs_rel"] > errs[2]["max_abs_rel"]
    assert errs[2]["max_abs_rel"] < 1e-3
    assert errs[2]["corners_float"] >= 3 and errs[2]["corners_agree"] == 1.0
    assert errs[2]["overflows"]["A/B/C registers"]["overflows"] == 0


def test_harris_narrow_response_register_overflows():
    rng = np.random.default_rng(4)
    img = blocky(rng, 15, 20)
    cfg = HarrisBlockConfig(arithmetic="fixed", response_bits=24, overflow="saturate")
    blk = HarrisResponseBlock(20, 15, cfg)
    out = blk.run(img)
    assert blk.overflows.overflows["response register"] > 0
    assert out.max() <= (1 << 23) - 1 and out.min() >= -(1 << 23)


def test_feature_block_bad_configs():
    with pytest.raises(ConfigError, match="edge_threshold"):
        PrewittBlockConfig(edge_threshold=800)
    with pytest.raises(ConfigError, match="thinning_passes"):
        PrewittBlockConfig(thinning_passes=-1)
    with pytest.raises(ConfigError, match="larger than the image"):
        HarrisBlock(5, 30, HarrisBlockConfig())  # 7x7 Gaussian window in a 5-pixel-wide frame
    with pytest.raises(ConfigError, match="frac_bits"):
        HarrisBlockConfig(frac_bits=11)
    with pytest.raises(ConfigError, match="arithmetic"):
        HarrisBlockConfig(arithmetic="double")
    with pytest.raises(ConfigError, match="k must be"):
        HarrisBlockConfig(k=0.3)

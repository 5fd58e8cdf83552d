"""Streaming SAD and census stereo: equal to the dense-stereo frame API, exact references,
overflow models, memory that grows with width only, bad configurations."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from stereoslam.errors import ConfigError
from stereoslam.hw.census import CensusBlock, CensusBlockConfig
from stereoslam.hw.sad import SADBlock, SADBlockConfig
from stereoslam.stereo.dense import compute_disparity

from ._reference import sad_frame_reference


def as_float(d: np.ndarray) -> np.ndarray:
    return np.where(d < 0, np.nan, d).astype(np.float32)


def random_pair(rng, H, W, shift=3):
    right = rng.integers(0, 256, (H, W), dtype=np.uint8)
    left = np.roll(right, shift, axis=1)
    left = np.clip(left.astype(int) + rng.integers(-8, 9, (H, W)), 0, 255).astype(np.uint8)
    return left, right


@pytest.mark.parametrize("W", [17, 24, 31])
@pytest.mark.parametrize("window,dmin,D", [(3, 0, 6), (5, 2, 5)])
def test_sad_stream_equals_frame_api_random(W, window, dmin, D):
    rng = np.random.default_rng(W + window)
    L, R = random_pair(rng, 11, W)
    ref = compute_disparity(L, R, "sad", dmin, dmin + D, window=window)
    blk = SADBlock(W, 11, SADBlockConfig(min_disparity=dmin, max_disparity=dmin + D, window=window))
    assert np.array_equal(as_float(blk.run(L, R)), ref, equal_nan=True)
    assert np.array_equal(as_float(blk.run_pixels(L, R)), ref, equal_nan=True)


def test_sad_stream_equals_frame_api_motorcycle(motorcycle):
    L, R, _ = motorcycle
    H, W = L.shape
    blk = SADBlock(W, H, SADBlockConfig(max_disparity=64, window=3))
    out = blk.run(L, R)
    ref = compute_disparity(L, R, "sad", 0, 64, window=3)
    assert np.array_equal(as_float(out), ref, equal_nan=True)
    assert np.count_nonzero(out >= 0) > 0.9 * out.size
    # pixel by pixel (one clock each) on an odd-width crop
    l2, r2 = np.ascontiguousarray(L[200:212, 301:380]), np.ascontiguousarray(R[200:212, 301:380])
    b2 = SADBlock(79, 12, SADBlockConfig(max_disparity=16, window=3))
    assert np.array_equal(as_float(b2.run_pixels(l2, r2)), compute_disparity(l2, r2, "sad", 0, 16, window=3),
                          equal_nan=True)


@pytest.mark.parametrize("border", ["constant", "reflect101", "replicate"])
@pytest.mark.parametrize("domain", ["pixel", "cost"])
def test_sad_equals_numpy_reference_all_borders(border, domain):
    rng = np.random.default_rng(5)
    L, R = random_pair(rng, 9, 19)
    for edge in ("partial", "invalid"):
        cfg = SADBlockConfig(min_disparity=1, max_disparity=6, window=5, border=border, border_domain=domain, edge=edge)
        blk = SADBlock(19, 9, cfg)
        ref = sad_frame_reference(L, R, cfg)
        assert np.array_equal(blk.run(L, R), ref)
        assert np.array_equal(blk.run_pixels(L, R), ref)
        if edge == "invalid":
            assert (ref[:, :5] == -1).all() and (ref[:, 5:] >= 0).all()


@pytest.mark.parametrize("overflow", ["saturate", "wrap"])
def test_narrow_accumulator_is_modelled_and_counted(overflow):
    rng = np.random.default_rng(6)
    L, R = random_pair(rng, 9, 20)
    cfg = SADBlockConfig(max_disparity=4, window=3, acc_bits=9, allow_overflow=True, overflow=overflow)
    blk = SADBlock(20, 9, cfg)
    out = blk.run(L, R)
    assert np.array_equal(out, sad_frame_reference(L, R, cfg))
    ov = blk.overflows.overflows["pe_accumulator"]
    # independent count: window sums of the exact cost volume above 511
    exact = SADBlockConfig(max_disparity=4, window=3)
    n = 0
    Lv = np.pad(L.astype(int), ((1, 1), (0, 0)), mode="edge")  # rows replicated
    Rv = np.pad(R.astype(int), ((1, 1), (0, 0)), mode="edge")
    for d in range(4):
        for y in range(9):
            for x in range(d, 20):
                cols = np.clip(np.arange(x - 1, x + 2), 0, 19)  # cost-domain column border
                s = np.abs(Lv[y : y + 3, cols] - Rv[y : y + 3, np.clip(cols - d, 0, 19)]).sum()
                n += s > 511
    assert ov == n > 0
    assert exact.bits == 12


def test_census_stream_equals_frame_api_random_and_motorcycle(motorcycle):
    rng = np.random.default_rng(7)
    for W, cw, agg in ((19, (5, 3), 3), (24, (9, 7), 5), (27, (3, 3), 1)):
        L, R = random_pair(rng, 13, W)
        cfg = CensusBlockConfig(max_disparity=6, census_window=cw, agg_window=agg)
        blk = CensusBlock(W, 13, cfg)
        ref = compute_disparity(L, R, "census", 0, 6, census_window=cw, window=agg)
        assert np.array_equal(as_float(blk.run(L, R)), ref, equal_nan=True)
        assert np.array_equal(as_float(blk.run_pixels(L, R)), ref, equal_nan=True)
    L, R, _ = motorcycle
    H, W = L.shape
    blk = CensusBlock(W, H, CensusBlockConfig(max_disparity=64, agg_window=5))
    ref = compute_disparity(L, R, "census", 0, 64, census_window=(9, 7), window=5)
    assert np.array_equal(as_float(blk.run(L, R)), ref, equal_nan=True)
    assert blk.latency_rows == 3 + 2 and blk.latency_cols == 4 + 2


def _stream_peak(W, H, D=16):
    """Peak traced bytes of streaming H generated rows through SAD (rows made on the fly)."""
    blk = SADBlock(W, H, SADBlockConfig(max_disparity=D, window=3))

    def rows():
        rng = np.random.default_rng(0)
        for _ in range(H):
            r = rng.integers(0, 256, W, dtype=np.uint8)
            # np.roll(r, -2), by slicing: np.roll's own temporaries showed up in the traced peak
            yield (r, np.concatenate((r[2:], r[:2])))

    tracemalloc.start()
    checksum = 0
    for out in blk.stream(rows()):
        checksum += int(out.sum())
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak, checksum


def test_streaming_memory_grows_with_width_not_height():
    _stream_peak(64, 8)  # warm caches / numba dispatch
    p_short, _ = _stream_peak(64, 200)
    p_tall, c_tall = _stream_peak(64, 4000)
    p_wide, _ = _stream_peak(512, 200)
    assert c_tall > 0
    assert p_tall < 1.2 * p_short + 4096  # 20x the rows, same memory
    assert p_tall < 256 * 1024  # a 4000-row image within a fixed budget
    assert p_wide > 2 * p_short  # 8x the width costs more
    b = SADBlock(64, 4000, SADBlockConfig(max_disparity=16, window=3))
    assert b.buffer_bytes == 2 * 3 * (64 + 2)


def test_bad_configs_rejected_with_reason():
    with pytest.raises(ConfigError, match=r"acc_bits=11 is too small for a 3x3 SAD of 8-bit pixels.*needs 12 bits"):
        SADBlockConfig(window=3, acc_bits=11)
    with pytest.raises(ConfigError, match="larger than the image"):
        SADBlock(20, 4, SADBlockConfig(max_disparity=4, window=5))
    with pytest.raises(ConfigError, match="D >= width"):
        SADBlock(64, 10, SADBlockConfig(max_disparity=64, window=3))
    with pytest.raises(ConfigError, match="D >= width"):
        CensusBlock(30, 10, CensusBlockConfig(max_disparity=31, agg_window=1, census_window=(3, 3)))
    with pytest.raises(ConfigError, match="census_window"):
        CensusBlockConfig(census_window=(9, 9))
    with pytest.raises(ConfigError, match="too small"):
        CensusBlockConfig(agg_window=5, acc_bits=8)
    with pytest.raises(ConfigError, match="window"):
        SADBlockConfig(window=4)
    with pytest.raises(ConfigError, match="edge"):
        SADBlockConfig(edge="zero")

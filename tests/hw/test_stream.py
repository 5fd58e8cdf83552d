"""The streaming protocol: border logic, line buffers, window generators, latency, pipelines."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.hw.stream import (
    BORDER_MODES,
    BlockChain,
    LineBuffer,
    Parallel,
    WindowStage,
    border_index,
    check_geometry,
)

NP_PAD = {"replicate": "edge", "reflect101": "reflect", "reflect": "symmetric", "constant": "constant"}


class BoxSum(WindowStage):
    """Test stage: weighted window sum (weights differ per position, so any misplaced pixel shows)."""

    out_dtype = np.int64

    def __init__(self, w, h, win_h, win_w, border, cval=0):
        self._setup(w, h, win_h, win_w, border, cval, (np.uint8,))
        self.weights = np.arange(1, win_h * win_w + 1, dtype=np.int64).reshape(win_h, win_w)

    def compute(self, stacks, yo, x0, x1):
        P = stacks[0].astype(np.int64)
        return np.array([(P[:, x : x + self.win_w] * self.weights).sum() for x in range(x0, x1)])


def box_reference(img, win_h, win_w, border, cval=0):
    ry, rx = win_h // 2, win_w // 2
    kw = {"constant_values": cval} if border == "constant" else {}
    P = np.pad(img.astype(np.int64), ((ry, ry), (rx, rx)), mode=NP_PAD[border], **kw)
    weights = np.arange(1, win_h * win_w + 1).reshape(win_h, win_w)
    win = np.lib.stride_tricks.sliding_window_view(P, (win_h, win_w))
    return (win * weights).sum(axis=(-1, -2))


@pytest.mark.parametrize("mode", BORDER_MODES)
def test_border_index_matches_numpy_pad(mode):
    n = 7
    src = np.arange(n)
    kw = {"constant_values": -1} if mode == "constant" else {}
    padded = np.pad(src, 5, mode=NP_PAD[mode], **kw)
    ours = np.array([border_index(i, n, mode) for i in range(-5, n + 5)])
    assert np.array_equal(ours, padded)


@pytest.mark.parametrize("border", BORDER_MODES)
@pytest.mark.parametrize("shape", [(9, 13), (8, 17), (11, 10)])
def test_window_stage_rows_and_pixels_equal_frame(border, shape):
    rng = np.random.default_rng(1)
    H, W = shape
    img = rng.integers(0, 256, (H, W), dtype=np.uint8)
    ref = box_reference(img, 5, 3, border, cval=7)
    blk = BoxSum(W, H, 5, 3, border, cval=7)
    assert np.array_equal(blk.run(img), ref)
    assert np.array_equal(blk.run_pixels(img), ref)


def test_row_latency_and_flush():
    H, W = 8, 6
    blk = BoxSum(W, H, 5, 3, "replicate")
    counts = [len(blk.feed_row(np.zeros(W, np.uint8))) for _ in range(H)]
    # ry = 2 rows of latency, the last row flushes the remaining 2 output rows
    assert counts == [0, 0, 1, 1, 1, 1, 1, 3]
    assert blk.latency_rows == 2 and blk.latency_cols == 1
    assert blk.latency_clocks == 2 * W + 1
    with pytest.raises(InputError, match="frame already complete"):
        blk.feed_row(np.zeros(W, np.uint8))


def test_pixel_latency_in_clocks():
    H, W = 6, 7
    blk = BoxSum(W, H, 3, 3, "replicate")
    first = None
    clock = 0
    for _y in range(H):
        for _x in range(W):
            clock += 1
            if blk.feed_pixel(1) and first is None:
                first = clock
    # output (0, 0) needs input (rx, ry) = (1, 1): clock W + 2
    assert first == W + 2


def test_block_holds_only_line_buffers():
    small = BoxSum(40, 30, 5, 3, "constant")
    tall = BoxSum(40, 3000, 5, 3, "constant")
    wide = BoxSum(80, 30, 5, 3, "constant")
    assert small.buffer_bytes == tall.buffer_bytes == 5 * (40 + 2)
    assert wide.buffer_bytes == 5 * (80 + 2)


def test_pipeline_and_parallel_latency_add():
    H, W = 10, 12
    rng = np.random.default_rng(2)
    img = rng.integers(0, 50, (H, W), dtype=np.uint8)
    a = BoxSum(W, H, 3, 3, "replicate")
    b = BoxSum(W, H, 5, 5, "replicate")
    b._setup(W, H, 5, 5, "replicate", 0, (np.int64,))
    pipe = BlockChain([a, b])
    assert pipe.latency_rows == 3 and pipe.latency_cols == 3
    ref = box_reference(box_reference(img, 3, 3, "replicate"), 5, 5, "replicate")
    assert np.array_equal(pipe.run(img), ref)
    assert np.array_equal(pipe.run_pixels(img), ref)
    par = Parallel([BoxSum(W, H, 3, 3, "replicate"), BoxSum(W, H, 3, 3, "replicate")])
    out = par.run(img, img[::-1].copy())
    assert np.array_equal(out[0], box_reference(img, 3, 3, "replicate"))
    assert np.array_equal(out[1], box_reference(img[::-1], 3, 3, "replicate"))


def test_line_buffer_gather_order():
    lb = LineBuffer(4, 3)
    for r in range(5):
        lb.slot(r)[:] = r
    assert lb.gather([2, 3, 4, -1], fill=9)[:, 0].tolist() == [2, 3, 4, 9]


def test_bad_geometry_rejected():
    with pytest.raises(ConfigError, match="larger than the image"):
        check_geometry(8, 8, 9, 3)
    with pytest.raises(ConfigError, match="larger than the image"):
        BoxSum(4, 20, 3, 5, "constant")
    with pytest.raises(ConfigError, match="odd"):
        check_geometry(8, 8, 4, 3)
    with pytest.raises(ConfigError, match="border"):
        BoxSum(8, 8, 3, 3, "wrap")
    with pytest.raises(ConfigError, match="width must be an integer >= 1; got 0"):
        check_geometry(0, 8, 3, 3)


def test_bad_feeds_rejected():
    blk = BoxSum(6, 6, 3, 3, "constant")
    with pytest.raises(InputError, match="row of 6"):
        blk.feed_row(np.zeros(5, np.uint8))
    with pytest.raises(InputError, match="expected a row of uint8 values; got float64"):
        blk.feed_row(np.zeros(6))
    with pytest.raises(InputError, match="configured for 6x6"):
        blk.run(np.zeros((5, 6), np.uint8))
    blk.reset()
    blk.feed_pixel(3)
    with pytest.raises(InputError, match="middle of a pixel-fed row"):
        blk.feed_row(np.zeros(6, np.uint8))

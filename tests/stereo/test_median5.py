"""The fast 5x5 NaN-aware median equals the per-pixel sort of ``median_kernel`` and a plain
reference, its unrolled network is the generated one, and that network selects the middle value."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

from stereoslam.stereo._median5_kernels import (
    _select12,
    batcher_median25_network,
    median5,
    median5_reference,
    median25_network,
)
from stereoslam.stereo._post_kernels import median_kernel


def test_unrolled_network_is_the_generated_one():
    """_select12 unrolls median25_network's comparators in order, each output that nothing
    later reads left out (a comparator written ``vi = min(vi, vj)`` or ``vj = max(vi, vj)``)."""
    src = inspect.getsource(_select12.py_func)
    pat = r"v(\d+), v(\d+) = min\(v\1, v\2\), max|v(\d+) = min\(v\3, v(\d+)\)|v(\d+) = max\(v(\d+), v\5\)"
    pairs, outs = [], 0
    for m in re.finditer(pat, src):
        if m.group(1):
            pairs.append((int(m.group(1)), int(m.group(2))))
            outs += 2
        elif m.group(3):
            pairs.append((int(m.group(3)), int(m.group(4))))
            outs += 1
        else:
            pairs.append((int(m.group(6)), int(m.group(5))))
            outs += 1
    assert pairs == [tuple(p) for p in median25_network().tolist()]
    assert len(pairs) == 99 and outs == 174
    # the outputs left out are those no later comparator (nor the result) reads
    used, want = {12}, 0
    for i, j in reversed(pairs):
        want += (i in used) + (j in used)
        used |= {i, j}
    assert want == outs


@pytest.mark.parametrize("net", [median25_network(), batcher_median25_network()])
def test_network_selects_the_middle_value(net):
    rng = np.random.default_rng(0)
    for top in (2, 3, 50):  # 0-1 inputs (the 0-1 principle), few levels (ties), many levels
        v = rng.integers(0, top, (25, 20000)).astype(np.int64)
        want = np.sort(v, axis=0)[12]
        for i, j in net:
            v[i], v[j] = np.minimum(v[i], v[j]), np.maximum(v[i], v[j])
        np.testing.assert_array_equal(v[12], want)


def test_network_selects_the_middle_value_of_every_0_1_input():
    """The 0-1 principle, exhaustively: on all 2**25 inputs of 0s and 1s (bit-sliced, 64 inputs
    per word) output 12 is 1 exactly where at least 13 inputs are 1."""
    idx = np.arange(1 << 25, dtype=np.uint32)
    v = [np.packbits(((idx >> w) & 1).astype(np.uint8)).view(np.uint64) for w in range(25)]
    count = [np.zeros_like(v[0]) for _ in range(5)]  # a bit-sliced 5-bit counter of the ones
    for w in v:
        carry = w
        for b in range(5):
            count[b], carry = count[b] ^ carry, count[b] & carry
    want = count[4] | (count[3] & count[2] & (count[1] | count[0]))  # >= 13 = 0b01101
    for i, j in median25_network():
        v[i], v[j] = v[i] & v[j], v[i] | v[j]
    np.testing.assert_array_equal(v[12], want)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (6, 1), (3, 3), (9, 11), (30, 41)])
@pytest.mark.parametrize("frac", [0.0, 0.3, 0.9])
def test_median5_equals_sort_kernel_and_reference(shape, frac):
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    d = (rng.integers(0, 8, shape) + rng.choice([0.0, 0.5], shape)).astype(np.float32)
    d[rng.random(shape) < frac] = np.nan
    if d.size > 4:
        d.flat[1], d.flat[3] = np.inf, -np.inf  # non-finite values count as invalid
    got = median5(d)
    want = np.empty_like(d)
    median_kernel(d, 2, want)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(got, median5_reference(d))
    assert np.array_equal(np.isnan(got), ~np.isfinite(d))


@pytest.mark.parametrize("shape", [(1, 1), (2, 9), (17, 23), (40, 64)])
def test_public_median_filter_of_size_5_is_the_sort_kernel(shape):
    """``median_filter_disparity(d, 5)`` (which runs the network) gives the per-pixel sort's
    results, holes, infinities and borders included."""
    from stereoslam.stereo.postprocess import median_filter_disparity

    rng = np.random.default_rng(shape[0] * 7 + shape[1])
    d = (rng.random(shape) * 40).astype(np.float32)
    d[rng.random(shape) < 0.35] = np.nan
    d.flat[0] = np.inf
    want = np.empty_like(d)
    median_kernel(d, 2, want)
    got = median_filter_disparity(d.astype(np.float64), 5)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(got, median5_reference(d))

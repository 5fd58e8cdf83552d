"""The fast 5x5 NaN-aware median equals the per-pixel sort of ``median_kernel`` and a plain
reference, its unrolled network is the generated one, and that network selects the middle value."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

from stereoslam.stereo._median5_kernels import _select12, median5, median5_reference, median25_network
from stereoslam.stereo._post_kernels import median_kernel


def test_unrolled_network_is_the_generated_one():
    src = inspect.getsource(_select12.py_func)
    pairs = [(int(a), int(b)) for a, b in re.findall(r"v(\d+), v(\d+) = min\(", src)]
    assert pairs == [tuple(p) for p in median25_network().tolist()]
    assert len(pairs) == 113


def test_network_selects_the_middle_value():
    rng = np.random.default_rng(0)
    net = median25_network()
    for top in (2, 3, 50):  # 0-1 inputs (the 0-1 principle), few levels (ties), many levels
        v = rng.integers(0, top, (25, 20000)).astype(np.int64)
        want = np.sort(v, axis=0)[12]
        for i, j in net:
            v[i], v[j] = np.minimum(v[i], v[j]), np.maximum(v[i], v[j])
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

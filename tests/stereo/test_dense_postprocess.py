"""Post-processing steps against plain references."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from stereoslam.errors import InputError
from stereoslam.stereo import (
    fill_holes_background,
    left_right_check,
    median_filter_disparity,
    remove_speckles,
    subpixel_offset,
)


def test_fill_holes_background_takes_smaller_neighbour():
    d = np.array([[np.nan, 3, np.nan, np.nan, 9, np.nan, 5, np.nan]], np.float32)
    np.testing.assert_array_equal(fill_holes_background(d), [[3, 3, 3, 3, 9, 5, 5, 5]])
    empty = np.full((2, 3), np.nan, np.float32)
    assert np.isnan(fill_holes_background(empty)).all()


def speckle_reference(d, max_size, max_diff):
    H, W = d.shape
    out = d.copy()
    seen = np.zeros((H, W), bool)
    for y in range(H):
        for x in range(W):
            if seen[y, x] or not np.isfinite(d[y, x]):
                continue
            comp, stack = [], [(y, x)]
            seen[y, x] = True
            while stack:
                p = stack.pop()
                comp.append(p)
                for q in ((p[0] - 1, p[1]), (p[0] + 1, p[1]), (p[0], p[1] - 1), (p[0], p[1] + 1)):
                    if 0 <= q[0] < H and 0 <= q[1] < W and not seen[q] and np.isfinite(d[q]) \
                            and abs(d[q] - d[p]) <= max_diff:
                        seen[q] = True
                        stack.append(q)
            if len(comp) <= max_size:
                for p in comp:
                    out[p] = np.nan
    return out


def test_remove_speckles_equals_reference():
    rng = np.random.default_rng(3)
    d = rng.integers(0, 6, (20, 25)).astype(np.float32)
    d[rng.random(d.shape) < 0.1] = np.nan
    np.testing.assert_array_equal(remove_speckles(d, 4, 1.0), speckle_reference(d, 4, 1.0))
    blob = np.full((10, 10), 2.0, np.float32)
    blob[4:6, 4:6] = 20.0
    out = remove_speckles(blob, 4, 2.0)
    assert np.isnan(out[4:6, 4:6]).all() and np.isfinite(out).sum() == 96


def test_median_equals_scipy_where_dense_and_ignores_nan():
    rng = np.random.default_rng(4)
    d = rng.integers(0, 50, (12, 13)).astype(np.float32)
    got = median_filter_disparity(d, 3)
    want = ndimage.median_filter(d, size=3, mode="nearest")
    np.testing.assert_array_equal(got[1:-1, 1:-1], want[1:-1, 1:-1])
    d[5, 5] = np.nan
    d[5, 6] = 1000.0
    out = median_filter_disparity(d, 3)
    assert np.isnan(out[5, 5]) and out[5, 6] < 60


def median_reference(d, size):
    H, W = d.shape
    r = size // 2
    out = np.full_like(d, np.nan)
    for y in range(H):
        for x in range(W):
            if np.isfinite(d[y, x]):
                w = d[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1]
                v = np.sort(w[np.isfinite(w)])
                out[y, x] = v[(len(v) - 1) // 2]
    return out


@pytest.mark.parametrize("size", [3, 5])
def test_median_equals_reference_with_holes(size):
    rng = np.random.default_rng(12)
    d = rng.integers(0, 30, (15, 17)).astype(np.float32) + 0.25
    d[rng.random(d.shape) < 0.15] = np.nan
    np.testing.assert_array_equal(median_filter_disparity(d, size), median_reference(d, size))


def test_left_right_check_marks_inconsistent():
    dl = np.array([[np.nan, 1, 1, 1, 3, 3]], np.float32)
    dr = np.array([[1, 1, 3, 3, 3, np.nan]], np.float32)
    # x=1 -> xr=0 (1 ok); x=2 -> xr=1 (1 ok); x=3 -> xr=2 (3 vs 1 bad); x=4 -> xr=1 (1 vs 3 bad);
    # x=5 -> xr=2 (3 ok)
    out = left_right_check(dl, dr, 0.5)
    np.testing.assert_array_equal(np.isnan(out), [[True, False, False, True, True, False]])


def test_subpixel_offsets():
    # parabola through (-1, 4), (0, 1), (1, 2): vertex at (4 - 2) / (2 * (4 - 2 + 2)) = 0.25
    assert subpixel_offset(4, 1, 2, "parabola") == pytest.approx(0.25)
    # equiangular: (4 - 2) / (2 * (4 - 1)) = 1/3
    assert subpixel_offset(4, 1, 2, "equiangular") == pytest.approx(1 / 3)
    assert subpixel_offset(3, 3, 3, "parabola") == 0
    # a sampled V with its vertex at +0.3 is recovered exactly by the equiangular fit
    c = [abs(t - 0.3) for t in (-1, 0, 1)]
    assert subpixel_offset(*c, "equiangular") == pytest.approx(0.3)


@pytest.mark.parametrize(
    "fn, args",
    [
        (fill_holes_background, (np.zeros((3, 3), np.int32),)),
        (fill_holes_background, (np.zeros((0, 3), np.float32),)),
        (median_filter_disparity, (np.zeros((3, 3), np.float32), 4)),
        (remove_speckles, (np.zeros((3, 3), np.float32), -1)),
        (left_right_check, (np.zeros((3, 3), np.float32), np.zeros((3, 4), np.float32))),
        (subpixel_offset, (1, 0, 1, "cubic")),
    ],
)
def test_postprocess_bad_input(fn, args):
    with pytest.raises(InputError):
        fn(*args)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (6, 1), (2, 3), (23, 31)])
@pytest.mark.parametrize("hole_fraction", [0.0, 0.2, 0.6, 0.95])
def test_median3_network_equals_general_kernel_and_reference(shape, hole_fraction):
    """The branch-free 3x3 network (invalid values turned into alternating -inf / +inf)
    equals the per-pixel sort of median_kernel and the numpy reference: holes, borders, +-inf
    input (invalid like NaN), ties."""
    from stereoslam.stereo._post_kernels import median3_kernel, median_kernel

    rng = np.random.default_rng(int(hole_fraction * 100) + shape[0] * 7 + shape[1])
    d = rng.integers(0, 6, shape).astype(np.float32) * 1.5
    holes = rng.random(shape) < hole_fraction
    d[holes] = rng.choice(np.array([np.nan, np.inf, -np.inf], np.float32), holes.sum())
    got = np.empty_like(d)
    median3_kernel(d, got)
    general = np.empty_like(d)
    median_kernel(d, 1, general)
    np.testing.assert_array_equal(got, general)
    np.testing.assert_array_equal(got, median_reference(d, 3))
    np.testing.assert_array_equal(median_filter_disparity(d, 3), got)


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (20, 25), (41, 17)])
def test_remove_speckles_equals_reference_on_ramps_borders_and_inf(shape):
    """Components that wind along the borders, steps, holes and +-inf (invalid, kept as they
    are) give the reference flood fill's result for several sizes and tolerances."""
    rng = np.random.default_rng(shape[0] * 3 + shape[1])
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    d = (np.sin(xx / 3.0) * 4 + yy * 0.3 + rng.integers(0, 3, shape) * 2.5).astype(np.float32)
    holes = rng.random(shape) < 0.15
    d[holes] = rng.choice(np.array([np.nan, np.inf, -np.inf], np.float32), holes.sum())
    removed = 0
    for max_size, max_diff in ((4, 1.0), (30, 2.0), (0, 1.0), (10**6, 5.0)):
        got = remove_speckles(d, max_size, max_diff)
        np.testing.assert_array_equal(got, speckle_reference(d, max_size, max_diff))
        removed += int(np.isnan(got).sum() - np.isnan(d).sum())
    assert removed > 0 or shape == (1, 1)

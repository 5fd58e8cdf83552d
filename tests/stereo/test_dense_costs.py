"""Integer cost volumes and the block-matching kernel against plain references (exact)."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.features.census import census_transform
from stereoslam.stereo import census_cost_volume, sad_cost_volume, wta_from_cost
from stereoslam.stereo.block import bt_pixel_cost, census_pixel_cost
from stereoslam.stereo.dense import compute_disparity
from stereoslam.stereo.postprocess import right_disparity_from_cost


def _clamp(v, n):
    return min(max(v, 0), n - 1)


def box_cost_reference(L, R, dmin, D, r, pix):
    H, W = L.shape
    out = np.zeros((H, W, D), np.int64)
    for y in range(H):
        for x in range(W):
            for k in range(D):
                s = 0
                for dy in range(-r, r + 1):
                    for dx in range(-r, r + 1):
                        v, u = _clamp(y + dy, H), _clamp(x + dx, W)
                        s += pix(L[v, u], R[v, _clamp(u - dmin - k, W)])
                out[y, x, k] = s
    return out


def sad_pix(a, b):
    return abs(int(a) - int(b))


def ham_pix(a, b):
    return bin(int(a) ^ int(b)).count("1")


@pytest.fixture(scope="module")
def small_pair():
    rng = np.random.default_rng(11)
    return rng.integers(0, 256, (9, 15), dtype=np.uint8), rng.integers(0, 256, (9, 15), dtype=np.uint8)


@pytest.mark.parametrize("dmin, dmax, window", [(0, 6, 3), (2, 9, 5), (-3, 4, 1)])
def test_sad_cost_volume_exact(small_pair, dmin, dmax, window):
    L, R = small_pair
    got = sad_cost_volume(L, R, dmin, dmax, window)
    assert got.dtype == np.uint16
    np.testing.assert_array_equal(got, box_cost_reference(L, R, dmin, dmax - dmin, window // 2, sad_pix))


def test_sad_volume_dtype_widens_for_large_windows(small_pair):
    L, R = small_pair
    vol = sad_cost_volume(L, R, 0, 4, 17)
    assert vol.dtype == np.uint32
    np.testing.assert_array_equal(vol, box_cost_reference(L, R, 0, 4, 8, sad_pix))


def test_census_cost_volume_exact(small_pair):
    L, R = small_pair
    got = census_cost_volume(L, R, 1, 7, census_window=(5, 3), window=3)
    CL, CR = census_transform(L, (5, 3)), census_transform(R, (5, 3))
    np.testing.assert_array_equal(got, box_cost_reference(CL, CR, 1, 6, 1, ham_pix))


def test_census_pixel_cost_marks_impossible(small_pair):
    L, R = small_pair
    got = census_pixel_cost(L, R, 0, 5, census_window=(3, 3))
    CL, CR = census_transform(L, (3, 3)), census_transform(R, (3, 3))
    H, W = L.shape
    for y in range(H):
        for x in range(W):
            for k in range(5):
                want = 8 if x - k < 0 else ham_pix(CL[y, x], CR[y, x - k])
                assert got[y, x, k] == want


def bt_reference(L, R, dmin, D):
    H, W = L.shape
    out = np.zeros((H, W, D), np.int64)

    def extremes(row, x):
        v = 2 * int(row[x])
        a = int(row[max(x - 1, 0)]) + int(row[x])
        b = int(row[min(x + 1, W - 1)]) + int(row[x])
        return min(v, a, b), max(v, a, b)

    for y in range(H):
        for x in range(W):
            for k in range(D):
                xr = x - dmin - k
                if not 0 <= xr < W:
                    out[y, x, k] = 255
                    continue
                il, ir = 2 * int(L[y, x]), 2 * int(R[y, xr])
                rmn, rmx = extremes(R[y], xr)
                lmn, lmx = extremes(L[y], x)
                out[y, x, k] = min(max(0, il - rmx, rmn - il), max(0, ir - lmx, lmn - ir)) // 2
    return out


def test_bt_pixel_cost_exact(small_pair):
    L, R = small_pair
    np.testing.assert_array_equal(bt_pixel_cost(L, R, 1, 6), bt_reference(L, R, 1, 5))


def test_bt_is_sampling_insensitive():
    # a ramp sampled half a pixel apart costs 0 under BT, not under absolute difference
    x = np.arange(20, dtype=np.float64)
    L = np.rint(np.tile(10 * x, (2, 1))).astype(np.uint8)
    R = np.rint(np.tile(10 * (x + 0.5), (2, 1))).astype(np.uint8)
    c = bt_pixel_cost(L, R, 0, 2)
    assert np.all(c[:, 2:-2, 0] <= 1)
    assert np.all(np.abs(L[:, 2:-2].astype(int) - R[:, 2:-2]) == 5)


@pytest.mark.parametrize("method, kw", [("sad", {"window": 3}), ("census", {"window": 3, "census_window": (3, 3)})])
@pytest.mark.parametrize("uratio, subpixel", [(0, "none"), (15, "parabola"), (5, "equiangular")])
def test_block_matching_equals_wta_of_volume(small_pair, method, kw, uratio, subpixel):
    L, R = small_pair
    if method == "sad":
        vol = box_cost_reference(L, R, 1, 6, 1, sad_pix)
    else:
        vol = box_cost_reference(census_transform(L, (3, 3)), census_transform(R, (3, 3)), 1, 6, 1, ham_pix)
    got = compute_disparity(L, R, method, 1, 7, uniqueness_ratio=uratio, subpixel=subpixel, **kw)
    want = wta_from_cost(vol, 1, uratio, subpixel)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6, equal_nan=True)


def test_lr_check_from_cost_equals_reference(small_pair):
    L, R = small_pair
    vol = box_cost_reference(L, R, 0, 6, 1, sad_pix)
    got = compute_disparity(L, R, "sad", 0, 6, window=3, lr_check="cost", lr_max_diff=0)
    dl = wta_from_cost(vol, 0)
    dr = right_disparity_from_cost(vol, 0)
    H, W = L.shape
    want = dl.copy()
    for y in range(H):
        for x in range(W):
            if np.isfinite(dl[y, x]) and dr[y, x - int(dl[y, x])] != dl[y, x]:
                want[y, x] = np.nan
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    assert np.isnan(want).any() and np.isfinite(want).any()
    np.testing.assert_array_equal(got[np.isfinite(got)], want[np.isfinite(want)])
    # the public helper does the same from the volume
    from stereoslam.stereo import left_right_check_from_cost

    np.testing.assert_array_equal(left_right_check_from_cost(vol, 0, 0), got)
    sub = compute_disparity(L, R, "sad", 0, 6, window=3, lr_check="cost", lr_max_diff=1,
                            uniqueness_ratio=10, subpixel="parabola")
    np.testing.assert_allclose(left_right_check_from_cost(vol, 0, 1, 10, "parabola"), sub, atol=1e-6,
                               equal_nan=True)

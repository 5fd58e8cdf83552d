"""The lane-parallel int16 Birchfield-Tomasi DP kernel equals the int64 row kernel bit for bit.

The row kernel (:func:`bt_image_ref`, costs from the shared :func:`bt_cost_row`) is itself
pinned to the plain-Python DP in ``test_dense_dp.py::test_bt_dp_equals_reference``; the fast
kernel computes the BT cost inline, so these end-to-end equalities also pin that cost.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from stereoslam.stereo._btdp_kernels import LANES, bt_image_fast, bt_image_ref, fast_path_ok
from stereoslam.stereo.btdp import _bt_scanline_dp, _crop
from stereoslam.stereo.configs import BTConfig

# ---------------------------------------------------------------- propagation reference
# The former line-at-a-time kernel: each line's reliable runs (vertical runs of equal
# disparity >= ``reliable``), then every other pixel takes the nearest run's value reachable
# without crossing an intensity step >= ``edge`` (ties: the smaller disparity).


@nb.njit(cache=True)
def _propagate_line(d, img, reliable, edge, only_nan, out):
    """Propagate reliable runs of ``d`` (1-D) into the other pixels, nearest run first,
    stopping where ``|img[i+1] - img[i]| >= edge``; ties take the smaller disparity."""
    n = d.shape[0]
    rel = np.zeros(n, np.bool_)
    i = 0
    while i < n:
        if not np.isfinite(d[i]):
            i += 1
            continue
        j = i + 1
        while j < n and d[j] == d[i]:
            j += 1
        if j - i >= reliable:
            for t in range(i, j):
                rel[t] = True
        i = j
    vdown = np.full(n, np.nan, np.float32)
    ddown = np.full(n, n + 1, np.int64)
    cur = np.float32(np.nan)
    dist = n + 1
    for i in range(n):
        if rel[i]:
            cur = d[i]
            dist = 0
        else:
            if i > 0 and abs(np.int32(img[i]) - np.int32(img[i - 1])) >= edge:
                cur = np.float32(np.nan)
                dist = n + 1
            dist += 1
        vdown[i] = cur
        ddown[i] = dist
    cur = np.float32(np.nan)
    dist = n + 1
    for i in range(n - 1, -1, -1):
        if rel[i]:
            cur = d[i]
            dist = 0
        else:
            if i < n - 1 and abs(np.int32(img[i]) - np.int32(img[i + 1])) >= edge:
                cur = np.float32(np.nan)
                dist = n + 1
            dist += 1
        out[i] = d[i]
        if rel[i] or (only_nan and np.isfinite(d[i])):
            continue
        a = vdown[i]
        b = cur
        if np.isfinite(a) and np.isfinite(b):
            if ddown[i] < dist:
                out[i] = a
            elif dist < ddown[i]:
                out[i] = b
            else:
                out[i] = min(a, b)
        elif np.isfinite(a):
            out[i] = a
        elif np.isfinite(b):
            out[i] = b


@nb.njit(cache=True, parallel=True)
def bt_propagate_ref(disp, img, reliable, edge, out):
    """Reference BT postprocessing (one line at a time): along columns (every non-reliable
    pixel), then along rows (pixels still invalid)."""
    H, W = disp.shape
    tmp = np.empty((H, W), np.float32)
    for x in nb.prange(W):
        col = np.empty(H, np.float32)
        im = np.empty(H, np.uint8)
        res = np.empty(H, np.float32)
        for y in range(H):
            col[y] = disp[y, x]
            im[y] = img[y, x]
        _propagate_line(col, im, reliable, edge, False, res)
        for y in range(H):
            tmp[y, x] = res[y]
    for y in nb.prange(H):
        _propagate_line(tmp[y], img[y], reliable, edge, True, out[y])


def _ref_scanline(L, R, dmin, dmax, cfg):
    """:func:`_bt_scanline_dp` with the reference row kernel."""
    H, W = L.shape
    Lc, Rc, x0 = _crop(L, R, dmin)
    Lc, Rc = np.ascontiguousarray(Lc), np.ascontiguousarray(Rc)
    sub = np.empty(Lc.shape, np.float32)
    bt_image_ref(Lc, Rc, dmax - dmin, np.int64(cfg.occlusion_penalty), np.int64(cfg.match_reward),
                 np.int32(cfg.edge_threshold), sub)
    out = np.full((H, W), np.nan, np.float32)
    out[:, x0 : x0 + Lc.shape[1]] = sub + np.float32(dmin)
    return out


def _fast(L, R, D, kocc, kr, edge, nl):
    out = np.full(L.shape, -7.0, np.float32)
    bt_image_fast(L, R, D, np.int64(kocc), np.int64(kr), np.int32(edge), np.int64(nl), out)
    return out


def _ref(L, R, D, kocc, kr, edge):
    out = np.full(L.shape, -7.0, np.float32)
    bt_image_ref(L, R, D, np.int64(kocc), np.int64(kr), np.int32(edge), out)
    return out


def _shifted_pair(rng, H, W, shift, levels=256):
    """A random right image and a left image ``shift`` px to the right with a nearer patch."""
    base = rng.integers(0, levels, (H, W + 2 * shift + 8)).astype(np.uint8)
    R = np.ascontiguousarray(base[:, :W])
    L = np.ascontiguousarray(np.roll(base, shift, axis=1)[:, :W])
    a, b = W // 3, W // 2
    L[:, a:b] = np.roll(base, 2 * shift, axis=1)[:, a:b]
    return L, R


@pytest.mark.parametrize("D", [1, 2, 7, 16, 49, 64, 160])
def test_fast_kernel_equals_reference_random(D):
    rng = np.random.default_rng(100 + D)
    for H, W in ((5, 31), (17, 40), (70, 23)):
        L = rng.integers(0, 256, (H, W), dtype=np.uint8)
        R = rng.integers(0, 256, (H, W), dtype=np.uint8)
        want = _ref(L, R, D, 25, 5, 5)
        assert np.isfinite(want).any()
        for nl in (16, LANES):  # several blocks with a short last one; one partial block
            np.testing.assert_array_equal(_fast(L, R, D, 25, 5, 5, nl), want)


@pytest.mark.parametrize(("dmin", "dmax"), [(3, 10), (-4, 12), (5, 54), (-20, 44), (0, 160)])
def test_scanline_dp_matches_reference_path(dmin, dmax):
    rng = np.random.default_rng(dmin + 1000)
    L, R = _shifted_pair(rng, 21, 97, 5, levels=64)
    cfg = BTConfig(propagate=False)
    want = _ref_scanline(L, R, dmin, dmax, cfg)
    got = _bt_scanline_dp(L, R, dmin, dmax, cfg)
    np.testing.assert_array_equal(got, want)
    assert np.isfinite(got).mean() > 0.3


@pytest.mark.parametrize(("kocc", "kr", "edge"), [(0, 0, 0), (3, 20, 0), (100, 1, 255), (25, 5, 5), (8000, 0, 3)])
def test_fast_kernel_penalty_variants(kocc, kr, edge):
    rng = np.random.default_rng(kocc + 7 * kr + edge)
    L, R = _shifted_pair(rng, 19, 45, 4, levels=16)
    for D in (7, 16):
        np.testing.assert_array_equal(_fast(L, R, D, kocc, kr, edge, 16), _ref(L, R, D, kocc, kr, edge))


def test_fast_kernel_random_penalties_and_levels():
    """The backtrack recovers every predecessor from phi alone: many gaps and exact ties
    (few grey levels, small or zero penalties, edges everywhere or nowhere), all equal to the
    reference's back pointers' path."""
    rng = np.random.default_rng(2026)
    for trial in range(24):
        H, W = int(rng.integers(1, 20)), int(rng.integers(1, 60))
        D = int(rng.integers(1, 24))
        levels = int(rng.choice([2, 3, 8, 256]))
        L = (rng.integers(0, levels, (H, W)) * (255 // max(levels - 1, 1))).astype(np.uint8)
        R = np.ascontiguousarray(np.roll(L, int(rng.integers(0, 6)), axis=1))
        R[rng.random((H, W)) < 0.2] = rng.integers(0, 256)
        kocc, kr, edge = int(rng.integers(0, 40)), int(rng.integers(0, 12)), int(rng.choice([0, 1, 5, 300]))
        want = _ref(L, R, D, kocc, kr, edge)
        np.testing.assert_array_equal(_fast(L, R, D, kocc, kr, edge, 16), want, err_msg=f"trial {trial}")


def test_fast_kernel_at_int16_bounds():
    # kr * N = 32000 and kocc = 8000: the extremes fast_path_ok admits
    rng = np.random.default_rng(5)
    L, R = _shifted_pair(rng, 3, 320, 6)
    assert fast_path_ok(320, 8000, 100) and fast_path_ok(320, 25, 100)
    for kocc in (25, 8000):
        want = _ref(L, R, 16, kocc, 100, 5)
        np.testing.assert_array_equal(_fast(L, R, 16, kocc, 100, 5, 16), want)


def test_fast_path_ok_limits():
    assert fast_path_ok(741, 25, 5)
    assert not fast_path_ok(741, 8001, 5)
    assert not fast_path_ok(3201, 25, 10)
    assert fast_path_ok(3200, 25, 10)


def test_reference_path_used_beyond_int16_bounds():
    # kr * N > 32000: _bt_scanline_dp falls back to the int64 kernel and stays exact
    rng = np.random.default_rng(6)
    L, R = _shifted_pair(rng, 4, 90, 3)
    cfg = BTConfig(propagate=False, occlusion_penalty=9000, match_reward=400)
    assert not fast_path_ok(90, 9000, 400)
    np.testing.assert_array_equal(_bt_scanline_dp(L, R, 0, 12, cfg), _ref_scanline(L, R, 0, 12, cfg))


@pytest.mark.parametrize("value", [0, 128, 255])
def test_fast_kernel_ties_on_constant_images(value):
    L = np.full((18, 33), value, np.uint8)
    for D in (1, 7, 49):
        want = _ref(L, L, D, 25, 5, 5)
        assert np.isfinite(want).any()
        np.testing.assert_array_equal(_fast(L, L, D, 25, 5, 5, 16), want)
    # two-level images: many exact ties between paths
    rng = np.random.default_rng(value)
    L = (rng.integers(0, 2, (18, 33)) * 40).astype(np.uint8)
    R = np.ascontiguousarray(np.roll(L, 2, axis=1))
    np.testing.assert_array_equal(_fast(L, R, 16, 25, 5, 5, 16), _ref(L, R, 16, 25, 5, 5))


def test_fast_kernel_motorcycle_crop(motorcycle):
    left, right, gt = motorcycle
    L = np.ascontiguousarray(left[200:267, 150:451])
    R = np.ascontiguousarray(right[200:267, 150:451])
    cfg = BTConfig(propagate=False)
    want = _ref_scanline(L, R, 10, 170, cfg)
    got = _bt_scanline_dp(L, R, 10, 170, cfg)
    np.testing.assert_array_equal(got, want)
    # and it is a real disparity map: mostly within 4 px of Middlebury's
    g = gt[200:267, 150:451]
    ok = np.isfinite(got) & np.isfinite(g)
    assert ok.mean() > 0.5
    assert np.mean(np.abs(got[ok] - g[ok]) <= 4) > 0.5


def test_fast_kernel_zero_width_and_height():
    L = np.zeros((0, 10), np.uint8)
    assert _fast(L, L, 4, 25, 5, 5, 16).shape == (0, 10)
    L = np.zeros((5, 0), np.uint8)
    assert _fast(L, L, 4, 25, 5, 5, 16).shape == (5, 0)


# ---------------------------------------------------------------- propagation


@pytest.mark.parametrize(("H", "W"), [(1, 1), (1, 40), (37, 1), (45, 150), (131, 260)])
def test_vectorised_propagation_equals_line_reference(H, W):
    from stereoslam.stereo._btdp_kernels import bt_propagate

    rng = np.random.default_rng(H * 1000 + W)
    for _ in range(3):
        d = rng.integers(0, 3, (H, W)).astype(np.float32)
        d[rng.random((H, W)) < 0.25] = np.nan
        d[rng.random((H, W)) < 0.02] = np.inf  # non-finite but not NaN
        img = (rng.integers(0, 4, (H, W)) * 4).astype(np.uint8)
        for reliable, edge in ((1, 0), (2, 5), (3, 9), (15, 10), (4, 256)):
            want = np.empty_like(d)
            got = np.empty_like(d)
            bt_propagate_ref(d, img, reliable, edge, want)
            bt_propagate(d, img, reliable, edge, got)
            np.testing.assert_array_equal(got, want)


def test_vectorised_propagation_on_bt_output(motorcycle):
    from stereoslam.stereo._btdp_kernels import bt_propagate

    left, right, _ = motorcycle
    L = np.ascontiguousarray(left[100:230, 200:470])
    R = np.ascontiguousarray(right[100:230, 200:470])
    d = _bt_scanline_dp(L, R, 0, 64, BTConfig(propagate=False))
    want = np.empty_like(d)
    got = np.empty_like(d)
    bt_propagate_ref(d, L, 15, 10, want)
    bt_propagate(d, L, 15, 10, got)
    np.testing.assert_array_equal(got, want)
    assert np.isfinite(got).mean() > np.isfinite(d).mean()  # it did fill holes


def test_scanline_dp_several_blocks():
    # more rows than one block of LANES: full blocks and a short last one
    rng = np.random.default_rng(11)
    L, R = _shifted_pair(rng, LANES + 37, 41, 3, levels=32)
    cfg = BTConfig(propagate=False)
    np.testing.assert_array_equal(_bt_scanline_dp(L, R, 1, 17, cfg), _ref_scanline(L, R, 1, 17, cfg))


def test_lanes_for_caps_the_phi_volume_memory():
    from stereoslam.stereo._btdp_kernels import BACK_BUDGET, lanes_for

    assert lanes_for(704, 160) == LANES
    for N, D in ((4000, 256), (2000, 300), (100000, 64), (1, 1)):
        nl = lanes_for(N, D)
        assert nl % 16 == 0 and 16 <= nl <= LANES
        assert nl == 16 or nl * N * D * 2 <= BACK_BUDGET  # the int16 phi volume
    assert lanes_for(4000, 256) == 16


def test_fast_kernel_wide_disparity_range():
    rng = np.random.default_rng(12)
    L, R = _shifted_pair(rng, 9, 300, 40, levels=64)
    for D in (253, 254, 280):
        np.testing.assert_array_equal(_fast(L, R, D, 25, 5, 5, 16), _ref(L, R, D, 25, 5, 5))


@pytest.mark.parametrize("D", [61, 64, 100, 161])
def test_fast_kernel_long_right_skips(D):
    """Disparity drops across several suffix blocks (58 -> 3): the backtrack's right-skip search
    goes past the first block start on the stored block minima (few grey levels: ties in phi)."""
    from stereoslam.stereo._btdp_kernels import SUF_BLOCK

    rng = np.random.default_rng(D)
    for levels in (6, 256):
        H, W = 37, 203
        base = (rng.integers(0, levels, (H, W + 80)) * (255 // (levels - 1))).astype(np.uint8)
        R = np.ascontiguousarray(base[:, :W])
        L = np.ascontiguousarray(np.roll(base, 3, axis=1)[:, :W])
        L[:, 90:150] = np.roll(base, 58, axis=1)[:, 90:150]
        want = _ref(L, R, D, 25, 5, 5)
        drops = want[:, :-1] - want[:, 1:]
        assert np.nanmax(drops) > 2 * SUF_BLOCK  # the path crosses block starts
        for nl in (16, LANES):
            np.testing.assert_array_equal(_fast(L, R, D, 25, 5, 5, nl), want)

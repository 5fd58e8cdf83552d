"""The semi-dense (pixel-list) kernels of the direct VO against their whole-image forms and
plain-numpy / plain-Python references (issue 15: cost in proportion to the selected pixels)."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.geometry.lie import se3_exp
from stereoslam.imgproc.pyramid import build_pyramid, central_gradients, downsample_mean2, max_gradient_3x3
from stereoslam.slam.direct import _kernels as K


def _texture(h, w, seed):
    rng = np.random.default_rng(seed)
    small = rng.uniform(20, 235, (h // 4 + 2, w // 4 + 2))
    img = np.kron(small, np.ones((4, 4)))[:h, :w]
    img += rng.normal(0, 3, (h, w))
    return np.clip(img, 0, 255).astype(np.float32)


def _state(h, w, seed, valid_frac=0.4):
    rng = np.random.default_rng(seed)
    s = np.zeros((h, w, K.N_STATE), np.float32)
    v = rng.uniform(size=(h, w)) < valid_frac
    v[:3], v[-3:], v[:, :3], v[:, -3:] = False, False, False, False
    s[..., K.S_IDEPTH] = rng.uniform(0.2, 1.0, (h, w))
    s[..., K.S_VAR] = rng.uniform(1e-4, 1e-2, (h, w))
    s[..., K.S_IDEPTH_S] = s[..., K.S_IDEPTH]
    s[..., K.S_VAR_S] = s[..., K.S_VAR]
    s[..., K.S_VALIDITY] = rng.uniform(1, 20, (h, w))
    s[..., K.S_VALID] = v
    s[~v] = 0.0
    return s


def _all_pixels(h, w, border=0):
    ys, xs = np.mgrid[border:h - border, border:w - border]
    return ys.ravel().astype(np.int32), xs.ravel().astype(np.int32)


def test_frame_levels_equal_the_pyramid_functions():
    img = _texture(61, 83, 1).astype(np.uint8)
    pyr = build_pyramid(img, 3)
    a = pyr[0]
    for lvl, p in enumerate(pyr):
        got = K.tracking_level(a)
        assert np.array_equal(got, np.dstack([central_gradients(p), p[..., None]]).astype(np.float32))
        if lvl == 0:
            assert np.array_equal(K.max_gradient_level(got), max_gradient_3x3(p))
        a = K.downsample_mean2_f32(a)
        if lvl + 1 < len(pyr):
            assert np.array_equal(a, downsample_mean2(p))


@pytest.mark.parametrize("block", [1, 2, 3])
def test_select_pixels_equals_numpy(block):
    img = _texture(50, 70, 2)
    img[10:20, 10:30] = 255.0  # over-exposed
    img[30:35, 40:60] = 0.0  # under-exposed
    lv = K.tracking_level(img)
    mg = K.max_gradient_level(lv)
    ys, xs, mask = K.select_pixels(mg, img, lv[..., :2].copy(), 5.0, 5.0, 250.0, 3, block)
    ok = (mg >= 5) & (img > 5) & (img < 250)
    inner = np.zeros_like(ok)
    inner[3:-3, 3:-3] = True
    ok &= inner
    if block > 1:
        g2 = np.where(ok, lv[..., 0] ** 2 + lv[..., 1] ** 2, -1.0)
        keep = np.zeros_like(ok)
        for y0 in range(0, 50, block):
            for x0 in range(0, 70, block):
                cell = g2[y0:y0 + block, x0:x0 + block]
                if cell.max() >= 0:
                    iy, ix = np.unravel_index(np.argmax(cell), cell.shape)  # first on ties
                    keep[y0 + iy, x0 + ix] = True
        ok = keep
    assert np.array_equal(mask > 0, ok)
    ry, rx = np.nonzero(ok)
    assert np.array_equal(ys, ry) and np.array_equal(xs, rx)


def test_regularize_list_equals_whole_image():
    s = _state(40, 50, 3)
    ys, xs = np.nonzero(s[..., K.S_VALID] > 0.5)
    ref = s.copy()
    n_ref = K.regularize_depth(ref, 24.0, 0.075**2, True)
    got = s.copy()
    vstats = np.zeros(2)
    n = K.regularize_depth_list(got, ys.astype(np.int32), xs.astype(np.int32), 24.0, 0.075**2, True, vstats)
    assert n == n_ref
    assert np.array_equal(got, ref)
    # the valid count and mean come out as valid_stats_list reads them back
    assert tuple(vstats) == K.valid_stats_list(got, ys.astype(np.int32), xs.astype(np.int32))
    assert 0 < vstats[0] < len(ys)


def test_state_idepth_and_stats_lists_equal_whole_image():
    s = _state(30, 40, 4)
    ys, xs = _all_pixels(30, 40)
    for a, b in zip(K.state_idepth_list(s, ys, xs), K.state_idepth(s), strict=True):
        assert np.array_equal(a, b, equal_nan=True)
    n, m = K.valid_stats_list(s, ys, xs)
    v = s[..., K.S_VALID] > 0.5
    assert n == v.sum()
    assert m == pytest.approx(float(np.mean(s[..., K.S_IDEPTH_S][v].astype(np.float64))), rel=1e-12)


@pytest.mark.parametrize("shape", [(30, 40), (31, 43)])
def test_state_idepth_level1_list_equals_the_level0_route(shape):
    h, w = shape
    s = _state(h, w, 14, valid_frac=0.7)
    s[5, 7, K.S_VAR_S] = 0.0  # a valid pixel without a usable variance is left out
    rng = np.random.default_rng(15)
    ys, xs = np.nonzero(rng.uniform(size=(h, w)) < 0.8)  # row-major, not every pixel
    ys, xs = ys.astype(np.int32), xs.astype(np.int32)
    ref = K.downsample_idepth(*K.state_idepth_list(s, ys, xs))
    got = K.state_idepth_level1_list(s, ys, xs)
    for a, b in zip(got, ref, strict=True):
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    assert np.isfinite(got[0]).sum() > 50


def test_propagate_list_equals_whole_image():
    h, w = 48, 64
    s = _state(h, w, 5)
    old, new = _texture(h, w, 6), _texture(h, w, 6)
    mg = K.max_gradient_level(K.tracking_level(new))
    T = se3_exp(np.array([0.01, 0.0, 0.02, 0.0, 0.01, 0.0]))
    args = (T, 60.0, 60.0, 31.5, 23.5, 5.0, 5.0, 250.0)
    ref = K.propagate_depth(s, old, new, mg, *args)
    ys, xs = _all_pixels(h, w)
    got = K.propagate_depth_list(s, ys, xs, old, new, mg, np.ones((h, w), np.uint8), *args, 1)
    assert np.array_equal(got, ref)
    # a mask keeps only its pixels
    mask = (np.arange(w)[None, :] % 2 == 0).astype(np.uint8).repeat(h, 0)
    got2 = K.propagate_depth_list(s, ys, xs, old, new, mg, mask, *args, 1)
    assert not got2[..., K.S_VALID][mask == 0].any()
    keep = mask > 0
    assert np.array_equal(got2[keep & (got2[..., K.S_VALID] > 0)], ref[keep & (got2[..., K.S_VALID] > 0)])


def test_observe_list_equals_whole_image_on_the_candidates():
    h, w = 40, 60
    img = _texture(h, w, 7)
    other = np.roll(img, -2, axis=1)
    lv = K.tracking_level(img)
    mg = K.max_gradient_level(lv)
    ys, xs, mask = K.select_pixels(mg, img, lv[..., :2].copy(), 5.0, -1.0, 256.0, 3, 1)
    s = _state(h, w, 8)
    s[mask == 0] = 0.0
    T = np.eye(4)
    T[0, 3] = -0.1
    args = (60.0, 60.0, 29.5, 19.5, 5.0, 0.05, 0.25, 2.0, 64.0, 3.0, 1300.0, 1.5, 16.0, 0.25, True,
            1.01, 1.1, 5.0, 5.0, 5.0, 5.0, 250.0, True, 1e9, 0.0)
    grad = lv[..., :2].copy()
    ref, st_ref = s.copy(), np.zeros(K.N_ST, np.int64)
    K.observe_depth(ref, img, grad, mg, other, T, *args, st_ref)
    got, st = s.copy(), np.zeros(K.N_ST, np.int64)
    K.observe_depth_list(got, img, grad, mg, other, T, *args, st, ys, xs)
    assert np.array_equal(got, ref)
    assert np.array_equal(st, st_ref)
    assert st[K.ST_CREATED] + st[K.ST_UPDATED] > 0


def test_box_sums_equal_numpy():
    img = _texture(20, 30, 9)
    S, S2 = K.box_sums(img, 2, 1)
    a = img.astype(np.float64)
    for y in range(1, 19):
        for x in range(2, 28):
            p = a[y - 1:y + 2, x - 2:x + 3]
            assert S[y, x] == pytest.approx(p.sum(), rel=1e-12)
            assert S2[y, x] == pytest.approx((p * p).sum(), rel=1e-12)
    assert S[0].sum() == 0 and S[:, :2].sum() == 0


def _zssd(L, R, y, x, d, rx, ry):
    a = L[y - ry:y + ry + 1, x - rx:x + rx + 1].astype(np.float64)
    b = R[y - ry:y + ry + 1, x - rx - d:x + rx + 1 - d].astype(np.float64)
    return float(((a - a.mean()) - (b - b.mean())).__pow__(2).sum())


def _static_reference(state, ys, xs, L0, R0, L1, R1, gx0, fb, dmax0, s2, uniq, max_var, v0, vinc, vmax, doff=0.0):
    """Plain-Python static_stereo_rectified (the documented steps, one pixel at a time)."""
    h, w = L0.shape
    h1, w1 = L1.shape
    memo = {}
    dmax1 = int(dmax0 // 2)
    for y, x in zip(ys, xs, strict=True):
        if y < 1 or y >= h - 1 or x < 3 or x + 3 >= w:
            continue
        lo = hi = bd = None
        costs = {}
        prior = None
        if state[y, x, K.S_VALID] > 0.5:
            prior = (y, x)
        else:  # the lowest-variance hypothesis of the 5x5 neighbourhood within the pixel's band
            # of K.SS_BAND rows (first in row-major order)
            b0 = y // K.SS_BAND * K.SS_BAND
            cand = [(float(state[ny, nx, K.S_VAR]), ny, nx)
                    for ny in range(max(y - 2, b0), min(y + 3, h, b0 + K.SS_BAND))
                    for nx in range(max(x - 2, 0), min(x + 3, w)) if state[ny, nx, K.S_VALID] > 0.5]
            if cand:
                best = min(c[0] for c in cand)
                prior = next((ny, nx) for v, ny, nx in cand if v == best)
        if prior is not None:
            dp = float(state[prior][K.S_IDEPTH]) * fb - doff
            rad = min(max(2.0 * float(np.sqrt(state[prior][K.S_VAR])) * fb + 1.0, 2.0), 6.0)
            lo = max(int(np.floor(dp - rad)), 0)
            hi = min(int(np.ceil(dp + rad)), x - 3, lo + 12)
            if hi - lo >= 2:
                costs = {d: _zssd(L0, R0, y, x, d, 3, 1) for d in range(lo, hi + 1)}
                bd = min(costs, key=lambda d: (costs[d], d))
                if bd <= lo or bd >= hi:
                    bd = None
        if bd is None:
            y1, x1 = y // 2, x // 2
            if (y1, x1) not in memo:
                d1 = -1
                if 2 <= y1 < h1 - 2 and 2 <= x1 < w1 - 2 and min(dmax1, x1 - 2) >= 2:
                    c = [_zssd(L1, R1, y1, x1, d, 2, 2) for d in range(min(dmax1, x1 - 2) + 1)]
                    b1 = int(np.argmin(c))
                    sec = min([c[d] for d in range(len(c)) if abs(d - b1) > 1], default=1e30)
                    if sec >= uniq * c[b1] + 1e-6:
                        d1 = b1
                memo[(y1, x1)] = d1
            d1 = memo[(y1, x1)]
            if d1 < 0:
                continue
            lo, hi = max(2 * d1 - 3, 0), min(2 * d1 + 3, x - 3)
            if hi - lo < 2:
                continue
            costs = {d: _zssd(L0, R0, y, x, d, 3, 1) for d in range(lo, hi + 1)}
            bd = min(costs, key=lambda d: (costs[d], d))
            if bd <= lo or bd >= hi:
                continue
        ca, cb, cc = costs[bd - 1], costs[bd], costs[bd + 1]
        den = ca - 2 * cb + cc
        disp = bd + (0.5 * (ca - cc) / den if den > 0 else 0.0)
        if disp + doff <= 0:
            continue
        g2 = float((gx0[y - 1:y + 2, x - 3:x + 4].astype(np.float64) ** 2).sum())
        rid, rvar = (disp + doff) / fb, (0.05 + 2 * s2 / (g2 + 1e-10)) / fb**2
        if rvar > max_var:
            continue
        if state[y, x, K.S_VALID] > 0.5:
            pid, pvar = state[y, x, K.S_IDEPTH], state[y, x, K.S_VAR]
            if (rid - pid) ** 2 <= rvar + pvar:
                wgt = rvar / (rvar + pvar)
                state[y, x, K.S_IDEPTH] = max((1 - wgt) * rid + wgt * pid, 1e-10)
                state[y, x, K.S_VAR] = pvar * wgt
                state[y, x, K.S_VALIDITY] = min(state[y, x, K.S_VALIDITY] + vinc, vmax)
            else:
                state[y, x, K.S_IDEPTH], state[y, x, K.S_VAR], state[y, x, K.S_VALIDITY] = rid, rvar, v0
        else:
            state[y, x, K.S_IDEPTH], state[y, x, K.S_VAR], state[y, x, K.S_VALIDITY] = rid, rvar, v0
            state[y, x, K.S_VALID], state[y, x, K.S_BLACK] = 1.0, 0.0
        state[y, x, K.S_IDEPTH_S] = state[y, x, K.S_IDEPTH]
        state[y, x, K.S_VAR_S] = state[y, x, K.S_VAR]


def test_the_searches_over_a_disparity_range_equal_the_per_disparity_zssd_bit_for_bit():
    # _zssd_range / _zssd_pre_range (the disparities in the inner, vector loop) against the
    # per-disparity definitions _zssd / _zssd_pre, on non-integer images (no exact sums)
    rng = np.random.default_rng(3)
    L = rng.uniform(0, 255, (12, 90)).astype(np.float32)
    R = rng.uniform(0, 255, (12, 90)).astype(np.float32)
    SB, SBB = K.box_sums(R, 2, 2)
    acc = np.empty((3, 48))
    for y, x, lo, hi in ((5, 60, 0, 40), (3, 50, 7, 19), (8, 45, 30, 41), (6, 80, 0, 2)):
        rx, ry = (3, 1) if lo > 0 else (2, 2)
        sa, saa = K._patch_sums(L, y, x, rx, ry)
        out = np.full(hi - lo + 1, np.nan)
        K._zssd_range(L, R, y, x, lo, hi, rx, ry, sa, saa, out, acc)
        want = [K._zssd(L, R, y, x, d, rx, ry, sa, saa) for d in range(lo, hi + 1)]
        assert out.tolist() == want
        if lo == 0 and ry == 2:
            pre = np.full(hi + 1, np.nan)
            K._zssd_pre_range(L, R, y, x, hi, rx, ry, sa, saa, SB, SBB, pre, acc[0])
            assert pre.tolist() == [K._zssd_pre(L, R, y, x, d, rx, ry, sa, saa, SB, SBB) for d in range(hi + 1)]


def test_static_stereo_equals_reference_and_finds_the_disparity():
    h, w, disp = 40, 96, 9.0
    rng = np.random.default_rng(10)
    xx = np.arange(w + 40, dtype=np.float64)
    rows = [np.interp(xx + 0.0, np.arange(w + 40), rng.uniform(20, 230, w + 40)) for _ in range(h)]
    base = np.array(rows)
    L0 = base[:, 20:20 + w].astype(np.float32)
    # the right image sees the left shifted by `disp` px (x_right = x_left - d) and brighter
    R0 = (base[:, 20 + 9:20 + 9 + w] * 1.05 + 6).astype(np.float32)
    L1, R1 = K.downsample_mean2_f32(L0), K.downsample_mean2_f32(R0)
    gx0 = K.tracking_level(L0)[..., 0].copy()
    ys, xs = _all_pixels(h, w, 3)
    fb = 30.0
    state = np.zeros((h, w, K.N_STATE), np.float32)
    state[20, 40:60, K.S_VALID] = 1.0  # some propagated hypotheses: half right, half wrong
    # (priors off the integers: the window bounds are then the same in float32 and float64)
    state[20, 40:60, K.S_IDEPTH] = np.where(np.arange(20) < 10, 9.2 / fb, 20.3 / fb)
    state[20, 40:60, K.S_VAR] = (1.1 / fb) ** 2
    state[20, 40:60, K.S_VALIDITY] = 5.0
    args = (L0, R0, L1, R1, gx0, fb, 32.0, 16.0, 1.1, 0.25, 5.0, 5.0, 255.0)
    got, stats = state.copy(), np.zeros(K.N_SS, np.int64)
    raw = np.empty(len(ys), np.float32)
    K.static_stereo_rectified(got, ys, xs, *args, stats, 0.0, raw)
    ref = state.copy()
    _static_reference(ref, ys, xs, *args)
    np.testing.assert_allclose(got, ref, rtol=2e-5, atol=1e-7)
    v = got[..., K.S_VALID] > 0.5
    assert v.mean() > 0.5
    d = got[..., K.S_IDEPTH][v] * fb
    assert np.median(np.abs(d - disp)) < 0.1
    assert stats[K.SS_FUSED] >= 5 and stats[K.SS_REPLACED] >= 5 and stats[K.SS_CREATED] > 0
    # the raw measured disparities are reported per listed pixel (NaN where stereo failed)
    ok = np.isfinite(raw)
    assert ok.sum() >= stats[K.SS_CREATED] + stats[K.SS_FUSED] + stats[K.SS_REPLACED]
    assert np.median(np.abs(raw[ok] - disp)) < 0.1
    # a disparity offset moves the inverse depth to (d + doff) / fb, equal to the reference
    got2 = state.copy()
    K.static_stereo_rectified(got2, ys, xs, *args, np.zeros(K.N_SS, np.int64), 1.5, raw)
    ref2 = state.copy()
    _static_reference(ref2, ys, xs, *args, doff=1.5)
    np.testing.assert_allclose(got2, ref2, rtol=2e-5, atol=1e-7)
    v2 = got2[..., K.S_VALID] > 0.5
    assert abs(np.median(got2[..., K.S_IDEPTH][v2] * fb) - (disp + 1.5)) < 0.1


def _scene_points(seed=11, n=400):
    rng = np.random.default_rng(seed)
    img = _texture(60, 80, seed)
    frame = K.tracking_level(img)
    pts = np.stack([rng.uniform(-1, 1, n), rng.uniform(-0.7, 0.7, n), rng.uniform(2, 4, n)], 1).astype(np.float32)
    ri = rng.uniform(30, 220, n).astype(np.float32)
    rv = rng.uniform(1e-4, 1e-2, n).astype(np.float32)
    T = se3_exp(np.array([0.02, -0.01, 0.03, 0.01, -0.02, 0.005]))
    return pts, ri, rv, T, frame


def test_affine_kernel_with_unit_gain_is_the_tracking_kernel():
    pts, ri, rv, T, frame = _scene_points()
    intr = (60.0, 60.0, 39.5, 29.5)
    buf = np.zeros((len(pts), 7), np.float32)
    out = K.residual_and_weight(pts, ri, rv, T, *intr, frame, 16.0, 1.0, 3.0, buf)
    buf8 = np.zeros((len(pts), 8), np.float32)
    out8 = K.residual_and_weight_ab(pts, ri, rv, T, 1.0, 0.0, *intr, frame, 16.0, 1.0, 3.0, -1e9, 1e9, buf8)
    n = out[0]
    assert n > 100 and out8[0] == n and out8[2:4] == out[2:4]
    assert out8[1] == pytest.approx(out[1], rel=1e-12) and out8[4] == pytest.approx(out[4], rel=1e-12)
    np.testing.assert_array_equal(buf8[:n, :7], buf[:n])
    A, b = K.accumulate_normal_equations(buf, n)
    A8, b8 = K.accumulate_normal_equations_ab(buf8, n)
    np.testing.assert_allclose(A8[:6, :6], A, rtol=1e-12)
    np.testing.assert_allclose(b8[:6], b, rtol=1e-12)


def test_affine_kernels_equal_numpy():
    pts, ri, rv, T, frame = _scene_points(12)
    fx, fy, cx, cy = 60.0, 60.0, 39.5, 29.5
    a, b, lo, hi = 1.2, -15.0, 40.0, 200.0
    buf = np.zeros((len(pts), 8), np.float32)
    n, err, good, bad, _ = K.residual_and_weight_ab(pts, ri, rv, T, a, b, fx, fy, cx, cy, frame, 16.0, 1.0, 3.0,
                                                    lo, hi, buf)
    P = pts.astype(np.float64) @ T[:3, :3].T + T[:3, 3]
    u, v = P[:, 0] / P[:, 2] * fx + cx, P[:, 1] / P[:, 2] * fy + cy
    m = (P[:, 2] > 1e-6) & (u > 1) & (v > 1) & (u < 78) & (v < 58)
    ix, iy = u.astype(int), v.astype(int)
    ix, iy = np.where(m, ix, 0), np.where(m, iy, 0)
    I = frame[..., 2].astype(np.float64)
    nb = np.stack([I[iy, ix], I[iy, ix + 1], I[iy + 1, ix], I[iy + 1, ix + 1]], 1)
    m &= (nb.min(1) > lo) & (nb.max(1) < hi)
    dx, dy = u - ix, v - iy

    def bil(c):
        A = frame[..., c].astype(np.float64)
        return ((1 - dx) * (1 - dy) * A[iy, ix] + dx * (1 - dy) * A[iy, ix + 1]
                + (1 - dx) * dy * A[iy + 1, ix] + dx * dy * A[iy + 1, ix + 1])

    gx, gy, val = a * bil(0)[m], a * bil(1)[m], bil(2)[m]
    r = ri[m] - (a * val + b)
    Pm, d = P[m], 1.0 / pts[m, 2]
    t = T[:3, 3]
    g0 = (t[0] * Pm[:, 2] - t[2] * Pm[:, 0]) / (Pm[:, 2] ** 2 * d)
    g1 = (t[1] * Pm[:, 2] - t[2] * Pm[:, 1]) / (Pm[:, 2] ** 2 * d)
    w_p = 1.0 / (16.0 + rv[m] * (fx * gx * g0 + fy * gy * g1) ** 2)
    wr = np.abs(r * np.sqrt(w_p))
    wh = np.where(wr < 1.5, 1.0, 1.5 / np.maximum(wr, 1e-30))
    assert n == m.sum() > 50
    assert good + bad == n
    assert err == pytest.approx(float(np.sum(wh * w_p * r * r)), rel=1e-4)
    np.testing.assert_allclose(buf[:n, 3], r, atol=2e-3)
    np.testing.assert_allclose(buf[:n, 7], val, atol=1e-3)
    np.testing.assert_allclose(buf[:n, 6], wh * w_p, rtol=1e-4)
    # the 8x8 system: J = (pose, I(w(p)), 1)
    x, y, z = Pm[:, 0], Pm[:, 1], Pm[:, 2]
    iz = 1.0 / z
    fgx, fgy = fx * gx, fy * gy
    J = np.stack([iz * fgx, iz * fgy, -(x * fgx + y * fgy) * iz**2,
                  -x * y * iz**2 * fgx - (1 + y * y * iz**2) * fgy,
                  (1 + x * x * iz**2) * fgx + x * y * iz**2 * fgy, (-y * fgx + x * fgy) * iz,
                  val, np.ones_like(val)], 1)
    W = wh * w_p
    A8, b8 = K.accumulate_normal_equations_ab(buf, n)
    np.testing.assert_allclose(A8, (J * W[:, None]).T @ J / n, rtol=2e-3, atol=1e-6)
    np.testing.assert_allclose(b8, -(J * (W * r)[:, None]).sum(0) / n, rtol=2e-3, atol=1e-6)


def test_parallel_affine_kernel_equals_the_serial_one():
    pts, ri, rv, T, frame = _scene_points(13, n=3000)
    args = (pts, ri, rv, T, 1.1, -4.0, 60.0, 60.0, 39.5, 29.5, frame, 16.0, 1.0, 3.0, 30.0, 220.0)
    buf, buf_par = np.zeros((len(pts), 8), np.float32), np.full((len(pts), 8), np.nan, np.float32)
    out = K.residual_and_weight_ab(*args, buf)
    out_par = K.residual_and_weight_ab_par(*args, buf_par)
    n = out[0]
    assert 100 < n < len(pts)  # some points leave the image or fall on clipped pixels
    assert out_par == out  # counts, and the error and usage summed in the same order
    np.testing.assert_array_equal(buf_par[:n], buf[:n])


def test_shift_and_cloud_lists_equal_their_numpy_forms():
    s = _state(40, 56, 11)
    ys, xs = _all_pixels(40, 56)
    rng = np.random.default_rng(3)
    sel = np.sort(rng.choice(len(ys), 900, replace=False))
    ys, xs = ys[sel], xs[sel]
    for shift in (np.float32(-0.35), np.float32(0.02)):  # the first clips some at 1e-6
        ref = s.copy()
        v = ref[ys, xs, K.S_VALID] > 0.5
        for ch in (K.S_IDEPTH, K.S_IDEPTH_S):
            ref[ys[v], xs[v], ch] = np.maximum(ref[ys[v], xs[v], ch] + shift, np.float32(1e-6))
        got = s.copy()
        K.shift_idepth_list(got, ys, xs, shift)
        np.testing.assert_array_equal(got, ref)
    assert (ref[ys, xs, K.S_IDEPTH] == np.float32(1e-6)).sum() == 0  # after +0.02 none sits at the floor
    got = s.copy()
    K.shift_idepth_list(got, ys, xs, np.float32(-0.35))
    assert (got[ys, xs, K.S_IDEPTH] == np.float32(1e-6)).sum() > 10
    max_var = np.float32(5e-3)
    want = np.flatnonzero((s[ys, xs, K.S_VALID] > 0.5) & (s[ys, xs, K.S_VAR_S] <= max_var))
    np.testing.assert_array_equal(K.cloud_list(s, ys, xs, max_var), want)
    assert 0 < len(want) < len(ys)

"""SGM, ML-DP, Birchfield-Tomasi DP and Shirai kernels against plain-Python references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stereoslam.stereo import MLDPConfig, SGMConfig, compute_disparity, mldp_tags, wta_from_cost
from stereoslam.stereo.btdp import bt_scanline_dp
from stereoslam.stereo.configs import BTConfig, ShiraiConfig
from stereoslam.stereo.mldp import mldp_costs
from stereoslam.stereo.sgm import sgm_aggregate_costs
from stereoslam.stereo.shirai import shirai_with_windows

# ---------------------------------------------------------------- SGM


def sgm_reference(C, P1, P2, paths, img=None, adaptive=False, hv_weight=1):
    """Hirschmüller's sum over the paths; with 8 paths the horizontal and vertical ones weigh
    ``hv_weight`` (``SGMConfig.hv_weight``)."""
    H, W, D = C.shape
    C = C.astype(np.int64)
    dirs = [(1, 0), (0, 1), (-1, 0), (0, -1)]
    if paths == 8:
        dirs += [(1, 1), (-1, 1), (-1, -1), (1, -1)]
    S = np.zeros((H, W, D), np.int64)
    for i, (dx, dy) in enumerate(dirs):
        Lr = np.zeros((H, W, D), np.int64)
        ys = range(H) if dy >= 0 else range(H - 1, -1, -1)
        xs = list(range(W)) if dx >= 0 else list(range(W - 1, -1, -1))
        for y in ys:
            for x in xs:
                xp, yp = x - dx, y - dy
                if not (0 <= xp < W and 0 <= yp < H):
                    Lr[y, x] = C[y, x]
                    continue
                prev = Lr[yp, xp]
                pm = prev.min()
                p2 = P2
                if adaptive:
                    g = max(1, abs(int(img[y, x]) - int(img[yp, xp])))
                    p2 = max(P1, math.floor(P2 / g))
                for k in range(D):
                    cand = [prev[k], pm + p2]
                    if k > 0:
                        cand.append(prev[k - 1] + P1)
                    if k < D - 1:
                        cand.append(prev[k + 1] + P1)
                    Lr[y, x, k] = C[y, x, k] + min(cand) - pm
        S += (hv_weight if paths == 8 and i < 4 else 1) * Lr
    return S


@pytest.mark.parametrize("paths, adaptive", [(4, False), (8, False), (8, True)])
@pytest.mark.parametrize("hv_weight", [1, 2])
def test_sgm_aggregation_equals_reference(paths, adaptive, hv_weight):
    rng = np.random.default_rng(5)
    C = rng.integers(0, 40, (6, 9, 7), dtype=np.uint8)
    img = rng.integers(0, 256, (6, 9), dtype=np.uint8)
    cfg = SGMConfig(paths=paths, P1=7, P2=50, adaptive_p2=adaptive, hv_weight=hv_weight)
    Sf, Sb = sgm_aggregate_costs(C, img, cfg)
    got = Sf.astype(np.int64) + Sb
    w = hv_weight if paths == 8 else 1  # with 4 paths the weight is ignored
    np.testing.assert_array_equal(got, sgm_reference(C, 7, 50, paths, img, adaptive, w))


@pytest.mark.parametrize("hv_weight", [1, 2])  # 2: the default (the fused vector sweep's shift)
def test_sgm_wta_equals_reference_pipeline(hv_weight):
    from stereoslam.stereo.block import census_pixel_cost

    rng = np.random.default_rng(6)
    L = rng.integers(0, 256, (8, 14), dtype=np.uint8)
    R = rng.integers(0, 256, (8, 14), dtype=np.uint8)
    C = census_pixel_cost(L, R, 0, 6, census_window=(5, 5))
    S = sgm_reference(C, 10, 120, 8, hv_weight=hv_weight)
    want = wta_from_cost(S, 0, 0, "parabola")
    # the reference pipeline charges impossible disparities the largest cost and searches only
    # the possible ones: SGM's border="restrict" (test_left_border.py covers "extrapolate")
    got = compute_disparity(L, R, "sgm", 0, 6, census_window=(5, 5), uniqueness_ratio=0,
                            lr_check="none", median=1, speckle_size=0, P1=10, P2=120, adaptive_p2=False,
                            border="restrict", hv_weight=hv_weight)
    np.testing.assert_allclose(got, want, atol=1e-6, equal_nan=True)


# ---------------------------------------------------------------- ML-DP


def mldp_reference(l, r, D, lut, occ):
    """Cox's full (i, j) cost plane restricted to the band 0 <= i - j < D, tags, backtracking."""
    N = len(l)
    INF = float("inf")
    C = np.full((N + 1, N + 1), INF)
    T = np.zeros((N + 1, N + 1), np.int8)
    C[0, 0] = 0
    for i in range(0, N + 1):
        for j in range(0, N + 1):
            if (i, j) == (0, 0) or not 0 <= i - j < D:
                continue
            best, tag = INF, 0
            if i >= 1 and j >= 1 and C[i - 1, j - 1] < INF:
                best = C[i - 1, j - 1] + lut[abs(int(l[i - 1]) - int(r[j - 1]))]
            if i >= 1 and C[i - 1, j] + occ < best:
                best, tag = C[i - 1, j] + occ, 1
            if j >= 1 and C[i, j - 1] + occ < best:
                best, tag = C[i, j - 1] + occ, -1
            C[i, j], T[i, j] = best, tag
    disp = np.full(N, np.nan)
    i, j = N, N
    while i >= 1:
        t = T[i, j]
        if t == 0:
            disp[i - 1] = i - j
            i, j = i - 1, j - 1
        elif t == 1:
            i -= 1
        else:
            j -= 1
    tags = np.zeros((N, D), np.int8)
    for i in range(1, N + 1):
        for d in range(D):
            if i - d >= 0:
                tags[i - 1, d] = T[i, i - d]
    return tags, disp, C[N, N]


@pytest.mark.parametrize("dmin", [0, 3])
def test_mldp_tags_and_disparity_equal_reference(dmin):
    rng = np.random.default_rng(7)
    base = rng.integers(0, 256, (4, 40), dtype=np.uint8)
    L = np.roll(base, 4, axis=1)
    R = base.copy()
    L[1, 10:14] = rng.integers(0, 256, 4)  # some mismatching texture
    cfg = MLDPConfig(sigma=6.0)
    D = 9
    tags, disp, total = mldp_tags(L, R, dmin, dmin + D, cfg)
    lut, occ = mldp_costs(cfg)
    for y in range(4):
        lrow, rrow = L[y, dmin:], R[y, : 40 - dmin]
        t_ref, d_ref, c_ref = mldp_reference(lrow, rrow, D, lut, occ)
        np.testing.assert_array_equal(tags[y], t_ref)
        np.testing.assert_array_equal(disp[y, dmin:], d_ref + dmin)
        assert total[y] == c_ref
    assert set(np.unique(tags)) <= {-1, 0, 1}
    # compute_disparity gives the same map; columns < dmin have no possible match
    np.testing.assert_array_equal(compute_disparity(L, R, "mldp", dmin, dmin + D, sigma=6.0), disp)
    assert np.all(np.isnan(disp[:, :dmin]))
    # the shifted texture is found where it is not disturbed
    assert np.nanmedian(disp[[0, 2, 3], 8:]) == 4


def test_mldp_costs_follow_cox_formula():
    cfg = MLDPConfig(sigma=4.0, p_detect=0.9, intensity_range=256, cost_scale=16)
    lut, occ = mldp_costs(cfg)
    assert lut[0] == 0 and lut[4] == 16 and lut[8] == 64  # 16 * a^2 / 16
    want = math.log(0.9 * 256 / (0.1 * 4.0 * math.sqrt(2 * math.pi)))
    assert occ == round(16 * want)
    lut_cox, _ = mldp_costs(MLDPConfig(sigma=4.0, match_cost="cox"))
    assert lut_cox[8] == 16


# ---------------------------------------------------------------- Birchfield-Tomasi DP


def bt_dp_reference(cost, l, kocc, kr, edge):
    N, D = cost.shape
    INF = float("inf")
    var = [max(l[max(x - 1, 0)], l[x], l[min(x + 1, N - 1)]) - min(l[max(x - 1, 0)], l[x], l[min(x + 1, N - 1)]) >= edge
           for x in range(N)]
    var = [bool(v) for v in var]
    phi = np.full((N, D), INF)
    back = {}
    for x in range(N):
        for k in range(D):
            y = x - k
            if y < 0:
                continue
            best, arg = (kocc if y > 0 else 0), None
            if x > 0 and y > 0 and phi[x - 1, k] < INF and phi[x - 1, k] <= best:
                best, arg = phi[x - 1, k], (x - 1, k)
            if x > 0 and var[x - 1]:
                for k2 in range(k + 1, D):
                    if phi[x - 1, k2] < INF and kocc + phi[x - 1, k2] < best:
                        best, arg = kocc + phi[x - 1, k2], (x - 1, k2)
            if y > 0 and var[x]:
                for k2 in range(0, k):
                    x2 = y - 1 + k2
                    if x2 >= 0 and phi[x2, k2] < INF and kocc + phi[x2, k2] < best:
                        best, arg = kocc + phi[x2, k2], (x2, k2)
            phi[x, k] = best + int(cost[x, k]) - kr
            back[(x, k)] = arg
    ends = [(phi[x, k] + (kocc if x < N - 1 else 0), x, k) for x in range(N) for k in range(D) if phi[x, k] < INF]
    total, x, k = min(ends)
    disp = np.full(N, np.nan)
    node = (x, k)
    while node is not None:
        disp[node[0]] = node[1]
        node = back[node]
    return disp, total


def test_bt_dp_equals_reference():
    from stereoslam.stereo.block import bt_pixel_cost

    rng = np.random.default_rng(8)
    base = rng.integers(0, 256, (3, 30), dtype=np.uint8)
    L = np.roll(base, 3, axis=1)
    L[:, 12:20] = np.roll(base, 6, axis=1)[:, 12:20]  # a nearer patch
    R = base
    cfg = BTConfig(propagate=False)
    got = bt_scanline_dp(L, R, 0, 8, cfg)
    vol = bt_pixel_cost(L, R, 0, 8)
    for y in range(3):
        want, _ = bt_dp_reference(vol[y], L[y].astype(int), 25, 5, 5)
        np.testing.assert_array_equal(got[y], want)


def test_bt_propagation_fills_column_from_reliable_run():
    from stereoslam.stereo.btdp import bt_postprocess

    disp = np.full((30, 3), 4.0, np.float32)
    disp[20:23, 1] = np.nan
    disp[24, 1] = 9.0  # unreliable outlier
    img = np.full((30, 3), 100, np.uint8)
    out = bt_postprocess(disp, img, reliable_run=15, propagation_edge=10)
    assert np.all(out[:, 1] == 4.0)
    img[22:, :] = 200  # an intensity edge stops the propagation from above ...
    disp2 = disp.copy()
    disp2[25:, 1] = 7.0
    out2 = bt_postprocess(disp2, img, reliable_run=5, propagation_edge=10)
    # ... and the reliable run below (rows 25..29) fills rows 22..24, overriding the outlier
    assert out2[21, 1] == 4.0 and out2[22, 1] == 7.0 and out2[23, 1] == 7.0 and out2[24, 1] == 7.0


# ---------------------------------------------------------------- Shirai


def shirai_reference(L, R, dmin, D, radii, ratio, max_mean):
    H, W = L.shape
    Li, Ri = L.astype(np.int64), R.astype(np.int64)
    out = np.full((H, W), np.nan)
    for y in range(H):
        for x in range(W):
            ks = [k for k in range(D) if 0 <= x - dmin - k < W]
            for r in radii:
                y0, y1 = max(y - r, 0), min(y + r, H - 1) + 1
                x0, x1 = max(x - r, 0), min(x + r, W - 1) + 1
                S = {}
                for k in ks:
                    cols = np.clip(np.arange(x0, x1) - dmin - k, 0, W - 1)
                    S[k] = int(np.abs(Li[y0:y1, x0:x1] - Ri[y0:y1][:, cols]).sum())
                if not S:
                    break
                best = min(S, key=lambda k: (S[k], k))
                if S[best] > max_mean * (y1 - y0) * (x1 - x0):
                    continue
                if all(abs(k - best) <= 1 or S[k] > S[best] * (1 + ratio) for k in S):
                    out[y, x] = dmin + best
                    break
    return out


def test_shirai_equals_reference():
    rng = np.random.default_rng(9)
    R = rng.integers(0, 256, (10, 18), dtype=np.uint8)
    L = np.roll(R, 2, axis=1)
    L[4:7, 5:9] = 128  # a flat patch: ambiguous at small windows
    cfg = ShiraiConfig(min_window=3, max_window=7, window_step=2, ambiguity_ratio=0.2, max_mean_cost=60)
    got, used = shirai_with_windows(L, R, 1, 6, cfg)
    want = shirai_reference(L, R, 1, 5, [1, 2, 3], 0.2, 60)
    np.testing.assert_array_equal(got, want)
    assert set(np.unique(used)) <= {0, 3, 5, 7} and (used > 3).any()

"""Sparse census stereo ("Stereo Calculation of Significant Points Using a FPGA"): kernels vs plain
references, exact synthetic disparities, the half-open range, Motorcycle accuracy target, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.features import Features, ShiTomasiConfig, detect_corners
from stereoslam.features.census import census_transform
from stereoslam.stereo import _sparse_kernels as K
from stereoslam.stereo.sparse import SparseStereoConfig, census_at, match_sparse


def _texture(seed, shape=(60, 120)):
    import cv2

    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.uniform(0, 255, shape).astype(np.float32), (0, 0), 1.0)
    return np.clip(img, 0, 255).astype(np.uint8)


def _shifted_pair(d, seed=0, shape=(60, 120)):
    """Right image = left shifted by d px: left(u) = right(u - d)."""
    big = _texture(seed, (shape[0], shape[1] + d))
    right = big[:, d : d + shape[1]].copy()
    left = big[:, : shape[1]].copy()
    # left(u) = big(u); right(x) = big(x + d) -> right(u - d) = big(u) = left(u)
    return left, right


def _popcount(x):
    return np.array([bin(int(v)).count("1") for v in np.ravel(x)]).reshape(np.shape(x))


def _ref_cost(CL, CR, u, v, x, a):
    h, w = CL.shape
    tot = 0
    for dy in range(-a, a + 1):
        yy = min(max(v + dy, 0), h - 1)
        for dx in range(-a, a + 1):
            tot += _popcount(CL[yy, min(max(u + dx, 0), w - 1)] ^ CR[yy, min(max(x + dx, 0), w - 1)])
    return int(tot)


def _ref_search(L, R, us, vs, dmin, dmax, a, max_cost, ratio):
    CL, CR = census_transform(L), census_transform(R)
    out = []
    for u, v in zip(us, vs, strict=True):
        ds = [d for d in range(dmin, dmax + 1) if u - d >= 0]
        if not ds:
            out.append((np.nan, K.REJ_NO_CANDIDATE))
            continue
        c = {d: _ref_cost(CL, CR, u, v, u - d, a) for d in ds}
        best = min(c.values())
        bd = min(d for d in ds if c[d] == best)
        others = [c[d] for d in ds if abs(d - bd) >= 2]
        second = min(others) if others else -1
        if best > max_cost:
            out.append((np.nan, K.REJ_MAX_COST))
        elif second >= 0 and best > ratio * second:
            out.append((np.nan, K.REJ_UNIQUENESS))
        else:
            sub = 0.0
            if bd - 1 in c and bd + 1 in c:
                cm, cp = c[bd - 1], c[bd + 1]
                den = 2.0 * max(cm - best, cp - best)
                sub = 0.0 if den <= 0 else float(np.clip((cm - cp) / den, -0.5, 0.5))
            out.append((bd + sub, K.ACCEPTED))
    return out


@pytest.mark.parametrize("window", [(9, 7), (5, 5), (3, 3), (7, 3)])
def test_census_segments_equal_census_transform(window):
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (30, 70), dtype=np.uint8)
    ref = census_transform(img, window)
    out = np.zeros(img.shape, np.uint64)
    rows = np.array([0, 0, 5, 29, 12, 12], np.int64)
    a = np.array([0, 40, 3, 50, 0, 30], np.int64)
    b = np.array([10, 69, 4, 69, 29, 69], np.int64)  # long and short, touching both borders
    K.census_segments(img, rows, a, b, window[0], window[1], out)
    for r, s, e in zip(rows, a, b, strict=True):
        np.testing.assert_array_equal(out[r, s : e + 1], ref[r, s : e + 1])
    uv = rng.integers(0, [70, 30], (40, 2))
    np.testing.assert_array_equal(census_at(img, uv, window), ref[uv[:, 1], uv[:, 0]])


def test_merge_intervals():
    r, a, b = K.merge_intervals(
        np.array([3, 3, 3, 1, 3], np.int64), np.array([5, 0, 20, 7, -4], np.int64),
        np.array([9, 4, 25, 8, 1], np.int64), 22,
    )
    assert r.tolist() == [1, 3, 3] and a.tolist() == [7, 0, 20] and b.tolist() == [8, 9, 21]


@pytest.mark.parametrize("agg", [0, 1])
def test_scanline_search_equals_reference(agg):
    L, R = _shifted_pair(7, seed=3, shape=(24, 50))
    rng = np.random.default_rng(2)
    R = np.clip(R.astype(int) + rng.integers(-6, 7, R.shape), 0, 255).astype(np.uint8)
    us = rng.integers(0, 50, 60).astype(np.int64)
    vs = rng.integers(0, 24, 60).astype(np.int64)
    CL, CR = census_transform(L), census_transform(R)
    costs = np.empty((60, 13), np.int32)
    max_cost, ratio = 14 * (2 * agg + 1) ** 2, 0.8
    disp, dint, best, second, status = K.scanline_search(CL, CR, us, vs, 2, 14, agg, max_cost, ratio, 2, costs)
    ref = _ref_search(L, R, us, vs, 2, 14, agg, max_cost, ratio)
    np.testing.assert_array_equal(status, [s for _, s in ref])
    np.testing.assert_allclose(disp, [d for d, _ in ref], atol=1e-6)
    acc = status == K.ACCEPTED
    assert np.all(np.abs(disp[acc] - dint[acc]) <= 0.5) and np.all(dint[~acc] == -1)
    assert (status == K.ACCEPTED).sum() > 10 and (status != K.ACCEPTED).sum() > 0


def test_lr_check_equals_reference():
    L, R = _shifted_pair(5, seed=4, shape=(20, 40))
    CL, CR = census_transform(L), census_transform(R)
    rng = np.random.default_rng(5)
    us = rng.integers(10, 40, 30).astype(np.int64)
    vs = rng.integers(0, 20, 30).astype(np.int64)
    dint = rng.integers(0, 10, 30).astype(np.int64)
    dint[:3] = -1
    costs = np.empty((30, 11), np.int32)
    ok = K.lr_check(CL, CR, us, vs, dint, 0, 10, 1, 1, costs)
    for i in range(30):
        if dint[i] < 0:
            assert not ok[i]
            continue
        xr = us[i] - dint[i]
        cands = [x for x in range(xr, xr + 11) if x < 40]
        c = [_ref_cost(CL, CR, x, vs[i], xr, 1) for x in cands]
        assert ok[i] == (abs(cands[int(np.argmin(c))] - us[i]) <= 1)
    assert 0 < ok.sum() < 27


@pytest.mark.parametrize(("candidates", "lr"), [("all", False), ("all", True), ("points", True)])
def test_exact_disparity_on_a_shifted_pair(candidates, lr):
    d_true = 11
    L, R = _shifted_pair(d_true, seed=6, shape=(80, 160))
    cfg = SparseStereoConfig(candidates=candidates, lr_check=lr)
    m = match_sparse(L, R, detector="shi-tomasi", max_disparity=32, config=cfg,
                     detector_config=ShiTomasiConfig(min_distance=4))
    assert len(m) > 30
    inside = m.uv[:, 0] >= d_true + 4  # away from the left border, where the true match exists
    assert np.all(np.abs(m.disparity[inside] - d_true) <= 0.5)
    assert np.all(np.rint(m.disparity[inside]) == d_true)
    np.testing.assert_array_equal(m.descriptor, census_at(L, m.uv))
    dm = m.to_disparity_map(L.shape)
    assert np.count_nonzero(np.isfinite(dm)) == len(m)


@pytest.mark.parametrize("candidates", ["all", "points"])
def test_max_disparity_is_exclusive(candidates):
    """``[min_disparity, max_disparity)``, as compute_disparity: a true shift of exactly
    ``max_disparity`` is outside the range; one more level finds it (the kernels' inclusive last
    value is ``d_last = max_disparity - 1``)."""
    d_true = 11
    L, R = _shifted_pair(d_true, seed=6, shape=(80, 160))
    cfg = SparseStereoConfig(candidates=candidates, refine_radius=0)
    det = ShiTomasiConfig(min_distance=4)
    hit = match_sparse(L, R, detector="shi-tomasi", max_disparity=d_true + 1, config=cfg, detector_config=det)
    miss = match_sparse(L, R, detector="shi-tomasi", max_disparity=d_true, config=cfg, detector_config=det)
    inside = hit.uv[:, 0] >= d_true + 4
    assert inside.sum() > 30 and np.all(np.rint(hit.disparity[inside]) == d_true)
    assert len(miss) < 0.2 * len(hit)
    assert np.all(miss.disparity <= d_true - 0.5)  # nothing at or beyond max_disparity
    low = match_sparse(L, R, detector="shi-tomasi", min_disparity=d_true + 1, max_disparity=30, config=cfg,
                       detector_config=det)
    assert np.all(low.disparity >= d_true + 0.5)  # min_disparity is inclusive


def test_right_points_mode_uses_given_right_points():
    L, R = _shifted_pair(9, seed=7, shape=(50, 100))
    fl = detect_corners(L, "shi-tomasi", min_distance=4)
    fr = Features(uv=fl.uv - np.array([9, 0], np.float32), score=fl.score)
    fr = fr.subset(fr.uv[:, 0] >= 0)
    m = match_sparse(L, R, fl, features_right=fr, max_disparity=20,
                     config=SparseStereoConfig(candidates="points", uniqueness=1.0, refine_radius=0))
    assert len(m) >= 0.8 * len(fr)
    assert np.all(m.disparity == 9)  # integer point-to-point disparities
    m = match_sparse(L, R, fl, features_right=fr, max_disparity=20,
                     config=SparseStereoConfig(candidates="points", uniqueness=1.0))
    assert np.all(np.abs(m.disparity - 9) <= 0.25) and not np.all(m.disparity == 9)  # refined


def test_motorcycle_target(motorcycle):
    left, right, gt = motorcycle
    m = match_sparse(left, right, max_disparity=64)  # library defaults: Shi-Tomasi, 3000 points
    g = gt[m.uv[:, 1].astype(int), m.uv[:, 0].astype(int)]
    ok = np.isfinite(g)
    frac = float(np.mean(np.abs(m.disparity[ok] - g[ok]) <= 1.0))
    assert len(m) >= 1000 and frac >= 0.95, (len(m), frac)
    assert sum(m.rejected.values()) + len(m) == m.n_points


def test_lr_check_and_uniqueness_reject():
    L, R = _shifted_pair(6, seed=8)
    R[:, :] = np.roll(R, 1, axis=0)  # break the rows: fewer clean matches
    loose = match_sparse(L, R, max_disparity=20, config=SparseStereoConfig(uniqueness=1.0, max_cost=64))
    strict = match_sparse(L, R, max_disparity=20, config=SparseStereoConfig(lr_check=True))
    assert len(strict) < len(loose)
    assert strict.rejected["uniqueness"] + strict.rejected["left_right"] + strict.rejected["max_cost"] > 0


def test_bad_inputs():
    L, R = _shifted_pair(3, shape=(30, 40))
    with pytest.raises(InputError, match="same shape"):
        match_sparse(L, R[:, :-1])
    with pytest.raises(InputError, match=r"\(H, W\) or \(H, W, 3\)"):
        match_sparse(np.dstack([L] * 4), np.dstack([R] * 4))
    with pytest.raises(InputError, match="empty"):
        match_sparse(np.zeros((0, 5), np.uint8), np.zeros((0, 5), np.uint8))
    with pytest.raises(InputError, match="min_disparity"):
        match_sparse(L, R, min_disparity=5, max_disparity=5)
    with pytest.raises(InputError, match="min_disparity"):
        match_sparse(L, R, min_disparity=-1, max_disparity=5)
    with pytest.raises(InputError, match="width"):
        match_sparse(L, R, max_disparity=40)
    with pytest.raises(InputError, match="outside"):
        match_sparse(L, R, Features([[50.0, 3.0]], [1.0]), max_disparity=8)
    with pytest.raises(InputError, match="Features"):
        match_sparse(L, R, features_left=np.zeros((3, 2)), max_disparity=8)
    with pytest.raises(InputError, match="SparseStereoConfig"):
        match_sparse(L, R, config=ShiTomasiConfig(), max_disparity=8)
    with pytest.raises(InputError, match="max_corners"):
        match_sparse(L, R, max_disparity=8, max_corners=-1)
    for bad in (dict(census_window=(8, 7)), dict(census_window=(11, 7)), dict(uniqueness=0),
                dict(max_cost=70), dict(subpixel="cubic"), dict(candidates="some"),
                dict(aggregation=-1), dict(lr_tolerance=-1)):
        with pytest.raises(ConfigError):
            SparseStereoConfig(**bad)
    assert len(match_sparse(L, R, Features.empty(), max_disparity=8)) == 0


def test_point_search_equals_reference():
    L, R = _shifted_pair(4, seed=9, shape=(30, 60))
    CL, CR = census_transform(L), census_transform(R)
    rng = np.random.default_rng(10)
    ul = rng.integers(0, 60, 40).astype(np.int64)
    vl = rng.integers(0, 30, 40).astype(np.int64)
    ur = rng.integers(0, 60, 80).astype(np.int64)
    vr = rng.integers(0, 30, 80).astype(np.int64)
    order = np.lexsort((ur, vr))
    ur, vr = ur[order], vr[order]
    rows = np.arange(30)
    rs = np.searchsorted(vr, rows, "left").astype(np.int64)
    re = np.searchsorted(vr, rows, "right").astype(np.int64)
    for row_tol in (0, 1):
        idx, best, second, status = K.point_search(CL, CR, ul, vl, ur, vr, rs, re, 0, 20, 1, row_tol, 1,
                                                   400, 0.9)
        for i in range(40):
            cand = [j for j in range(80) if abs(vr[j] - vl[i]) <= row_tol and 0 <= ul[i] - ur[j] <= 20]
            if not cand:
                assert status[i] == K.REJ_NO_CANDIDATE
                continue
            cost = {j: sum(_popcount(CL[min(max(vl[i] + a, 0), 29), min(max(ul[i] + b, 0), 59)]
                                     ^ CR[min(max(vr[j] + a, 0), 29), min(max(ur[j] + b, 0), 59)])
                           for a in (-1, 0, 1) for b in (-1, 0, 1)) for j in cand}
            b0 = min(cost.values())
            # ties: the candidate on the closest row, then the first in (row, u) order
            bj = min((j for j in cand if cost[j] == b0), key=lambda j: (abs(vr[j] - vl[i]), j))
            assert best[i] == b0
            bd = ul[i] - ur[bj]
            others = [cost[j] for j in cand if abs((ul[i] - ur[j]) - bd) >= 2]
            assert second[i] == (min(others) if others else -1)
            if status[i] == K.ACCEPTED:
                assert idx[i] == bj
        assert (status == K.ACCEPTED).sum() > 3


def test_refine_local_equals_reference():
    L, R = _shifted_pair(6, seed=11, shape=(20, 50))
    CL, CR = census_transform(L), census_transform(R)
    rng = np.random.default_rng(12)
    us = rng.integers(0, 50, 30).astype(np.int64)
    vs = rng.integers(0, 20, 30).astype(np.int64)
    d0 = rng.integers(3, 10, 30).astype(np.int64)
    d0[0] = -1
    out = K.refine_local(CL, CR, us, vs, d0, 2, 0, 12, 1, 0)
    assert np.isnan(out[0])
    for i in range(1, 30):
        ds = [d for d in range(max(0, d0[i] - 2), min(12, d0[i] + 2, us[i]) + 1)]
        if not ds:
            assert np.isnan(out[i])
            continue
        c = {d: _ref_cost(CL, CR, us[i], vs[i], us[i] - d, 1) for d in ds}
        best = min(c.values())
        bd = min((d for d in ds if c[d] == best), key=lambda d: (abs(d - d0[i]), d))
        assert out[i] == bd

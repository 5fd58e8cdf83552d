"""The restructured sweep kernel :func:`sgm_sweep4` equals the plain :func:`sgm_pass`, and the
left-right check of :func:`wta_row` (int32 keys, strided column order) equals a numpy
reference."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.stereo._common import aligned_empty
from stereoslam.stereo._sgm_kernels import (
    _p2_table,
    lr_scratch_len,
    padded_depth,
    sgm_pass,
    sgm_sweep4,
    sweep_state4,
    wta_sum_row,
    wta_summed_row,
)
from stereoslam.stereo._wta_kernels import wta_row


def sums_array(shape, offset_bytes):
    """A uint16 array starting ``offset_bytes`` past a 64-byte boundary: 0 lets the sweep
    store its sums with non-temporal stores, 16 makes it use ordinary ones."""
    n = int(np.prod(shape))
    buf = aligned_empty((n + 32,), np.uint16)
    return buf[offset_bytes // 2 : offset_bytes // 2 + n].reshape(shape)


def sweep4(C, img, P1, P2, adaptive, diagonals, reverse, split, seed=0, offset_bytes=0):
    """Run sgm_sweep4 on ``C`` copied into a padded volume whose padding lanes hold random
    values (they must not leak into the first D lanes of the sums)."""
    H, W, D = C.shape
    Dp = padded_depth(D)
    Cp = np.random.default_rng(seed).integers(0, 256, (H, W, Dp), dtype=np.uint8)
    Cp[:, :, :D] = C
    lut = _p2_table(P1, P2, adaptive)
    S = sums_array(Cp.shape, offset_bytes)
    bufs, mins, hb = sweep_state4(W, Dp)
    scratch = (np.empty((1, W, Dp), np.uint16), np.empty((W, Dp), np.uint16),
               np.empty(W, np.int64), np.empty(W, np.int64))
    disp = np.empty((H, W), np.float32)
    for yi0, yi1 in ((0, split), (split, H)):
        sgm_sweep4(Cp, D, img, lut, P1, diagonals, reverse, yi0, yi1, bufs, mins, hb, S,
                   False, S, 0, 0, 0, -1, disp, *scratch)
    return S[:, :, :D]


@pytest.mark.parametrize("shape", [(1, 1, 3), (1, 9, 5), (6, 1, 4), (5, 11, 16), (9, 14, 33),
                                   (4, 7, 1), (3, 6, 17), (5, 8, 64)])
@pytest.mark.parametrize("diagonals", [False, True])
@pytest.mark.parametrize("reverse", [False, True])
def test_sweep4_equals_plain_pass(shape, diagonals, reverse):
    rng = np.random.default_rng(shape[0] * 100 + shape[1] * 7 + shape[2])
    C = rng.integers(0, 256, shape, dtype=np.uint8)
    img = rng.integers(0, 256, shape[:2], dtype=np.uint8)
    for P1, P2, adaptive in ((10, 250, True), (7, 90, False), (0, 4000, True)):
        want = np.empty(shape, np.uint16)
        sgm_pass(C, img, P1, P2, adaptive, diagonals, reverse, want)
        for offset_bytes in (0, 16):  # non-temporal and ordinary stores of the sums
            got = sweep4(C, img, P1, P2, adaptive, diagonals, reverse, split=shape[0] // 2,
                         offset_bytes=offset_bytes)
            np.testing.assert_array_equal(got, want)
    assert want.max() > 0


def lr_reference(cost, dmin, lr_diff, best):
    """Right WTA by brute force: for xr, argmin over k of cost[xr + dmin + k, k] (first k)."""
    W, D = cost.shape
    keep = np.ones(W, bool)
    for x in range(W):
        b = best[x]
        if b < 0:
            continue
        xr = x - dmin - b
        ks = [k for k in range(D) if 0 <= xr + dmin + k < W]
        vals = [cost[xr + dmin + k, k] for k in ks]
        kr = ks[int(np.argmin(vals))]
        keep[x] = abs(kr - b) <= lr_diff
    return keep


@pytest.mark.parametrize("D", [5, 40, 300])
@pytest.mark.parametrize("dmin", [0, -4, 3])
def test_wta_row_lr_check_equals_reference(D, dmin):
    rng = np.random.default_rng(D + 10 * dmin + 50)
    W = 70
    # few distinct values: many ties, which must go to the smallest k on both sides
    cost = rng.integers(0, 6, (W, D)).astype(np.int32) * 1000
    ref_disp = np.empty(W, np.float32)
    best = np.empty(W, np.int64)
    sr = np.empty(W, np.int64)
    wta_row(cost, dmin, 0, 0, -1, ref_disp, best, sr)
    for lr in (0, 1, 3):
        disp = np.empty(W, np.float32)
        b2 = np.empty(W, np.int64)
        wta_row(cost, dmin, 0, 0, lr, disp, b2, sr)
        keep = lr_reference(cost, dmin, lr, best)
        want = np.where(keep, ref_disp, np.nan).astype(np.float32)
        np.testing.assert_array_equal(disp, want)
        if lr == 0:
            assert np.isnan(disp).any() and np.isfinite(disp).any()


@pytest.mark.parametrize("D", [1, 2, 16, 17, 64, 300])
@pytest.mark.parametrize("dmin", [0, -5, 4])
def test_wta_sum_row_equals_wta_row(D, dmin):
    """The uint16 vector WTA over a + b equals wta_row on the int32 sums, with uniqueness,
    both subpixel modes and the left-right check; ties (few distinct values) included, and
    the padding lanes (random) ignored."""
    rng = np.random.default_rng(D * 7 + dmin + 100)
    W = 41
    Dp = padded_depth(D)
    for levels in (4, 30000):
        a = rng.integers(0, 30000, (W, Dp)).astype(np.uint16)
        b = rng.integers(0, 30000, (W, Dp)).astype(np.uint16)
        if levels == 4:  # many exact ties
            a = (rng.integers(0, 4, (W, Dp)) * 100).astype(np.uint16)
            b[:] = 7
        cost = a[:, :D].astype(np.int32) + b[:, :D].astype(np.int32)
        for uratio, subpix, lr in ((0, 0, -1), (10, 1, 1), (3, 2, 0), (0, 1, 2)):
            want = np.empty(W, np.float32)
            wb = np.empty(W, np.int64)
            wta_row(cost, dmin, uratio, subpix, lr, want, wb, np.empty(W, np.int64))
            got = np.empty(W, np.float32)
            gb = np.empty(W, np.int64)
            wta_sum_row(a, b, D, dmin, uratio, subpix, lr, got, np.empty((W, Dp), np.uint16),
                        gb, np.empty(lr_scratch_len(W, Dp, dmin), np.int64))
            np.testing.assert_array_equal(got, want)
    assert np.isfinite(got).any()


@pytest.mark.parametrize("D", [1, 16, 17, 64, 300])
@pytest.mark.parametrize("dmin", [0, -5, 4])
def test_wta_summed_row_equals_wta_sum_row(D, dmin):
    """The winner search on costs already summed (as the fused sweeps leave them in ``srow``)
    equals wta_sum_row on the two addends, with every option, both borders and ties; the sums
    are not changed."""
    rng = np.random.default_rng(D * 3 + dmin + 7)
    W = 45
    Dp = padded_depth(D)
    for levels in (3, 30000):
        a = (rng.integers(0, levels, (W, Dp)) * (30000 // levels)).astype(np.uint16)
        b = rng.integers(0, 30000, (W, Dp)).astype(np.uint16) if levels > 3 else np.full((W, Dp), 5, np.uint16)
        for uratio, subpix, lr, extrapolate in ((0, 0, -1, False), (10, 1, 1, True), (3, 2, 0, False),
                                               (4, 1, 2, True)):
            want = np.empty(W, np.float32)
            wb = np.empty(W, np.int64)
            wta_sum_row(a, b, D, dmin, uratio, subpix, lr, want, np.empty((W, Dp), np.uint16), wb,
                        np.empty(lr_scratch_len(W, Dp, dmin), np.int64), extrapolate)
            srow = a + b
            keep = srow.copy()
            got = np.empty(W, np.float32)
            gb = np.empty(W, np.int64)
            wta_summed_row(srow, D, dmin, uratio, subpix, lr, got, gb,
                           np.empty(lr_scratch_len(W, Dp, dmin), np.int64), extrapolate)
            np.testing.assert_array_equal(got, want)
            np.testing.assert_array_equal(gb, wb)
            np.testing.assert_array_equal(srow, keep)
    assert np.isfinite(got).any()


@pytest.mark.parametrize("shape", [(1, 1, 1), (3, 9, 5), (5, 11, 16), (4, 23, 33), (2, 70, 64)])
@pytest.mark.parametrize("dmin", [0, -3, 2])
def test_padded_hamming_volume_equals_pixel_cost_volume(shape, dmin):
    """The vector census cost volume (padded to whole chunks) equals the plain Hamming volume
    in its first D lanes and holds the invalid cost in the padding."""
    from stereoslam.features.census import census_transform
    from stereoslam.stereo._block_kernels import pixel_cost_volume_kernel
    from stereoslam.stereo._sgm_kernels import padded_hamming_volume

    H, W, D = shape
    rng = np.random.default_rng(W * 10 + D + dmin)
    CL = census_transform(rng.integers(0, 256, (H, W), dtype=np.uint8), (9, 7))
    CR = census_transform(rng.integers(0, 256, (H, W), dtype=np.uint8), (9, 7))
    want = np.empty(shape, np.uint8)
    pixel_cost_volume_kernel(CL, CR, 1, dmin, D, np.uint8(63), want)
    got = np.empty((H, W, padded_depth(D)), np.uint8)
    padded_hamming_volume(CL, CR, dmin, D, np.uint8(63), got)
    np.testing.assert_array_equal(got[:, :, :D], want)
    assert (got[:, :, D:] == 63).all()
    assert (want < 63).any() == (W > abs(dmin))  # some right pixel exists


@pytest.mark.parametrize("D", [16, 33, 48, 80, 96, 112, 128, 129])
@pytest.mark.parametrize("dmin", [0, -21, 9])
def test_lr_block_window_equals_key_check(D, dmin):
    """The left-right check whose window moves a chunk per 16 left pixels (every chunk count it
    is compiled for, D filling the chunks or not, rows shorter and longer than a block and than
    the window, ties) equals lr_check_row's int32 keys; D = 129 takes the per-pixel window."""
    from stereoslam.stereo._sgm_kernels import lr_check_sum_row, lr_sum_scratch_len
    from stereoslam.stereo._wta_kernels import lr_check_row

    rng = np.random.default_rng(D * 5 + dmin + 300)
    Dp = padded_depth(D)
    rejected = 0
    for W in (3, 16, 37, 130, 301):
        for levels in (2, 60000):
            srow = rng.integers(0, levels, (W, Dp)).astype(np.uint16)
            best = rng.integers(-1, D, W).astype(np.int64)
            for lr in (0, 2):
                want = rng.random(W).astype(np.float32)
                got = want.copy()
                lr_check_row(srow, D, dmin, lr, want, best, np.empty(W, np.int32), np.int32(0x7FFFFFFF), 8)
                lr_check_sum_row(srow, D, dmin, lr, got, best, np.empty(lr_sum_scratch_len(W, Dp), np.uint16))
                np.testing.assert_array_equal(got, want)
                rejected += int(np.isnan(got).sum())
    assert rejected > 0  # the check rejected some winners (not a vacuous equality)


@pytest.mark.parametrize("nvec", [1, 2, 5])
def test_row_argmin3_equals_plain_argmin(nvec):
    """The three-pixel winner search on summed costs (smallest sum, its first k and the
    uniqueness competitor, the smallest sum with |k - best| > 1) equals a plain numpy search
    of each pixel, for full and partial candidate ranges, ties and sums up to 0xFFFE."""
    import numba as nb

    from stereoslam.stereo._sgm_simd_kernels import row_argmin3

    @nb.njit
    def run(srow, klo, khi, out):
        nv = srow.shape[1] // 16
        Dp = srow.shape[1]
        for x0 in range(0, srow.shape[0] - 2, 3):
            o = x0 * Dp
            r0, r1, r2 = row_argmin3(srow, o, o + Dp, o + 2 * Dp, nv, klo, klo, klo, khi, khi, khi)
            out[x0] = r0
            out[x0 + 1] = r1
            out[x0 + 2] = r2

    rng = np.random.default_rng(nvec)
    Dp = 16 * nvec
    W = 30
    checked = 0
    for levels in (3, 20, 0xFFFF):
        srow = rng.integers(0, levels, (W, Dp)).astype(np.uint16)
        for klo, khi in ((0, Dp - 1), (0, Dp - 3), (2, Dp - 1), (Dp // 2, Dp // 2), (1, 3)):
            if khi < klo:
                continue
            out = np.zeros(W, np.int64)
            run(srow, klo, khi, out)
            for x in range(W):
                c = srow[x, klo : khi + 1].astype(np.int64)
                best = int(np.argmin(c))  # the first smallest
                k = np.arange(klo, khi + 1)
                far = np.abs(k - (klo + best)) > 1
                second = int(c[far].min()) if far.any() else 0xFFFF
                want = (klo + best) | (int(c[best]) << 16) | (second << 32)
                assert out[x] == want, (levels, klo, khi, x)
                checked += 1
    assert checked > 0

"""numba kernels of window (block) matching: SAD and census-Hamming costs, box aggregation, WTA.

Cost definition (the tests' reference implements exactly this): with ``clamp`` to the image,

``C(x, y, k) = sum_{|dy|<=ry, |dx|<=rx} c(clamp(x+dx), clamp(y+dy), dmin + k)``,
``c(u, v, d) = |L[v, u] - R[v, clamp(u - d)]|`` (SAD) or ``popcount(CL[v, u] ^ CR[v, clamp(u - d)])``
(census), so window parts beyond the border replicate the border pixel.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from stereoslam.features._census_kernels import popcount64
from stereoslam.stereo._wta_kernels import wta_row


@nb.njit(cache=True)
def reversed_padded_row(rrow, dmin, D, rpad):
    """``rpad[j] = rrow[clamp(W - 1 - (j - O))]`` with ``O = max(0, -dmin)``, so that the right
    pixel of ``(x, k)`` is ``rpad[W - 1 - x + dmin + O + k]``: increasing with ``k``, never out of
    range, border replicated (a layout the k-loops vectorise on)."""
    W = rrow.shape[0]
    O = max(0, -dmin)
    for j in range(rpad.shape[0]):
        rpad[j] = rrow[min(max(W - 1 - (j - O), 0), W - 1)]


@nb.njit(cache=True)
def padded_len(W, dmin, D):
    """Length of the scratch row of :func:`reversed_padded_row`."""
    return W + max(dmin, 0) + D + max(0, -dmin) + 1


@nb.njit(cache=True)
def pixel_cost_row(L, R, y, dmin, D, mode, out, rpad):
    """``out[x, k]`` = pixel cost of row ``y`` at disparity ``dmin + k`` (mode 0 SAD, 1 Hamming),
    with the right column clamped to the image; ``rpad`` scratch of ``padded_len``.

    A plain (not IR-inlined) function indexing whole arrays: per-pixel row views would cost an
    atomic reference count each."""
    W = L.shape[1]
    reversed_padded_row(R[y], dmin, D, rpad)
    O = max(0, -dmin)
    for x in range(W):
        base = W - 1 - x + dmin + O
        # a view from ``base``: indexed from 0, so LLVM knows no negative-index wrap and
        # vectorises the loop (the view's reference count is cheaper than scalar code)
        rs = rpad[base : base + D]
        if mode == 0:
            lv = np.int32(L[y, x])
            for k in range(D):
                out[x, k] = abs(lv - np.int32(rs[k]))
        else:
            lc = L[y, x]
            for k in range(D):
                out[x, k] = popcount64(lc ^ rs[k])


@nb.njit(cache=True, parallel=True)
def block_match_kernel(L, R, mode, dmin, D, rx, ry, uratio, subpix, lr_diff, colsums, aggs,
                       disp, vol, store):
    """Box-aggregated cost + WTA for every row; optionally stores the aggregated volume.

    ``L, R``: (H, W) uint8 (mode 0) or uint64 census codes (mode 1). ``colsums``, ``aggs``
    (nchunks, W, D) integer scratch wide enough for the window sums (uint16 or int32); rows are
    split into ``nchunks`` bands processed in parallel. ``disp`` (H, W) float32 output. ``vol``
    (H, W, D) integer output, written when ``store``.
    """
    H, W = L.shape
    nr = 2 * ry + 1
    nchunks = colsums.shape[0]
    for c in nb.prange(nchunks):
        y0 = c * H // nchunks
        y1 = (c + 1) * H // nchunks
        if y1 <= y0:
            continue
        ring = np.empty((nr, W, D), np.uint8)
        new = np.empty((W, D), np.uint8)
        colsum = colsums[c]
        agg = aggs[c]
        sb = np.empty(W, np.int64)
        sr = np.empty(W, np.int64)
        rpad = np.empty(W + max(dmin, 0) + D + max(0, -dmin) + 1, R.dtype)
        colsum[:] = 0
        for i in range(nr):
            yy = min(max(y0 - ry + i, 0), H - 1)
            pixel_cost_row(L, R, yy, dmin, D, mode, ring[i], rpad)
            for x in range(W):
                for k in range(D):
                    colsum[x, k] += ring[i, x, k]
        for y in range(y0, y1):
            if y > y0:
                slot = (y + ry - (y0 - ry)) % nr
                old = ring[slot]
                pixel_cost_row(L, R, min(y + ry, H - 1), dmin, D, mode, new, rpad)
                for x in range(W):
                    for k in range(D):
                        colsum[x, k] = colsum[x, k] + new[x, k] - old[x, k]
                        old[x, k] = new[x, k]
            # horizontal box with replicated borders
            for k in range(D):
                agg[0, k] = 0
            for dx in range(-rx, rx + 1):
                xx = min(max(dx, 0), W - 1)
                for k in range(D):
                    agg[0, k] += colsum[xx, k]
            for x in range(1, W):
                xa = min(x + rx, W - 1)
                xs = max(x - rx - 1, 0)
                for k in range(D):
                    agg[x, k] = agg[x - 1, k] + colsum[xa, k] - colsum[xs, k]
            if store:
                for x in range(W):
                    for k in range(D):
                        vol[y, x, k] = agg[x, k]
            wta_row(agg, dmin, uratio, subpix, lr_diff, disp[y], sb, sr)


@nb.njit(cache=True, parallel=True)
def pixel_cost_volume_kernel(L, R, mode, dmin, D, invalid_cost, vol):
    """Pixel-wise cost volume (H, W, D) uint8; disparities with ``x - d`` outside the image
    get ``invalid_cost``."""
    H, W = L.shape
    for y in nb.prange(H):
        rpad = np.empty(W + max(dmin, 0) + D + max(0, -dmin) + 1, R.dtype)
        pixel_cost_row(L, R, y, dmin, D, mode, vol[y], rpad)
        for x in range(W):
            k0 = min(D, max(0, x - dmin - (W - 1)))
            k1 = max(k0, min(D, x - dmin + 1))
            for k in range(0, k0):
                vol[y, x, k] = invalid_cost
            for k in range(k1, D):
                vol[y, x, k] = invalid_cost


@nb.njit(cache=True)
def bt_cost_row(lrow, rrow, dmin, D, invalid_cost, out):
    """One row of :func:`bt_cost_volume_kernel` into ``out`` (W, D) uint8."""
    W = lrow.shape[0]
    lmin = np.empty(W, np.int32)
    lmax = np.empty(W, np.int32)
    rmin = np.empty(W, np.int32)
    rmax = np.empty(W, np.int32)
    for x in range(W):
        for side in range(2):
            I = lrow if side == 0 else rrow
            c = 2 * np.int32(I[x])
            a = np.int32(I[max(x - 1, 0)]) + np.int32(I[x])
            b = np.int32(I[min(x + 1, W - 1)]) + np.int32(I[x])
            mn = min(c, min(a, b))
            mx = max(c, max(a, b))
            if side == 0:
                lmin[x] = mn
                lmax[x] = mx
            else:
                rmin[x] = mn
                rmax[x] = mx
    for x in range(W):
        il = 2 * np.int32(lrow[x])
        k0 = min(D, max(0, x - dmin - (W - 1)))
        k1 = max(k0, min(D, x - dmin + 1))
        for k in range(0, k0):
            out[x, k] = invalid_cost
        for k in range(k0, k1):
            xr = x - dmin - k
            ir = 2 * np.int32(rrow[xr])
            d1 = max(0, max(il - rmax[xr], rmin[xr] - il))
            d2 = max(0, max(ir - lmax[x], lmin[x] - ir))
            out[x, k] = min(d1, d2) // 2
        for k in range(k1, D):
            out[x, k] = invalid_cost


@nb.njit(cache=True, parallel=True)
def bt_cost_volume_kernel(L, R, dmin, D, invalid_cost, vol):
    """Birchfield-Tomasi sampling-insensitive dissimilarity, pixel-wise, in half grey levels
    halved back: ``vol = floor(dBT2 / 2)`` where ``dBT2`` is the dissimilarity of the
    doubled intensities (the half-pixel interpolants are then exact integers)."""
    H, W = L.shape
    for y in nb.prange(H):
        bt_cost_row(L[y], R[y], dmin, D, invalid_cost, vol[y])

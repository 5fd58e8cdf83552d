"""numba winner-take-all over one row of matching costs (shared by block matching and SGM).

Arg-minima take the smallest cost and, among equal costs, the smallest ``k`` (smallest
disparity): for ``D <= 256`` as the minimum of packed int32 keys ``cost << 8 | k`` (a loop that
vectorises), else the minimum first and then its first index.
"""

from __future__ import annotations

import numba as nb
import numpy as np

KEY_SHIFT = 16
KEY_MASK = (1 << KEY_SHIFT) - 1
KEY_MAX = np.int64(1) << 62
_NONE = np.int64(1) << 62
#: column stride of the left-right check's update order (see :func:`wta_row`)
LR_STRIDE = 16


@nb.njit(cache=True)
def wta_row(cost, dmin, uratio, subpix, lr_diff, disp_row, scratch_best, scratch_right, extrapolate=False):
    """Winner-take-all for one image row.

    Parameters
    ----------
    cost : (W, D) int array; costs < 2**23 (packed into int32 keys when D <= 256)
        Cost of disparity ``dmin + k`` at ``[x, k]``.
    dmin : int
    uratio : int
        Uniqueness ratio 0..99 (0 = off): reject when a ``k`` with ``|k - best| > 1`` has
        ``cost * (100 - uratio) < best_cost * 100``.
    subpix : int
        0 none, 1 parabola, 2 equiangular (only where ``best -+ 1`` are both possible).
    lr_diff : int
        < 0: no check. Else the left-right check from the cost volume: the right disparity
        ``argmin_k cost[xr + dmin + k, k]`` at ``xr = x - d`` must be within ``lr_diff``.
    disp_row : (W,) float32, output (NaN invalid)
    scratch_best, scratch_right : (W,) int64 scratch
    extrapolate : bool
        Pixels with at least one possible match search all ``D`` disparities, also those
        whose match lies outside the right image (SGM's ``border="extrapolate"``); the
        left-right check keeps those winners.
    """
    W, D = cost.shape
    for x in range(W):
        klo = max(0, x - (W - 1) - dmin)
        khi = min(D - 1, x - dmin)
        if extrapolate and klo <= khi:
            klo = 0
            khi = D - 1
        if klo > khi:
            disp_row[x] = np.nan
            scratch_best[x] = -1
            continue
        # one view of the candidates, indexed from 0 (signed indices would keep LLVM from
        # vectorising, as numba wraps negative ones; the view's reference count is cheaper)
        cs = cost[x, klo : khi + 1]
        n = khi - klo + 1
        if D <= 256:
            # packed int32 keys (cost << 8 | i): one vectorised min gives cost and first index
            # (each result truncated back to int32, so numba's int64 promotion does not halve
            # the SIMD lanes; exact for costs < 2**23)
            key = np.int32(0x7FFFFFFF)
            for i in range(n):
                kk = np.int32((np.int32(cs[i]) << 8) | i)
                key = key if key < kk else kk
            bi = np.int64(key & 0xFF)
        else:
            m = cs[0]
            for i in range(1, n):
                v = cs[i]
                m = m if m < v else v
            bi = 0
            while cs[bi] != m:
                bi += 1
        best = klo + bi
        cb = cs[bi]
        scratch_best[x] = best
        if uratio > 0:
            # second best over |k - best| >= 2: minima over [klo, best - 2] and [best + 2, khi]
            if D <= 256:
                # one masked loop (vectorises) instead of two short ones; costs < 2**23, so
                # the int32 sentinel means "no candidate"
                s32 = np.int32(0x7FFFFFFF)
                for i in range(n):
                    v = np.int32(cs[i])
                    v = v if (i + 1 < bi or i > bi + 1) else np.int32(0x7FFFFFFF)
                    s32 = s32 if s32 < v else v
                second = _NONE if s32 == np.int32(0x7FFFFFFF) else np.int64(s32)
            else:
                second = _NONE
                if bi >= 2:
                    s1 = cs[0]
                    for i in range(1, bi - 1):
                        v = cs[i]
                        s1 = s1 if s1 < v else v
                    second = np.int64(s1)
                if bi + 2 < n:
                    s2 = cs[bi + 2]
                    for i in range(bi + 3, n):
                        v = cs[i]
                        s2 = s2 if s2 < v else v
                    second = min(second, np.int64(s2))
            if second != _NONE and second * (100 - uratio) < np.int64(cb) * 100:
                disp_row[x] = np.nan
                scratch_best[x] = -1
                continue
        d = np.float32(dmin + best)
        if subpix != 0 and best > klo and best < khi:
            d = refine_subpixel(d, cost[x, best - 1], cb, cost[x, best + 1], subpix)
        disp_row[x] = d
    if lr_diff >= 0:
        # right-referenced WTA from the same costs (x = xr + dmin + k): minimum of packed keys
        # (cost, k) along each diagonal, so ties again go to the smallest k
        if D <= 256:
            # int32 keys (cost << 8 | k, exact for costs < 2**23) in the int64 scratch's
            # memory: twice the SIMD lanes of int64 keys
            lr_check_row(cost, D, dmin, lr_diff, disp_row, scratch_best,
                         scratch_right.view(np.int32), np.int32(0x7FFFFFFF), 8)
        else:
            lr_check_row(cost, D, dmin, lr_diff, disp_row, scratch_best, scratch_right, KEY_MAX,
                         KEY_SHIFT)


@nb.njit(cache=True, inline="always")
def refine_subpixel(d, c_minus, c0, c_plus, subpix):
    """``d`` (float32) moved by the subpixel offset of the costs at ``d - 1, d, d + 1``:
    ``subpix`` 1 parabola, 2 equiangular; clamped to +-0.5, unchanged without a minimum."""
    cm = np.float64(c_minus)
    c = np.float64(c0)
    cp = np.float64(c_plus)
    if subpix == 1:
        den = 2.0 * (cm - 2.0 * c + cp)
    else:
        den = 2.0 * (max(cm, cp) - c)
    if den > 0:
        off = (cm - cp) / den
        off = min(0.5, max(-0.5, off))
        return np.float32(d + off)
    return d


@nb.njit(cache=True)
def lr_check_row(cost, D, dmin, lr_diff, disp_row, best, rev, top, shift):
    """Left-right check of :func:`wta_row`: invalidate ``disp_row[x]`` where the right
    disparity at ``xr = x - dmin - best[x]`` differs from ``best[x]`` by more than ``lr_diff``.
    The costs are the first ``D`` columns of ``cost`` (W, >= D) (a whole array, not a view of
    them: a sliced view's strided layout keeps the loops from vectorising).

    ``rev[W - 1 - xr]`` = minimum over k of the key ``cost[xr + dmin + k, k] << shift | k``
    (``top`` where there is none): the right-referenced WTA of :func:`wta_row`'s left-right
    check. ``rev`` int64, or int32 (then keys are truncated to int32: exact for
    ``cost < 2**23`` and ``shift = 8``, and every operation stays in int32 lanes).

    The minima are kept in reversed order so that for one x the keys of k = klo..khi update
    consecutive increasing slots (a loop without dependencies that vectorises). Columns go in
    the order 0, 16, 32, ..., 1, 17, ...: the segments of x and x + 1 overlap shifted by one
    slot, so in plain order each x would wait for the previous x's stores (a load that spans
    two stores cannot be forwarded); x and x + 16 are shifted by whole vectors. The minima do
    not depend on the order (the keys hold k).
    """
    W = cost.shape[0]
    is32 = rev.itemsize == 4
    for j in range(W):
        rev[j] = top
    for x0 in range(LR_STRIDE):
        for x in range(x0, W, LR_STRIDE):
            klo = max(0, x - (W - 1) - dmin)
            khi = min(D - 1, x - dmin)
            if klo > khi:
                continue
            # slices indexed from 0: with a signed ``j0 + k`` numba's negative-index wrap
            # keeps LLVM from vectorising (4x slower, even counting the views' refcounts)
            j0 = W - 1 - x + dmin + klo
            seg = rev[j0 : j0 + khi - klo + 1]
            cs = cost[x, klo : khi + 1]
            if is32:
                for i in range(khi - klo + 1):
                    kk = np.int32((np.int32(cs[i]) << 8) | np.int32(klo + i))
                    r = seg[i]
                    seg[i] = r if r < kk else kk
            else:
                for i in range(khi - klo + 1):
                    kk = (np.int64(cs[i]) << shift) | (klo + i)
                    r = seg[i]
                    seg[i] = r if r < kk else kk
    mask = (1 << shift) - 1
    for x in range(W):
        b = best[x]
        xr = x - dmin - b
        if b < 0 or xr < 0 or xr > W - 1:  # no pixel, or a match outside the right image
            continue
        kr = rev[W - 1 - xr] & mask
        if abs(kr - b) > lr_diff:
            disp_row[x] = np.nan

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


@nb.njit(cache=True)
def wta_row(cost, dmin, uratio, subpix, lr_diff, disp_row, scratch_best, scratch_right):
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
    """
    W, D = cost.shape
    for x in range(W):
        klo = max(0, x - (W - 1) - dmin)
        khi = min(D - 1, x - dmin)
        if klo > khi:
            disp_row[x] = np.nan
            scratch_best[x] = -1
            continue
        c = cost[x]
        if D <= 256:
            # packed keys (cost << 8 | k) in int32: one vectorised min gives cost and index
            key = np.int32(0x7FFFFFFF)
            for k in range(klo, khi + 1):
                kk = (np.int32(c[k]) << np.int32(8)) | np.int32(k)
                key = key if key < kk else kk
            best = np.int64(key & 0xFF)
            cb = c[best]
        else:
            cb = c[klo]
            for k in range(klo + 1, khi + 1):
                cb = min(cb, c[k])
            best = klo
            while c[best] != cb:
                best += 1
        scratch_best[x] = best
        if uratio > 0:
            second = cb
            has = False
            hi1 = max(klo, best - 1)
            lo2 = min(best + 2, khi + 1)
            if hi1 > klo or lo2 <= khi:
                has = True
                second = c[klo] if hi1 > klo else c[lo2]
                for k in range(klo, hi1):
                    second = min(second, c[k])
                for k in range(lo2, khi + 1):
                    second = min(second, c[k])
            if has and np.int64(second) * (100 - uratio) < np.int64(cb) * 100:
                disp_row[x] = np.nan
                scratch_best[x] = -1
                continue
        d = np.float32(dmin + best)
        if subpix != 0 and best > klo and best < khi:
            cm = np.float64(c[best - 1])
            c0 = np.float64(cb)
            cp = np.float64(c[best + 1])
            if subpix == 1:
                den = 2.0 * (cm - 2.0 * c0 + cp)
            else:
                den = 2.0 * (max(cm, cp) - c0)
            if den > 0:
                off = (cm - cp) / den
                off = min(0.5, max(-0.5, off))
                d = np.float32(d + off)
        disp_row[x] = d
    if lr_diff >= 0:
        # right-referenced WTA from the same costs (x = xr + dmin + k): minimum of packed keys
        # (cost, k) along each diagonal, so ties again go to the smallest k
        shift = 8 if D <= 256 else KEY_SHIFT
        for xr in range(W):
            scratch_right[xr] = KEY_MAX
        for x in range(W):
            klo = max(0, x - (W - 1) - dmin)
            khi = min(D - 1, x - dmin)
            c = cost[x]
            base = x - dmin
            for k in range(klo, khi + 1):
                kk = (np.int64(c[k]) << shift) | k
                r = scratch_right[base - k]
                scratch_right[base - k] = r if r < kk else kk
        mask = (1 << shift) - 1
        for x in range(W):
            b = scratch_best[x]
            if b < 0:
                continue
            kr = scratch_right[x - dmin - b] & mask
            if abs(kr - b) > lr_diff:
                disp_row[x] = np.nan

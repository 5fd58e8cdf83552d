"""numba kernels of variable-window (Shirai-style) correlation.

For each disparity index ``k`` the absolute-difference image
``A_k(x, y) = |L(x, y) - R(clamp(x - dmin - k), y)|`` is summed in an integral volume
``II[y, x, k]`` (int32 while the image sum fits, else int64) so that a window of any size
costs four reads.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, parallel=True)
def integral_volume(L, R, dmin, D, II):
    """``II[y+1, x+1, k] = sum_{y' <= y, x' <= x} A_k(x', y')``; row and column 0 are 0."""
    H, W = L.shape
    for y in nb.prange(H + 1):
        for k in range(D):
            II[y, 0, k] = 0
        if y == 0:
            for x in range(W + 1):
                for k in range(D):
                    II[0, x, k] = 0
            continue
        for x in range(W):
            for k in range(D):
                xr = min(max(x - dmin - k, 0), W - 1)
                II[y, x + 1, k] = II[y, x, k] + abs(np.int64(L[y - 1, x]) - np.int64(R[y - 1, xr]))
    for y in range(1, H + 1):
        for x in range(1, W + 1):
            for k in range(D):
                II[y, x, k] += II[y - 1, x, k]


@nb.njit(cache=True, parallel=True)
def shirai_kernel(II, dmin, radii, ratio, max_mean, subpix, disp, used_radius):
    """Grow the window through ``radii`` until the match is unambiguous.

    At radius ``r`` the window is ``[x-r, x+r] x [y-r, y+r]`` clipped to the image; ``S_k`` is
    its sum, ``best = min_k S_k`` over the possible disparities (``0 <= x - d <= W - 1``).
    Unambiguous: every ``k`` with ``S_k <= best * (1 + ratio)`` lies within +-1 of the arg-min
    (smallest ``k`` among ties), and ``best / area <= max_mean``. Pixels that never become
    unambiguous are NaN (``used_radius`` = -1).
    """
    Hp, Wp, D = II.shape
    H = Hp - 1
    W = Wp - 1
    for y in nb.prange(H):
        S = np.empty(D, np.int64)
        for x in range(W):
            klo = max(0, x - (W - 1) - dmin)
            khi = min(D - 1, x - dmin)
            disp[y, x] = np.nan
            used_radius[y, x] = -1
            if klo > khi:
                continue
            for r in radii:
                y0 = max(y - r, 0)
                y1 = min(y + r, H - 1) + 1
                x0 = max(x - r, 0)
                x1 = min(x + r, W - 1) + 1
                area = (y1 - y0) * (x1 - x0)
                best = -1
                cb = np.int64(0)
                for k in range(klo, khi + 1):
                    s = (np.int64(II[y1, x1, k]) - np.int64(II[y0, x1, k]) - np.int64(II[y1, x0, k])
                         + np.int64(II[y0, x0, k]))
                    S[k] = s
                    if best < 0 or s < cb:
                        cb = s
                        best = k
                if cb > max_mean * area:
                    continue
                lim = cb * (1.0 + ratio)
                ok = True
                for k in range(klo, khi + 1):
                    if (k < best - 1 or k > best + 1) and S[k] <= lim:
                        ok = False
                        break
                if not ok:
                    continue
                d = np.float32(dmin + best)
                if subpix != 0 and best > klo and best < khi:
                    cm = np.float64(S[best - 1])
                    c0 = np.float64(cb)
                    cp = np.float64(S[best + 1])
                    den = 2.0 * (cm - 2.0 * c0 + cp) if subpix == 1 else 2.0 * (max(cm, cp) - c0)
                    if den > 0:
                        d = np.float32(d + min(0.5, max(-0.5, (cm - cp) / den)))
                disp[y, x] = d
                used_radius[y, x] = r
                break

"""numba kernels of maximum-likelihood scanline DP (Cox et al. 1996) as Kalomiros and
Lygouras build it in hardware.

Grid of one scanline pair with ``N`` pixels: ``C(i, j)``, ``i`` left and ``j`` right pixels
consumed (1-based pixels), ``C(0, 0) = 0``. Only the band of ``D`` states ``d = i - j`` in
``0..D-1`` along the diagonal is evaluated (as in Kalomiros and Lygouras's hardware). State ``(i, d)``:

``C(i, d) = min{ C(i-1, d) + s(i, i-d),    tag 0  (match of left i and right j = i - d)
               C(i-1, d-1) + occl,         tag +1 (left pixel i unmatched; d grows)
               C(i, d+1) + occl }          tag -1 (right pixel j unmatched; d shrinks)``

Ties go to the first line (match), then +1, then -1. States with ``j < 0`` are unreachable
(cost "infinite", tag 0). Backtracking starts at ``(N, d = 0)`` and follows the tags: a 0 gives
left pixel i disparity d and steps to ``i - 1``; +1 marks left pixel i occluded (NaN), steps to
``i - 1`` and lowers d; -1 stays on pixel i and raises d (a right pixel is skipped), i.e. it
climbs the tag column of pixel i by the change of disparity.
"""

from __future__ import annotations

import numba as nb
import numpy as np

INF = np.int64(1) << 60


@nb.njit(cache=True, inline="always")
def mldp_row(l, r, D, lut, occ, tags, c_prev, c_cur, disp):
    """DP + backtracking of one scanline.

    Parameters
    ----------
    l, r : (N,) uint8 scanlines
    D : int, number of states
    lut : (256,) int64 match cost of ``|l - r|``
    occ : int64 occlusion cost
    tags : (N, D) int8 output, ``tags[i-1, d]`` of state (i, d)
    c_prev, c_cur : (D + 2,) int64 scratch
    disp : (N,) float32 output (offset 0 disparities; NaN = occluded)
    """
    N = l.shape[0]
    # c_prev / c_cur hold C(i-1, d) / C(i, d) at index d + 1; index 0 and D + 1 are INF pads
    for d in range(D + 2):
        c_prev[d] = INF
        c_cur[d] = INF
    c_prev[1] = 0
    for i in range(1, N + 1):
        li = np.int64(l[i - 1])
        for d in range(D - 1, -1, -1):
            j = i - d
            if j < 0:
                c_cur[d + 1] = INF
                tags[i - 1, d] = 0
                continue
            # unreachable predecessors hold INF (or INF plus costs), which never wins against a
            # finite value, so the candidates need no validity tests beyond j >= 1
            jr = j - 1 if j >= 1 else 0
            best = c_prev[d + 1] + lut[abs(li - np.int64(r[jr]))]
            best = best if j >= 1 else INF
            tag = 0
            v = c_prev[d] + occ
            if v < best:
                best = v
                tag = 1
            v = c_cur[d + 2] + occ
            if j >= 1 and v < best:
                best = v
                tag = -1
            c_cur[d + 1] = best
            tags[i - 1, d] = tag
        for d in range(1, D + 1):
            c_prev[d] = c_cur[d]
    # backtrack from (N, 0)
    i = N
    d = 0
    while i >= 1:
        t = tags[i - 1, d]
        if t == 0:
            disp[i - 1] = d
            i -= 1
        elif t == 1:
            disp[i - 1] = np.nan
            i -= 1
            d -= 1
        else:
            d += 1
    return c_prev[1]


@nb.njit(cache=True, parallel=True)
def mldp_image(L, R, D, lut, occ, disp):
    """ML-DP of every row (rows in parallel), tags kept per row only."""
    H, N = L.shape
    for y in nb.prange(H):
        tags = np.empty((N, D), np.int8)
        c0 = np.empty(D + 2, np.int64)
        c1 = np.empty(D + 2, np.int64)
        mldp_row(L[y], R[y], D, lut, occ, tags, c0, c1, disp[y])


@nb.njit(cache=True, parallel=True)
def mldp_image_tags(L, R, D, lut, occ, tags, disp, total):
    """ML-DP of every row, keeping the tag RAM ``tags (H, N, D)`` and the final costs."""
    H, N = L.shape
    for y in nb.prange(H):
        c0 = np.empty(D + 2, np.int64)
        c1 = np.empty(D + 2, np.int64)
        total[y] = mldp_row(L[y], R[y], D, lut, occ, tags[y], c0, c1, disp[y])

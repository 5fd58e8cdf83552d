"""A fast NaN-aware 5x5 median of a disparity map: one selection network per row of pixels.

Same results as :func:`stereoslam.stereo._post_kernels.median_kernel` with ``r = 2`` (the lower
middle of the valid values of the window, the window clipped at the borders, invalid pixels
stay NaN), by the trick of its 3x3 sibling ``median3_kernel``: with ``m`` invalid values in
the window (outside the image counts as invalid), ``ceil(m / 2)`` of them become -inf and
``floor(m / 2)`` +inf, so that the wanted value, index ``(n - 1) // 2`` of the ``n = 25 - m``
valid ones, is index 12 of all 25. Every pixel then goes through the same branch-free network:
the comparators of Batcher's merge-exchange sort of 25 inputs (Knuth, TAOCP vol. 3, 5.2.2,
Algorithm M) that the middle output depends on (:func:`median25_network`, 113 of 138), unrolled
on 25 scalars, so that the loop over a row's pixels vectorises.
"""

from __future__ import annotations

import numba as nb
import numpy as np


def _merge_exchange(n: int) -> list[tuple[int, int]]:
    """Batcher's merge-exchange sorting network of ``n`` inputs, comparators ``(i, j)``, ``i < j``
    (after each, ``v[i] <= v[j]``), in order (Knuth's Algorithm M)."""
    out = []
    t = max(1, (n - 1).bit_length())
    p = 1 << (t - 1)
    while p > 0:
        q, r, d = 1 << (t - 1), 0, p
        while True:
            for i in range(n - d):
                if i & p == r:
                    out.append((i, i + d))
            if q == p:
                break
            d, q, r = q - p, q >> 1, p
        p >>= 1
    return out


def median25_network() -> np.ndarray:
    """The comparators of :func:`_merge_exchange` (25 inputs) that output 12 depends on.

    Returns
    -------
    (K, 2) int64
        ``(i, j)`` pairs in order: ``v[i], v[j] = min, max``.
    """
    net = _merge_exchange(25)
    need = {12}
    keep = []
    for i, j in reversed(net):
        if i in need or j in need:
            keep.append((i, j))
            need |= {i, j}
    return np.array(keep[::-1], np.int64).reshape(-1, 2)


NETWORK = median25_network()


@nb.njit(cache=True, inline="always")
def _fill(v, odd):
    """``v`` if finite; else -inf for the 1st, 3rd, ... invalid value of a window and +inf for
    the 2nd, 4th, ... (``odd``: an odd number came before). Returns (value, new odd)."""
    inf = np.float32(np.inf)
    bad = not (abs(v) < inf)
    return ((inf if odd else -inf) if bad else v), odd != bad


@nb.njit(cache=True, inline="always")
def _select12(v0, v1, v2, v3, v4, v5, v6, v7, v8, v9, v10, v11, v12,
              v13, v14, v15, v16, v17, v18, v19, v20, v21, v22, v23, v24):
    """Value 12 of the 25 inputs sorted: the comparators of :func:`median25_network`, unrolled
    (a test checks that they are the same list)."""
    v0, v16 = min(v0, v16), max(v0, v16)
    v1, v17 = min(v1, v17), max(v1, v17)
    v2, v18 = min(v2, v18), max(v2, v18)
    v3, v19 = min(v3, v19), max(v3, v19)
    v4, v20 = min(v4, v20), max(v4, v20)
    v5, v21 = min(v5, v21), max(v5, v21)
    v6, v22 = min(v6, v22), max(v6, v22)
    v7, v23 = min(v7, v23), max(v7, v23)
    v8, v24 = min(v8, v24), max(v8, v24)
    v0, v8 = min(v0, v8), max(v0, v8)
    v1, v9 = min(v1, v9), max(v1, v9)
    v2, v10 = min(v2, v10), max(v2, v10)
    v3, v11 = min(v3, v11), max(v3, v11)
    v4, v12 = min(v4, v12), max(v4, v12)
    v5, v13 = min(v5, v13), max(v5, v13)
    v6, v14 = min(v6, v14), max(v6, v14)
    v7, v15 = min(v7, v15), max(v7, v15)
    v16, v24 = min(v16, v24), max(v16, v24)
    v8, v16 = min(v8, v16), max(v8, v16)
    v9, v17 = min(v9, v17), max(v9, v17)
    v10, v18 = min(v10, v18), max(v10, v18)
    v11, v19 = min(v11, v19), max(v11, v19)
    v12, v20 = min(v12, v20), max(v12, v20)
    v13, v21 = min(v13, v21), max(v13, v21)
    v14, v22 = min(v14, v22), max(v14, v22)
    v15, v23 = min(v15, v23), max(v15, v23)
    v0, v4 = min(v0, v4), max(v0, v4)
    v1, v5 = min(v1, v5), max(v1, v5)
    v2, v6 = min(v2, v6), max(v2, v6)
    v3, v7 = min(v3, v7), max(v3, v7)
    v8, v12 = min(v8, v12), max(v8, v12)
    v9, v13 = min(v9, v13), max(v9, v13)
    v10, v14 = min(v10, v14), max(v10, v14)
    v11, v15 = min(v11, v15), max(v11, v15)
    v16, v20 = min(v16, v20), max(v16, v20)
    v17, v21 = min(v17, v21), max(v17, v21)
    v18, v22 = min(v18, v22), max(v18, v22)
    v19, v23 = min(v19, v23), max(v19, v23)
    v4, v16 = min(v4, v16), max(v4, v16)
    v5, v17 = min(v5, v17), max(v5, v17)
    v6, v18 = min(v6, v18), max(v6, v18)
    v7, v19 = min(v7, v19), max(v7, v19)
    v12, v24 = min(v12, v24), max(v12, v24)
    v4, v8 = min(v4, v8), max(v4, v8)
    v5, v9 = min(v5, v9), max(v5, v9)
    v6, v10 = min(v6, v10), max(v6, v10)
    v7, v11 = min(v7, v11), max(v7, v11)
    v12, v16 = min(v12, v16), max(v12, v16)
    v13, v17 = min(v13, v17), max(v13, v17)
    v14, v18 = min(v14, v18), max(v14, v18)
    v15, v19 = min(v15, v19), max(v15, v19)
    v20, v24 = min(v20, v24), max(v20, v24)
    v0, v2 = min(v0, v2), max(v0, v2)
    v1, v3 = min(v1, v3), max(v1, v3)
    v4, v6 = min(v4, v6), max(v4, v6)
    v5, v7 = min(v5, v7), max(v5, v7)
    v8, v10 = min(v8, v10), max(v8, v10)
    v9, v11 = min(v9, v11), max(v9, v11)
    v12, v14 = min(v12, v14), max(v12, v14)
    v13, v15 = min(v13, v15), max(v13, v15)
    v16, v18 = min(v16, v18), max(v16, v18)
    v17, v19 = min(v17, v19), max(v17, v19)
    v20, v22 = min(v20, v22), max(v20, v22)
    v21, v23 = min(v21, v23), max(v21, v23)
    v2, v16 = min(v2, v16), max(v2, v16)
    v3, v17 = min(v3, v17), max(v3, v17)
    v6, v20 = min(v6, v20), max(v6, v20)
    v7, v21 = min(v7, v21), max(v7, v21)
    v10, v24 = min(v10, v24), max(v10, v24)
    v2, v8 = min(v2, v8), max(v2, v8)
    v3, v9 = min(v3, v9), max(v3, v9)
    v6, v12 = min(v6, v12), max(v6, v12)
    v7, v13 = min(v7, v13), max(v7, v13)
    v10, v16 = min(v10, v16), max(v10, v16)
    v11, v17 = min(v11, v17), max(v11, v17)
    v14, v20 = min(v14, v20), max(v14, v20)
    v15, v21 = min(v15, v21), max(v15, v21)
    v18, v24 = min(v18, v24), max(v18, v24)
    v2, v4 = min(v2, v4), max(v2, v4)
    v3, v5 = min(v3, v5), max(v3, v5)
    v6, v8 = min(v6, v8), max(v6, v8)
    v7, v9 = min(v7, v9), max(v7, v9)
    v10, v12 = min(v10, v12), max(v10, v12)
    v11, v13 = min(v11, v13), max(v11, v13)
    v14, v16 = min(v14, v16), max(v14, v16)
    v15, v17 = min(v15, v17), max(v15, v17)
    v18, v20 = min(v18, v20), max(v18, v20)
    v19, v21 = min(v19, v21), max(v19, v21)
    v22, v24 = min(v22, v24), max(v22, v24)
    v0, v1 = min(v0, v1), max(v0, v1)
    v2, v3 = min(v2, v3), max(v2, v3)
    v4, v5 = min(v4, v5), max(v4, v5)
    v6, v7 = min(v6, v7), max(v6, v7)
    v8, v9 = min(v8, v9), max(v8, v9)
    v10, v11 = min(v10, v11), max(v10, v11)
    v12, v13 = min(v12, v13), max(v12, v13)
    v14, v15 = min(v14, v15), max(v14, v15)
    v16, v17 = min(v16, v17), max(v16, v17)
    v18, v19 = min(v18, v19), max(v18, v19)
    v20, v21 = min(v20, v21), max(v20, v21)
    v22, v23 = min(v22, v23), max(v22, v23)
    v1, v16 = min(v1, v16), max(v1, v16)
    v3, v18 = min(v3, v18), max(v3, v18)
    v5, v20 = min(v5, v20), max(v5, v20)
    v7, v22 = min(v7, v22), max(v7, v22)
    v9, v24 = min(v9, v24), max(v9, v24)
    v5, v12 = min(v5, v12), max(v5, v12)
    v7, v14 = min(v7, v14), max(v7, v14)
    v9, v16 = min(v9, v16), max(v9, v16)
    v11, v18 = min(v11, v18), max(v11, v18)
    v9, v12 = min(v9, v12), max(v9, v12)
    v11, v14 = min(v11, v14), max(v11, v14)
    v11, v12 = min(v11, v12), max(v11, v12)
    return v12


@nb.njit(cache=True, parallel=True)
def median5_kernel(disp, out):
    """5x5 NaN-aware median (see the module) of ``disp`` into ``out``, (H, W) float32."""
    H, W = disp.shape
    inf = np.float32(np.inf)
    for y in nb.prange(H):
        pad = np.empty((5, W + 4), np.float32)
        for i in range(5):
            yy = y - 2 + i
            for x in range(W + 4):
                pad[i, x] = np.nan
            if 0 <= yy < H:
                for x in range(W):
                    pad[i, x + 2] = disp[yy, x]
        r0 = pad[0]
        r1 = pad[1]
        r2 = pad[2]
        r3 = pad[3]
        r4 = pad[4]
        o = out[y]
        for x in range(W):
            odd = False
            v0, odd = _fill(r0[x + 0], odd)
            v1, odd = _fill(r0[x + 1], odd)
            v2, odd = _fill(r0[x + 2], odd)
            v3, odd = _fill(r0[x + 3], odd)
            v4, odd = _fill(r0[x + 4], odd)
            v5, odd = _fill(r1[x + 0], odd)
            v6, odd = _fill(r1[x + 1], odd)
            v7, odd = _fill(r1[x + 2], odd)
            v8, odd = _fill(r1[x + 3], odd)
            v9, odd = _fill(r1[x + 4], odd)
            v10, odd = _fill(r2[x + 0], odd)
            v11, odd = _fill(r2[x + 1], odd)
            v12, odd = _fill(r2[x + 2], odd)
            v13, odd = _fill(r2[x + 3], odd)
            v14, odd = _fill(r2[x + 4], odd)
            v15, odd = _fill(r3[x + 0], odd)
            v16, odd = _fill(r3[x + 1], odd)
            v17, odd = _fill(r3[x + 2], odd)
            v18, odd = _fill(r3[x + 3], odd)
            v19, odd = _fill(r3[x + 4], odd)
            v20, odd = _fill(r4[x + 0], odd)
            v21, odd = _fill(r4[x + 1], odd)
            v22, odd = _fill(r4[x + 2], odd)
            v23, odd = _fill(r4[x + 3], odd)
            v24, odd = _fill(r4[x + 4], odd)
            m = _select12(v0, v1, v2, v3, v4, v5, v6, v7, v8, v9, v10, v11, v12,
                          v13, v14, v15, v16, v17, v18, v19, v20, v21, v22, v23, v24)
            o[x] = m if abs(r2[x + 2]) < inf else np.float32(np.nan)


def median5(disp: np.ndarray) -> np.ndarray:
    """:func:`median5_kernel` on a (H, W) float array.

    Returns
    -------
    (H, W) float32
    """
    d = np.ascontiguousarray(disp, np.float32)
    out = np.empty_like(d)
    median5_kernel(d, out)
    return out


def median5_reference(disp: np.ndarray) -> np.ndarray:
    """The 5x5 NaN-aware median in plain Python (tests only): the lower middle of the sorted
    finite values of each clipped window; non-finite pixels give NaN.

    Returns
    -------
    (H, W) float32
    """
    d = np.asarray(disp, np.float32)
    H, W = d.shape
    out = np.full((H, W), np.nan, np.float32)
    for y in range(H):
        for x in range(W):
            if not np.isfinite(d[y, x]):
                continue
            win = d[max(0, y - 2):y + 3, max(0, x - 2):x + 3].ravel()
            v = np.sort(win[np.isfinite(win)])
            out[y, x] = v[(len(v) - 1) // 2]
    return out

"""A fast NaN-aware 5x5 median of a disparity map: one selection network per row of pixels.

Same results as :func:`stereoslam.stereo._post_kernels.median_kernel` with ``r = 2`` (the lower
middle of the valid values of the window, the window clipped at the borders, invalid pixels
stay NaN), by the trick of its 3x3 sibling ``median3_kernel``: with ``m`` invalid values in
the window (outside the image counts as invalid), ``ceil(m / 2)`` of them become -inf and
``floor(m / 2)`` +inf, so that the wanted value, index ``(n - 1) // 2`` of the ``n = 25 - m``
valid ones, is index 12 of all 25. Every pixel then goes through the same branch-free network,
unrolled on 25 scalars, so that the loop over a row's pixels vectorises: N. Devillard's
``opt_med25`` ("Fast median search: an ANSI C implementation", 1998; 99 comparators, 174
minima and maxima where a comparator's other output is not used, :func:`median25_network`)
in place of the comparators of Batcher's merge-exchange sort of 25 inputs (Knuth, TAOCP vol.
3, 5.2.2, Algorithm M) that the middle output depends on (113, 202 minima and maxima):
0.85x the time of the median over the 11 real scenes' default SGM maps (an AVX2 EPYC, two
threads). Measured and rejected: blocks of 16 pixels whose windows hold no invalid value (most
of a map) skipping the filling of the invalid values (1.0x: the per-block test and the short
loops of the other blocks ate the gain).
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


#: Devillard's ``opt_med25``: comparators ``(i, j)``, after each ``v[i] <= v[j]``; output 12
#: is the median of 25 (checked on all 2**25 0-1 inputs, the 0-1 principle)
_OPT_MED25 = (
    (0, 1), (3, 4), (2, 4), (2, 3), (6, 7), (5, 7), (5, 6), (9, 10), (8, 10), (8, 9), (12, 13),
    (11, 13), (11, 12), (15, 16), (14, 16), (14, 15), (18, 19), (17, 19), (17, 18), (21, 22),
    (20, 22), (20, 21), (23, 24), (2, 5), (3, 6), (0, 6), (0, 3), (4, 7), (1, 7), (1, 4),
    (11, 14), (8, 14), (8, 11), (12, 15), (9, 15), (9, 12), (13, 16), (10, 16), (10, 13),
    (20, 23), (17, 23), (17, 20), (21, 24), (18, 24), (18, 21), (19, 22), (8, 17), (9, 18),
    (0, 18), (0, 9), (10, 19), (1, 19), (1, 10), (11, 20), (2, 20), (2, 11), (12, 21), (3, 21),
    (3, 12), (13, 22), (4, 22), (4, 13), (14, 23), (5, 23), (5, 14), (15, 24), (6, 24), (6, 15),
    (7, 16), (7, 19), (13, 21), (15, 23), (7, 13), (7, 15), (1, 9), (3, 11), (5, 17), (11, 17),
    (9, 17), (4, 10), (6, 12), (7, 14), (4, 6), (4, 7), (12, 14), (10, 14), (6, 7), (10, 12),
    (6, 10), (6, 17), (12, 17), (7, 17), (7, 10), (12, 18), (7, 12), (10, 18), (12, 20),
    (10, 20), (10, 12),
)


def median25_network() -> np.ndarray:
    """The comparators of :func:`_select12`: Devillard's ``opt_med25``, every comparator of
    which output 12 depends on.

    Returns
    -------
    (99, 2) int64
        ``(i, j)`` pairs in order: ``v[i], v[j] = min, max``.
    """
    return np.array(_OPT_MED25, np.int64).reshape(-1, 2)


def batcher_median25_network() -> np.ndarray:
    """The comparators of :func:`_merge_exchange` (25 inputs) that output 12 depends on (the
    network used before :func:`median25_network`).

    Returns
    -------
    (113, 2) int64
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
    """Value 12 of the 25 inputs sorted: the comparators of :func:`median25_network`, unrolled,
    each output that nothing later reads left out (a test checks that they are the same list)."""
    v0, v1 = min(v0, v1), max(v0, v1)
    v3, v4 = min(v3, v4), max(v3, v4)
    v2, v4 = min(v2, v4), max(v2, v4)
    v2, v3 = min(v2, v3), max(v2, v3)
    v6, v7 = min(v6, v7), max(v6, v7)
    v5, v7 = min(v5, v7), max(v5, v7)
    v5, v6 = min(v5, v6), max(v5, v6)
    v9, v10 = min(v9, v10), max(v9, v10)
    v8, v10 = min(v8, v10), max(v8, v10)
    v8, v9 = min(v8, v9), max(v8, v9)
    v12, v13 = min(v12, v13), max(v12, v13)
    v11, v13 = min(v11, v13), max(v11, v13)
    v11, v12 = min(v11, v12), max(v11, v12)
    v15, v16 = min(v15, v16), max(v15, v16)
    v14, v16 = min(v14, v16), max(v14, v16)
    v14, v15 = min(v14, v15), max(v14, v15)
    v18, v19 = min(v18, v19), max(v18, v19)
    v17, v19 = min(v17, v19), max(v17, v19)
    v17, v18 = min(v17, v18), max(v17, v18)
    v21, v22 = min(v21, v22), max(v21, v22)
    v20, v22 = min(v20, v22), max(v20, v22)
    v20, v21 = min(v20, v21), max(v20, v21)
    v23, v24 = min(v23, v24), max(v23, v24)
    v2, v5 = min(v2, v5), max(v2, v5)
    v3, v6 = min(v3, v6), max(v3, v6)
    v0, v6 = min(v0, v6), max(v0, v6)
    v0, v3 = min(v0, v3), max(v0, v3)
    v4, v7 = min(v4, v7), max(v4, v7)
    v1, v7 = min(v1, v7), max(v1, v7)
    v1, v4 = min(v1, v4), max(v1, v4)
    v11, v14 = min(v11, v14), max(v11, v14)
    v8, v14 = min(v8, v14), max(v8, v14)
    v8, v11 = min(v8, v11), max(v8, v11)
    v12, v15 = min(v12, v15), max(v12, v15)
    v9, v15 = min(v9, v15), max(v9, v15)
    v9, v12 = min(v9, v12), max(v9, v12)
    v13, v16 = min(v13, v16), max(v13, v16)
    v10, v16 = min(v10, v16), max(v10, v16)
    v10, v13 = min(v10, v13), max(v10, v13)
    v20, v23 = min(v20, v23), max(v20, v23)
    v17, v23 = min(v17, v23), max(v17, v23)
    v17, v20 = min(v17, v20), max(v17, v20)
    v21, v24 = min(v21, v24), max(v21, v24)
    v18, v24 = min(v18, v24), max(v18, v24)
    v18, v21 = min(v18, v21), max(v18, v21)
    v19, v22 = min(v19, v22), max(v19, v22)
    v17 = max(v8, v17)
    v9, v18 = min(v9, v18), max(v9, v18)
    v0, v18 = min(v0, v18), max(v0, v18)
    v9 = max(v0, v9)
    v10, v19 = min(v10, v19), max(v10, v19)
    v1, v19 = min(v1, v19), max(v1, v19)
    v1, v10 = min(v1, v10), max(v1, v10)
    v11, v20 = min(v11, v20), max(v11, v20)
    v2, v20 = min(v2, v20), max(v2, v20)
    v11 = max(v2, v11)
    v12, v21 = min(v12, v21), max(v12, v21)
    v3, v21 = min(v3, v21), max(v3, v21)
    v3, v12 = min(v3, v12), max(v3, v12)
    v13, v22 = min(v13, v22), max(v13, v22)
    v4 = min(v4, v22)
    v4, v13 = min(v4, v13), max(v4, v13)
    v14, v23 = min(v14, v23), max(v14, v23)
    v5, v23 = min(v5, v23), max(v5, v23)
    v5, v14 = min(v5, v14), max(v5, v14)
    v15, v24 = min(v15, v24), max(v15, v24)
    v6 = min(v6, v24)
    v6, v15 = min(v6, v15), max(v6, v15)
    v7 = min(v7, v16)
    v7 = min(v7, v19)
    v13 = min(v13, v21)
    v15 = min(v15, v23)
    v7 = min(v7, v13)
    v7 = min(v7, v15)
    v9 = max(v1, v9)
    v11 = max(v3, v11)
    v17 = max(v5, v17)
    v17 = max(v11, v17)
    v17 = max(v9, v17)
    v4, v10 = min(v4, v10), max(v4, v10)
    v6, v12 = min(v6, v12), max(v6, v12)
    v7, v14 = min(v7, v14), max(v7, v14)
    v4, v6 = min(v4, v6), max(v4, v6)
    v7 = max(v4, v7)
    v12, v14 = min(v12, v14), max(v12, v14)
    v10 = min(v10, v14)
    v6, v7 = min(v6, v7), max(v6, v7)
    v10, v12 = min(v10, v12), max(v10, v12)
    v6, v10 = min(v6, v10), max(v6, v10)
    v17 = max(v6, v17)
    v12, v17 = min(v12, v17), max(v12, v17)
    v7 = min(v7, v17)
    v7, v10 = min(v7, v10), max(v7, v10)
    v12, v18 = min(v12, v18), max(v12, v18)
    v12 = max(v7, v12)
    v10 = min(v10, v18)
    v12, v20 = min(v12, v20), max(v12, v20)
    v10 = min(v10, v20)
    v12 = max(v10, v12)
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

"""numba kernels of semi-global matching (Hirschmüller 2008).

Path costs are small integers held in float32 lanes (exact below 2**24) so that the inner loop
over disparities vectorises; the summed costs are stored as uint16.

Along a direction r: ``L_r(p, d) = C(p, d) + min(L_r(p-r, d), L_r(p-r, d-1) + P1,
L_r(p-r, d+1) + P1, min_k L_r(p-r, k) + P2) - min_k L_r(p-r, k)``; a path starts with
``L_r = C`` at the image border.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from stereoslam.stereo._wta_kernels import wta_row as _wta

BIG = np.float32(1e7)


@nb.njit(cache=True, fastmath=True, inline="always")
def _step(C, y, x, prev, ip, pmin, P1, P2, out, io, acc, lanes):
    """Path update at (x, y) from the predecessor vector ``prev[ip]`` (padded by BIG); returns
    the minimum of the new vector. The minimum is reduced on int32 copies of the (integer)
    values because LLVM vectorises integer min-reductions but not float ones."""
    D = C.shape[2]
    base = pmin + P2
    nm = np.int32(1 << 30)
    for k in range(D):
        m = min(prev[ip, k + 1], base)
        m = min(m, prev[ip, k] + P1)
        m = min(m, prev[ip, k + 2] + P1)
        v = np.float32(C[y, x, k]) + (m - pmin)
        out[io, k + 1] = v
        acc[k] += v
        vi = np.int32(v)
        nm = nm if nm < vi else vi
    return np.float32(nm)


@nb.njit(cache=True, fastmath=True, inline="always")
def _start(C, y, x, out, io, acc, lanes):
    """A path starts at the border with ``L_r = C``."""
    D = C.shape[2]
    nm = np.int32(1 << 30)
    for k in range(D):
        v = np.float32(C[y, x, k])
        out[io, k + 1] = v
        acc[k] += v
        vi = np.int32(C[y, x, k])
        nm = nm if nm < vi else vi
    return np.float32(nm)


@nb.njit(cache=True, inline="always")
def _p2(img, y, x, yp, xp, P1, P2, adaptive):
    if not adaptive:
        return P2
    g = abs(np.int32(img[y, x]) - np.int32(img[yp, xp]))
    if g < 1:
        g = 1
    return max(P1, np.float32(np.floor(P2 / np.float32(g))))


@nb.njit(cache=True, fastmath=True, nogil=True)
def sgm_pass(C, img, P1, P2, adaptive, diagonals, reverse, S):
    """One sweep over the image: 2 directions (horizontal, vertical) or 4 (plus diagonals).

    Forward (``reverse=False``) rows go top to bottom and columns left to right, with
    predecessors (x-1, y), (x, y-1) and, with ``diagonals``, (x-1, y-1) and (x+1, y-1).
    Reverse sweeps mirror both axes. ``S`` (H, W, D) uint16 receives the sum of the sweep's
    directions.
    """
    H, W, D = C.shape
    P1 = np.float32(P1)
    P2 = np.float32(P2)
    hb = np.full((2, D + 2), BIG, np.float32)
    pv = np.full((W, D + 2), BIG, np.float32)
    cv = pv.copy()
    pa = pv.copy()
    ca = pv.copy()
    pb = pv.copy()
    cb = pv.copy()
    mv_p = np.zeros(W, np.float32)
    mv_c = mv_p.copy()
    ma_p = mv_p.copy()
    ma_c = mv_p.copy()
    mb_p = mv_p.copy()
    mb_c = mv_p.copy()
    acc = np.zeros(D, np.float32)
    lanes = np.empty(16, np.float32)
    step = -1 if reverse else 1
    for yi in range(H):
        y = H - 1 - yi if reverse else yi
        yp = y - step
        hmin = np.float32(0)
        for xi in range(W):
            x = W - 1 - xi if reverse else xi
            xp = x - step  # predecessor column of the horizontal and first diagonal path
            xq = x + step  # predecessor column of the second diagonal path
            for k in range(D):
                acc[k] = 0
            io = xi & 1
            if xi == 0:
                hmin = _start(C, y, x, hb, io, acc, lanes)
            else:
                hmin = _step(C, y, x, hb, 1 - io, hmin, P1, _p2(img, y, x, y, xp, P1, P2, adaptive),
                             hb, io, acc, lanes)
            if yi == 0:
                mv_c[x] = _start(C, y, x, cv, x, acc, lanes)
            else:
                mv_c[x] = _step(C, y, x, pv, x, mv_p[x], P1, _p2(img, y, x, yp, x, P1, P2, adaptive),
                                cv, x, acc, lanes)
            if diagonals:
                if yi == 0 or xi == 0:
                    ma_c[x] = _start(C, y, x, ca, x, acc, lanes)
                else:
                    ma_c[x] = _step(C, y, x, pa, xp, ma_p[xp], P1,
                                    _p2(img, y, x, yp, xp, P1, P2, adaptive), ca, x, acc, lanes)
                if yi == 0 or xi == W - 1:
                    mb_c[x] = _start(C, y, x, cb, x, acc, lanes)
                else:
                    mb_c[x] = _step(C, y, x, pb, xq, mb_p[xq], P1,
                                    _p2(img, y, x, yp, xq, P1, P2, adaptive), cb, x, acc, lanes)
            for k in range(D):
                S[y, x, k] = np.uint16(acc[k])
        pv, cv = cv, pv
        mv_p, mv_c = mv_c, mv_p
        pa, ca = ca, pa
        ma_p, ma_c = ma_c, ma_p
        pb, cb = cb, pb
        mb_p, mb_c = mb_c, mb_p


@nb.njit(cache=True, parallel=True)
def sgm_wta(Sf, Sb, dmin, uratio, subpix, lr_diff, disp):
    """WTA over ``Sf + Sb`` row by row (see :func:`wta_row`)."""
    H, W, D = Sf.shape
    for y in nb.prange(H):
        row = np.empty((W, D), np.int32)
        sb = np.empty(W, np.int64)
        sr = np.empty(W, np.int64)
        for x in range(W):
            for k in range(D):
                row[x, k] = np.int32(Sf[y, x, k]) + np.int32(Sb[y, x, k])
        _wta(row, dmin, uratio, subpix, lr_diff, disp[y], sb, sr)


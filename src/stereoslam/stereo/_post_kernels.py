"""numba kernels of disparity post-processing (see :mod:`.postprocess`)."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _root(parent, k):
    """The root of ``k`` in the union-find forest of :func:`speckle_kernel` (every parent has a
    smaller index), halving the path on the way."""
    while parent[k] != k:
        parent[k] = parent[parent[k]]
        k = parent[k]
    return k


@nb.njit(cache=True)
def speckle_kernel(disp, max_size, max_diff, out):
    """Invalidate 4-connected components of at most ``max_size`` pixels.

    Two valid 4-neighbours belong to the same component when their disparities differ by at
    most ``max_diff`` (OpenCV ``filterSpeckles`` rule). ``out`` starts as a copy of ``disp``.
    The components come from one raster scan over runs: each row splits into runs of valid
    pixels connected to their left neighbours (one label per run), and each pixel connected to
    its upper neighbour links the two runs (union-find over the runs, the root of a set its
    smallest label; a pair of runs just linked is not linked again); then the runs' lengths
    are summed per set and the runs of the small sets cleared: the same components as a flood
    fill from every unlabelled pixel. Per-run rather than per-pixel labels (before: a
    union-find over the pixels, with a label array whose sizes were counted and tested pixel
    by pixel) took the default SGM maps of the 10 Middlebury scenes from 0.84-1.41 to
    0.38-0.70 ms and the KITTI 2015 pair's from 5.6 to 2.8 ms (CPU time, median of 9, an
    AVX2 EPYC).
    """
    H, W = disp.shape
    cap = H * W
    rstart = np.empty(cap, np.int64)  # flat index of each run's first pixel
    rlen = np.empty(cap, np.int32)
    parent = np.empty(cap, np.int32)
    prow = np.full(W, -1, np.int32)  # run of each pixel of the row above (-1: invalid)
    crow = np.empty(W, np.int32)
    n = 0
    for y in range(H):
        d = disp[y]
        k = -1  # run of the pixel to the left (-1: none)
        cnt = 0
        lastu = -1
        lastk = -1
        for x in range(W):
            v = d[x]
            if not np.isfinite(v):
                if k >= 0:
                    rlen[k] = cnt
                    k = -1
                crow[x] = -1
                continue
            if k < 0 or not abs(d[x - 1] - v) <= max_diff:
                if k >= 0:
                    rlen[k] = cnt
                k = n
                parent[n] = n
                rstart[n] = y * W + x
                n += 1
                cnt = 0
            cnt += 1
            crow[x] = k
            u = prow[x]
            if u >= 0 and (u != lastu or k != lastk) and abs(disp[y - 1, x] - v) <= max_diff:
                lastu = u
                lastk = k
                ru = _root(parent, u)
                rk = _root(parent, k)
                if ru < rk:
                    parent[rk] = ru
                elif rk < ru:
                    parent[ru] = rk
        if k >= 0:
            rlen[k] = cnt
        prow, crow = crow, prow
    # resolve every run to its root (parents have smaller labels: one pass in order)
    size = np.zeros(n, np.int64)
    for r in range(n):
        parent[r] = parent[parent[r]]
        size[parent[r]] += rlen[r]
    for r in range(n):
        if size[parent[r]] <= max_size:
            s = rstart[r]
            y = s // W
            x0 = s - y * W
            for x in range(x0, x0 + rlen[r]):
                out[y, x] = np.nan


@nb.njit(cache=True, parallel=True)
def fill_background_kernel(disp, out):
    """Per row, fill each NaN run with the smaller of the valid values at its two ends."""
    H, W = disp.shape
    for y in nb.prange(H):
        x = 0
        while x < W:
            if np.isfinite(disp[y, x]):
                out[y, x] = disp[y, x]
                x += 1
                continue
            x1 = x
            while x1 < W and not np.isfinite(disp[y, x1]):
                x1 += 1
            left = disp[y, x - 1] if x > 0 else np.nan
            right = disp[y, x1] if x1 < W else np.nan
            if np.isfinite(left) and np.isfinite(right):
                v = min(left, right)
            elif np.isfinite(left):
                v = left
            else:
                v = right
            for k in range(x, x1):
                out[y, k] = v
            x = x1


@nb.njit(cache=True, inline="always")
def _sort2(a, b):
    """(min, max) as selects (vectorises; no NaN reaches it)."""
    return (a if a < b else b), (b if a < b else a)


@nb.njit(cache=True, inline="always")
def _med9(p0, p1, p2, p3, p4, p5, p6, p7, p8):
    """Median of 9 values by the 19-exchange network (Paeth / Devillard's opt_med9)."""
    p1, p2 = _sort2(p1, p2)
    p4, p5 = _sort2(p4, p5)
    p7, p8 = _sort2(p7, p8)
    p0, p1 = _sort2(p0, p1)
    p3, p4 = _sort2(p3, p4)
    p6, p7 = _sort2(p6, p7)
    p1, p2 = _sort2(p1, p2)
    p4, p5 = _sort2(p4, p5)
    p7, p8 = _sort2(p7, p8)
    p0, p3 = _sort2(p0, p3)
    p5, p8 = _sort2(p5, p8)
    p4, p7 = _sort2(p4, p7)
    p3, p6 = _sort2(p3, p6)
    p1, p4 = _sort2(p1, p4)
    p2, p5 = _sort2(p2, p5)
    p4, p7 = _sort2(p4, p7)
    p4, p2 = _sort2(p4, p2)
    p6, p4 = _sort2(p6, p4)
    p4, p2 = _sort2(p4, p2)
    return p4


@nb.njit(cache=True, inline="always")
def _fill_invalid(v, odd):
    """``v`` if finite; else -inf for the 1st, 3rd, ... invalid value of a window and +inf
    for the 2nd, 4th, ... (``odd``: an odd number came before). Returns (value, new odd)."""
    bad = not (abs(v) < np.float32(np.inf))
    inf = np.float32(np.inf)
    w = (inf if odd else -inf) if bad else v
    return w, odd != bad


@nb.njit(cache=True, parallel=True)
def median3_kernel(disp, out):
    """:func:`median_kernel` with ``r = 1`` (same results) by one sorting network per pixel.

    With ``m`` invalid values in the window (outside the image counts as invalid) the
    ``n = 9 - m`` valid ones have their lower middle value, index ``(n - 1) // 2``, at index
    4 of the nine once ``ceil(m / 2)`` invalid values become -inf and ``floor(m / 2)`` +inf;
    so every pixel goes through the same branch-free network and the loop over a row
    vectorises (4-6x faster than the per-pixel sort wherever a window has a hole)."""
    H, W = disp.shape
    for y in nb.prange(H):
        pad = np.empty((3, W + 2), np.float32)
        for i in range(3):
            yy = y - 1 + i
            pad[i, 0] = np.nan
            pad[i, W + 1] = np.nan
            if 0 <= yy < H:
                for x in range(W):
                    pad[i, x + 1] = disp[yy, x]
            else:
                for x in range(W):
                    pad[i, x + 1] = np.nan
        t = pad[0]
        m = pad[1]
        b = pad[2]
        o = out[y]
        for x in range(W):
            odd = False
            a0, odd = _fill_invalid(t[x], odd)
            a1, odd = _fill_invalid(t[x + 1], odd)
            a2, odd = _fill_invalid(t[x + 2], odd)
            a3, odd = _fill_invalid(m[x], odd)
            c = m[x + 1]
            a4, odd = _fill_invalid(c, odd)
            a5, odd = _fill_invalid(m[x + 2], odd)
            a6, odd = _fill_invalid(b[x], odd)
            a7, odd = _fill_invalid(b[x + 1], odd)
            a8, odd = _fill_invalid(b[x + 2], odd)
            v = _med9(a0, a1, a2, a3, a4, a5, a6, a7, a8)
            o[x] = v if abs(c) < np.float32(np.inf) else np.float32(np.nan)


@nb.njit(cache=True, parallel=True)
def median_kernel(disp, r, out):
    """NaN-aware median over a (2r+1)^2 window at every valid pixel; invalid stay NaN.

    The window is clipped at the borders; with an even number ``n`` of valid values the lower
    middle one (index ``(n - 1) // 2`` of the sorted values) is taken. (For ``r = 1``
    :func:`median3_kernel` gives the same results several times faster.)
    """
    H, W = disp.shape
    for y in nb.prange(H):
        buf = np.empty((2 * r + 1) * (2 * r + 1), np.float32)
        for x in range(W):
            if not np.isfinite(disp[y, x]):
                out[y, x] = np.nan
                continue
            n = 0
            for yy in range(max(0, y - r), min(H, y + r + 1)):
                for xx in range(max(0, x - r), min(W, x + r + 1)):
                    v = disp[yy, xx]
                    if np.isfinite(v):
                        # insertion sort
                        i = n
                        while i > 0 and buf[i - 1] > v:
                            buf[i] = buf[i - 1]
                            i -= 1
                        buf[i] = v
                        n += 1
            out[y, x] = buf[(n - 1) // 2]


@nb.njit(cache=True, parallel=True)
def lr_check_kernel(disp_l, disp_r, max_diff, out):
    """Keep ``d = disp_l[y, x]`` when the right map at ``xr = round(x - d)`` agrees within
    ``max_diff``; else NaN. ``round`` is half away from zero."""
    H, W = disp_l.shape
    for y in nb.prange(H):
        for x in range(W):
            d = disp_l[y, x]
            out[y, x] = np.nan
            if not np.isfinite(d):
                continue
            t = x - d
            xr = int(np.floor(t + 0.5)) if t >= 0 else -int(np.floor(-t + 0.5))
            if xr < 0 or xr >= W:
                continue
            dr = disp_r[y, xr]
            if np.isfinite(dr) and abs(dr - d) <= max_diff:
                out[y, x] = d

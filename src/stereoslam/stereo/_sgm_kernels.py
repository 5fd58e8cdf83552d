"""numba kernels of semi-global matching (Hirschmüller 2008).

Path costs are small integers held in uint16 lanes, and every operation of the inner loop over
disparities is written so that its result is truncated back to uint16 (numba otherwise promotes
integers to int64): LLVM then vectorises it with 16 lanes per 256-bit register (``vpminuw``),
2.7x the throughput of the float32 lanes this module used before. The values are exact: a path
cost is at most ``C_max + P2 <= 255 + 4000`` (``SGMConfig`` bounds ``P2 <= 4000``), a sweep's sum
of 4 directions at most 17020, and the padding :data:`PAD` plus ``P1`` does not wrap.

Along a direction r: ``L_r(p, d) = C(p, d) + min(L_r(p-r, d), L_r(p-r, d-1) + P1,
L_r(p-r, d+1) + P1, min_k L_r(p-r, k) + P2) - min_k L_r(p-r, k)``; a path starts with
``L_r = C`` at the image border.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from stereoslam.stereo._wta_kernels import wta_row as _wta

#: padding of the path vectors (index -1 and D): never a minimum, ``PAD + P1`` fits uint16
PAD = np.uint16(0xFFFF - 4000)


@nb.njit(cache=True)
def _step(C, y, x, prev, ip, pmin, P1, P2, out, io, S, sy, first):
    """Path update at (x, y) from the predecessor vector ``prev[ip]`` (padded by PAD); adds the
    new vector to ``S[sy, x]`` (stores it when ``first``) and returns its minimum (uint16).
    Arrays are indexed in full (no row views: each view costs an atomic reference count)."""
    D = C.shape[2]
    base = np.uint16(pmin + P2)
    p1 = np.uint16(P1)
    pm = np.uint16(pmin)
    nm = np.uint16(0xFFFF)
    for k in range(D):
        a = prev[ip, k + 1]
        b = np.uint16(prev[ip, k] + p1)
        e = np.uint16(prev[ip, k + 2] + p1)
        m = a if a < base else base
        m = m if m < b else b
        m = m if m < e else e
        v = np.uint16(np.uint16(C[y, x, k]) + np.uint16(m - pm))
        out[io, k + 1] = v
        if first:
            S[sy, x, k] = v
        else:
            S[sy, x, k] = np.uint16(S[sy, x, k] + v)
        nm = nm if nm < v else v
    return nm


@nb.njit(cache=True)
def _start(C, y, x, out, io, S, sy, first):
    """A path starts at the border with ``L_r = C``."""
    D = C.shape[2]
    nm = np.uint16(0xFFFF)
    for k in range(D):
        v = np.uint16(C[y, x, k])
        out[io, k + 1] = v
        if first:
            S[sy, x, k] = v
        else:
            S[sy, x, k] = np.uint16(S[sy, x, k] + v)
        nm = nm if nm < v else v
    return nm


@nb.njit(cache=True)
def _p2(img, y, x, yp, xp, lut):
    """Penalty P2 of the step (xp, yp) -> (x, y) from the table of :func:`_p2_table`."""
    return lut[abs(np.int64(img[y, x]) - np.int64(img[yp, xp]))]


@nb.njit(cache=True)
def _p2_table(P1, P2, adaptive):
    """``lut[g]``, g = |I(p) - I(p - r)| in 0..255: ``max(P1, P2 // max(g, 1))`` when
    ``adaptive``, else ``P2`` (a table: an integer division per step costs more than the step)."""
    lut = np.empty(256, np.int64)
    for g in range(256):
        lut[g] = max(P1, P2 // max(g, 1)) if adaptive else P2
    return lut


@nb.njit(cache=True)
def sweep_state(W, D):
    """Path state of one sweep, carried between :func:`sgm_sweep` calls: ``(bufs, mins, hb)``
    with the vertical / first / second diagonal path vectors ``bufs`` (2, 3, W, D + 2) uint16 of
    the previous and the current row (by row parity), their minima ``mins`` (2, 3, W) and the
    horizontal path's two vectors ``hb`` (2, D + 2)."""
    return (np.full((2, 3, W, D + 2), PAD, np.uint16), np.zeros((2, 3, W), np.uint16),
            np.full((2, D + 2), PAD, np.uint16))


@nb.njit(cache=True, nogil=True)
def sgm_sweep(C, img, lut, P1, diagonals, reverse, yi0, yi1, bufs, mins, hb, S,
              fuse, other, dmin, uratio, subpix, lr_diff, disp, rowbuf, costrow, sb, sr):
    """Rows ``yi0 <= yi < yi1`` of one sweep (``yi``: row count in the sweep's order), from the
    path state of :func:`sweep_state` left by the rows before.

    Forward (``reverse=False``) rows go top to bottom and columns left to right, with
    predecessors (x-1, y), (x, y-1) and, with ``diagonals``, (x-1, y-1) and (x+1, y-1).
    Reverse sweeps mirror both axes. The sum of the sweep's 2 or 4 directions at row ``y`` goes
    to ``S[y]`` (H, W, D) uint16, or, with ``fuse``, to ``rowbuf[0]`` (1, W, D) uint16, and then
    the winner-take-all of :func:`wta_row` runs on ``rowbuf[0] + other[y]`` (``other``: the
    other sweep's sums, already computed for these rows) into ``disp[y]`` (``costrow`` (W, D)
    int32, ``sb``, ``sr`` (W,) int64 scratch). ``lut``: :func:`_p2_table`.
    """
    H, W, D = C.shape
    P1 = np.int64(P1)
    step = -1 if reverse else 1
    hmin = np.uint16(0)
    for yi in range(yi0, yi1):
        y = H - 1 - yi if reverse else yi
        yp = y - step
        sy = 0 if fuse else y
        T = rowbuf if fuse else S
        q = (yi + 1) & 1  # parity of the previous row's vectors
        r = yi & 1
        pv = bufs[q, 0]
        cv = bufs[r, 0]
        pa = bufs[q, 1]
        ca = bufs[r, 1]
        pb = bufs[q, 2]
        cb = bufs[r, 2]
        mv_p = mins[q, 0]
        mv_c = mins[r, 0]
        ma_p = mins[q, 1]
        ma_c = mins[r, 1]
        mb_p = mins[q, 2]
        mb_c = mins[r, 2]
        for xi in range(W):
            x = W - 1 - xi if reverse else xi
            xp = x - step  # predecessor column of the horizontal and first diagonal path
            xq = x + step  # predecessor column of the second diagonal path
            io = xi & 1
            if xi == 0:
                hmin = _start(C, y, x, hb, io, T, sy, True)
            else:
                hmin = _step(C, y, x, hb, 1 - io, hmin, P1, _p2(img, y, x, y, xp, lut),
                             hb, io, T, sy, True)
            if yi == 0:
                mv_c[x] = _start(C, y, x, cv, x, T, sy, False)
            else:
                mv_c[x] = _step(C, y, x, pv, x, mv_p[x], P1, _p2(img, y, x, yp, x, lut),
                                cv, x, T, sy, False)
            if diagonals:
                if yi == 0 or xi == 0:
                    ma_c[x] = _start(C, y, x, ca, x, T, sy, False)
                else:
                    ma_c[x] = _step(C, y, x, pa, xp, ma_p[xp], P1,
                                    _p2(img, y, x, yp, xp, lut), ca, x, T, sy, False)
                if yi == 0 or xi == W - 1:
                    mb_c[x] = _start(C, y, x, cb, x, T, sy, False)
                else:
                    mb_c[x] = _step(C, y, x, pb, xq, mb_p[xq], P1,
                                    _p2(img, y, x, yp, xq, lut), cb, x, T, sy, False)
        if fuse:
            for x in range(W):
                for k in range(D):
                    costrow[x, k] = np.int32(rowbuf[0, x, k]) + np.int32(other[y, x, k])
            _wta(costrow, dmin, uratio, subpix, lr_diff, disp[y], sb, sr)


@nb.njit(cache=True, nogil=True)
def sgm_pass(C, img, P1, P2, adaptive, diagonals, reverse, S):
    """One whole sweep over the image (see :func:`sgm_sweep`): ``S`` (H, W, D) uint16 receives
    the sum of its 2 (horizontal, vertical) or 4 (plus diagonal) directions. ``P1``, ``P2``:
    integer penalties, ``0 <= P1 <= P2 <= 4000``."""
    H, W, D = C.shape
    lut = _p2_table(np.int64(P1), np.int64(P2), adaptive)
    bufs, mins, hb = sweep_state(W, D)
    rowbuf = np.empty((1, 1, 1), np.uint16)
    costrow = np.empty((1, 1), np.int32)
    sb = np.empty(1, np.int64)
    disp = np.empty((1, 1), np.float32)
    sgm_sweep(C, img, lut, P1, diagonals, reverse, 0, H, bufs, mins, hb, S,
              False, S, 0, 0, 0, -1, disp, rowbuf, costrow, sb, sb)


@nb.njit(cache=True, parallel=True)
def sgm_wta(Sf, Sb, dmin, uratio, subpix, lr_diff, disp, nchunks):
    """WTA over ``Sf + Sb`` row by row (see :func:`wta_row`); rows in ``nchunks`` bands
    processed in parallel, the scratch rows allocated once per band (a fresh 190 kB row per
    image row cost a third of the time in page faults)."""
    H, W, D = Sf.shape
    nchunks = max(1, min(H, nchunks))
    for c in nb.prange(nchunks):
        row = np.empty((W, D), np.int32)
        sb = np.empty(W, np.int64)
        sr = np.empty(W, np.int64)
        for y in range(c * H // nchunks, (c + 1) * H // nchunks):
            for x in range(W):
                for k in range(D):
                    row[x, k] = np.int32(Sf[y, x, k]) + np.int32(Sb[y, x, k])
            _wta(row, dmin, uratio, subpix, lr_diff, disp[y], sb, sr)


@nb.njit(cache=True)
def sweep_state4(W, D):
    """Path state of one :func:`sgm_sweep4`: ``(bufs, mins, hb)`` as in :func:`sweep_state`
    plus one all-zero vector at column ``W`` of ``bufs`` / ``mins`` and at row 2 of ``hb``.
    A path start ``L_r = C`` is a step from that zero vector with minimum 0 (``min(0, P1, P1,
    P2) = 0``), so starts need no separate loop."""
    bufs = np.full((2, 3, W + 1, D + 2), PAD, np.uint16)
    bufs[:, :, W, :] = 0
    hb = np.full((3, D + 2), PAD, np.uint16)
    hb[2, :] = 0
    return bufs, np.zeros((2, 3, W + 1), np.uint16), hb


@nb.njit(cache=True, inline="always")
def _dir4(C, y, x, prev, ip, pm, p2, p1, cur, ic, T, first):
    """One direction's update at (x, y) from ``prev[ip]`` (minimum ``pm``, penalty ``p2``)
    into ``cur[ic]``; stores (``first``) or adds the vector to ``T[x]``; returns its minimum.
    One loop per direction: LLVM guards each vectorised loop with run-time overlap checks of
    every pair of arrays it reads and writes, so a loop over all directions at once pays
    ~90 of them per pixel, more than the arithmetic."""
    D = C.shape[2]
    base = np.uint16(pm + p2)
    nm = np.uint16(0xFFFF)
    for k in range(D):
        c = np.uint16(C[y, x, k])
        a0 = prev[ip, k + 1]
        a1 = np.uint16(prev[ip, k] + p1)
        a2 = np.uint16(prev[ip, k + 2] + p1)
        m = a0 if a0 < base else base
        m = m if m < a1 else a1
        m = m if m < a2 else a2
        v = np.uint16(c + np.uint16(m - pm))
        cur[ic, k + 1] = v
        if first:
            T[x, k] = v
        else:
            T[x, k] = np.uint16(T[x, k] + v)
        nm = nm if nm < v else v
    return nm


@nb.njit(cache=True, nogil=True)
def sgm_sweep4(C, img, lut, P1, diagonals, reverse, yi0, yi1, bufs, mins, hb, S,
               fuse, other, dmin, uratio, subpix, lr_diff, disp, rowbuf, costrow, sb, sr):
    """:func:`sgm_sweep` restructured for speed (same arguments and results, with the state of
    :func:`sweep_state4`; ``costrow`` (W, D) int32 scratch): path starts are steps from the
    zero vector (no separate start loops), the sums go to a row of ``S`` (or ``rowbuf[0]``)
    viewed once per row, and per pixel the directions run in three loops over the
    disparities (horizontal, vertical, both diagonals) -- 1.25-1.3x faster than
    :func:`sgm_sweep` on Motorcycle, and also than one loop over all directions (whose
    run-time overlap checks of every pair of arrays cost more than the arithmetic)."""
    H, W, D = C.shape
    p1 = np.uint16(P1)
    step = -1 if reverse else 1
    Z = W
    for yi in range(yi0, yi1):
        y = H - 1 - yi if reverse else yi
        yp = y - step if yi > 0 else y
        T = rowbuf[0] if fuse else S[y]
        q = (yi + 1) & 1
        r = yi & 1
        pv = bufs[q, 0]
        cv = bufs[r, 0]
        pa = bufs[q, 1]
        ca = bufs[r, 1]
        pb = bufs[q, 2]
        cb = bufs[r, 2]
        mp = mins[q]
        mc = mins[r]
        hmin = np.uint16(0)
        for xi in range(W):
            x = W - 1 - xi if reverse else xi
            xp = x - step
            xq = x + step
            io = xi & 1
            g = np.int64(img[y, x])
            if xi > 0:
                hip = 1 - io
                hpm = hmin
                hp2 = np.uint16(lut[abs(g - np.int64(img[y, xp]))])
            else:
                hip = 2
                hpm = np.uint16(0)
                hp2 = np.uint16(0)
            if yi > 0:
                vip = x
                vp2 = np.uint16(lut[abs(g - np.int64(img[yp, x]))])
            else:
                vip = Z
                vp2 = np.uint16(0)
            vpm = mp[0, vip]
            nh = _dir4(C, y, x, hb, hip, hpm, hp2, p1, hb, io, T, True)
            nv = _dir4(C, y, x, pv, vip, vpm, vp2, p1, cv, x, T, False)
            if diagonals:
                if yi > 0 and xi > 0:
                    aip = xp
                    ap2 = np.uint16(lut[abs(g - np.int64(img[yp, xp]))])
                else:
                    aip = Z
                    ap2 = np.uint16(0)
                if yi > 0 and xi < W - 1:
                    bip = xq
                    bp2 = np.uint16(lut[abs(g - np.int64(img[yp, xq]))])
                else:
                    bip = Z
                    bp2 = np.uint16(0)
                apm = mp[1, aip]
                bpm = mp[2, bip]
                abase = np.uint16(apm + ap2)
                bbase = np.uint16(bpm + bp2)
                na = np.uint16(0xFFFF)
                nb_ = np.uint16(0xFFFF)
                # the two diagonals in one loop (measured: faster than one loop each)
                for k in range(D):
                    c = np.uint16(C[y, x, k])
                    d0 = pa[aip, k + 1]
                    d1 = np.uint16(pa[aip, k] + p1)
                    d2 = np.uint16(pa[aip, k + 2] + p1)
                    m = d0 if d0 < abase else abase
                    m = m if m < d1 else d1
                    m = m if m < d2 else d2
                    va = np.uint16(c + np.uint16(m - apm))
                    e0 = pb[bip, k + 1]
                    e1 = np.uint16(pb[bip, k] + p1)
                    e2 = np.uint16(pb[bip, k + 2] + p1)
                    m = e0 if e0 < bbase else bbase
                    m = m if m < e1 else e1
                    m = m if m < e2 else e2
                    vb = np.uint16(c + np.uint16(m - bpm))
                    ca[x, k + 1] = va
                    cb[x, k + 1] = vb
                    T[x, k] = np.uint16(T[x, k] + np.uint16(va + vb))
                    na = na if na < va else va
                    nb_ = nb_ if nb_ < vb else vb
                mc[1, x] = na
                mc[2, x] = nb_
            hmin = nh
            mc[0, x] = nv
        if fuse:
            for x in range(W):
                for k in range(D):
                    costrow[x, k] = np.int32(rowbuf[0, x, k]) + np.int32(other[y, x, k])
            _wta(costrow, dmin, uratio, subpix, lr_diff, disp[y], sb, sr)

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

from stereoslam.stereo._block_kernels import padded_len
from stereoslam.stereo._sgm_simd_kernels import (
    LANES,
    PAD_VALUE,
    hamming_costs_planes,
    lr_window_step,
    path_update2,
    path_update4,
    sum_argmin,
)
from stereoslam.stereo._wta_kernels import KEY_MAX, KEY_SHIFT, lr_check_row, refine_subpixel
from stereoslam.stereo._wta_kernels import wta_row as _wta

#: padding of the path vectors (index -1 and D): never a minimum, ``PAD + P1`` fits uint16
PAD = np.uint16(PAD_VALUE)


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
def sgm_wta(Sf, Sb, dmin, uratio, subpix, lr_diff, disp, nchunks, extrapolate=False):
    """WTA over ``Sf + Sb`` row by row (see :func:`wta_row`, also for ``extrapolate``); rows in ``nchunks`` bands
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
            _wta(row, dmin, uratio, subpix, lr_diff, disp[y], sb, sr, extrapolate)


def padded_depth(D: int) -> int:
    """Disparities per pixel in the volumes of :func:`sgm_sweep4`: ``D`` rounded up to whole
    chunks of :data:`~stereoslam.stereo._sgm_simd_kernels.LANES`."""
    return -(-D // LANES) * LANES


@nb.njit(cache=True)
def sweep_state4(W, Dp):
    """Path state of one :func:`sgm_sweep4` (``Dp``: :func:`padded_depth`): the vertical /
    first / second diagonal path vectors ``bufs`` (2, 3, W + 1, Dp + LANES) uint16 of the
    previous and the current row (by row parity), their minima ``mins`` (2, 3, W + 1) and the
    horizontal path's vectors ``hb`` (3, Dp + LANES). Every vector ends in one chunk of PAD
    (the ``d + 1`` neighbour of its last lane, see :func:`path_update4`), and the lane before
    every vector of ``bufs`` is PAD too (its ``d - 1`` neighbour of lane 0, read by a shifted
    load). Column ``W`` of ``bufs`` / ``mins`` and row 2 of ``hb`` are an all-zero vector (in
    ``bufs`` followed by its PAD chunk): a path start ``L_r = C`` is a step from it with minimum
    0 (``min(0, P1, P1, P2) = 0``), so starts need no separate code."""
    # one PAD chunk before the first vector too: the lane before every vector is PAD (read as
    # the d - 1 neighbour of lane 0 by a load shifted by one lane, see path_update4)
    n = 2 * 3 * (W + 1) * (Dp + LANES)
    bufs = np.full(LANES + n, PAD, np.uint16)[LANES:].reshape((2, 3, W + 1, Dp + LANES))
    bufs[:, :, W, :Dp] = 0
    hb = np.full((3, Dp + LANES), PAD, np.uint16)
    hb[2, :] = 0
    return bufs, np.zeros((2, 3, W + 1), np.uint16), hb


@nb.njit(cache=True, nogil=True)
def sgm_sweep4(C, D, img, lut, P1, diagonals, reverse, yi0, yi1, bufs, mins, hb, S,
               fuse, other, dmin, uratio, subpix, lr_diff, disp, rowbuf, srow, sb, sr, extrapolate=False,
               CL=None, CR=None, invalid=0, rpad=None):
    """:func:`sgm_sweep` restructured for speed, with the same results on the first ``D``
    disparities. Volumes are padded to whole SIMD chunks: ``C`` (H, W, Dp) uint8, ``S``,
    ``other`` (H, W, Dp) and ``rowbuf`` (1, W, Dp) uint16 with ``Dp = padded_depth(D)``
    (lanes ``>= D`` of ``C`` are ignored, those of the sums are garbage); path state of
    :func:`sweep_state4`. The sums of row ``y`` go to ``S[y]``, or, with ``fuse``, to
    ``rowbuf[0]``, and then the winner-take-all of :func:`wta_sum_row` runs on them plus
    ``other[y]`` into ``disp[y]`` (``srow`` (W, Dp) uint16, ``sb``, ``sr`` (W,) int64 scratch).

    Per pixel the directions are one :func:`path_update4` (vector code with no run-time overlap
    checks and no store-forwarding stalls: 1.7x faster than the numba loops it replaced);
    path starts are steps from the zero vector of :func:`sweep_state4`. Sums stored to a
    32-byte aligned ``S`` use non-temporal stores (the other sweep reads them back only much
    later; an ordinary store first reads each line from memory: -9 % per half sweep).

    Measured and rejected (Motorcycle, one thread): computing the census costs inside the
    sweep instead of reading the volume (+2.4 ms per half sweep: each sweep recomputes them,
    more than the volume's 6 ms once); building the sums in ``rowbuf`` then copying them
    to ``S`` (+1 ms per half sweep); rows in pairs, the second two
    columns behind the first, so that the horizontal paths' chains of dependent minima
    (which cost 1.25 of 6.7 ms per half sweep) interleave (no faster: the extra control
    flow ate the gain); 32-lane (512-bit) chunks (no faster).

    With the census codes ``CL``, ``CR`` (H, W) uint64 given, each row's pixel costs are first
    written into ``C[y]`` by :func:`_padded_hamming_row` (``dmin``, ``invalid``; ``rpad``: its
    uint64 scratch of ``padded_len(W, dmin, Dp)``): the sweep that reaches a row first computes
    its costs while they are hot in the cache, and the other sweep reads them back later
    (one pass over the volume less than a separate :func:`padded_hamming_volume`)."""
    H, W, Dp = C.shape
    nvec = Dp // LANES
    dlast = D - LANES * (nvec - 1)
    BS = Dp + LANES  # stride of the path vectors
    W1 = W + 1
    p1 = np.uint16(P1)
    step = -1 if reverse else 1
    Z = W
    # sums stored to S (read back only by the other sweep, much later) bypass the caches
    stream = (not fuse) and S.ctypes.data % 32 == 0
    for yi in range(yi0, yi1):
        y = H - 1 - yi if reverse else yi
        yp = y - step if yi > 0 else y
        q = (yi + 1) & 1
        r = yi & 1
        # flat offsets of the previous (q) and current (r) rows' vectors of each direction
        pv = (q * 3 + 0) * W1 * BS
        cv = (r * 3 + 0) * W1 * BS
        pa = (q * 3 + 1) * W1 * BS
        ca = (r * 3 + 1) * W1 * BS
        pb = (q * 3 + 2) * W1 * BS
        cb = (r * 3 + 2) * W1 * BS
        mp = mins[q]
        mc = mins[r]
        crow = y * W * Dp
        T = rowbuf[0] if fuse else S[y]
        if CL is not None:
            _padded_hamming_row(CL, CR, y, dmin, D, invalid, C, rpad)
        hmin = np.uint16(0)
        for xi in range(W):
            x = W - 1 - xi if reverse else xi
            xp = x - step
            xq = x + step
            io = xi & 1
            co = crow + x * Dp
            to = x * Dp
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
                m4 = path_update4(hb, bufs, C, T, hip * BS, io * BS, pv + vip * BS, cv + x * BS,
                                  pa + aip * BS, ca + x * BS, pb + bip * BS, cb + x * BS, co, to,
                                  hpm, vpm, apm, bpm, np.uint16(hpm + hp2), np.uint16(vpm + vp2),
                                  np.uint16(apm + ap2), np.uint16(bpm + bp2), p1, nvec, dlast,
                                  stream)
                mc[1, x] = np.uint16((m4 >> 32) & 0xFFFF)
                mc[2, x] = np.uint16((m4 >> 48) & 0xFFFF)
            else:
                m4 = path_update2(hb, bufs, C, T, hip * BS, io * BS, pv + vip * BS, cv + x * BS,
                                  co, to, hpm, vpm, np.uint16(hpm + hp2), np.uint16(vpm + vp2),
                                  p1, nvec, dlast, stream)
            hmin = np.uint16(m4 & 0xFFFF)
            mc[0, x] = np.uint16((m4 >> 16) & 0xFFFF)
        if fuse:
            wta_sum_row(rowbuf[0], other[y], D, dmin, uratio, subpix, lr_diff, disp[y], srow,
                        sb, sr, extrapolate)


def lr_scratch_len(W: int, Dp: int, dmin: int) -> int:
    """Length of the int64 ``sright`` scratch of :func:`wta_sum_row` (it holds the W + 2 Dp
    uint16 slots of :func:`lr_check_sum_row`, or the W int64 ones of ``lr_check_row`` when
    D > 256)."""
    return W + Dp + abs(dmin) + 1


@nb.njit(cache=True)
def wta_sum_row(a, b, D, dmin, uratio, subpix, lr_diff, disp_row, srow, sbest, sright, extrapolate=False):
    """:func:`~stereoslam.stereo._wta_kernels.wta_row` (same arguments and results) on the
    costs ``a + b`` of one row, ``a``, ``b`` (W, Dp) uint16 with ``Dp = padded_depth(D)``
    (lanes ``>= D`` ignored; the sums must not exceed 0xFFFE, true of two sweeps' sums).

    The sums go to ``srow`` (W, Dp) uint16 scratch and each pixel's winner, its cost and the
    uniqueness competitor come from one :func:`sum_argmin` (uint16 vector code, about half
    the time of wta_row's packed int32 keys over an int32 copy of the sums); the left-right
    check is :func:`lr_check_sum_row` (``D <= 256``; running its window inside the winner
    search's pass over the sums was measured slower: 16.0 against 14.5 ms a frame). ``sbest``
    (W,) int64 and ``sright`` (>= W + Dp + |dmin| + 1,) int64 scratch: :func:`lr_scratch_len`.

    ``extrapolate``: every pixel with at least one possible match searches all ``D``
    disparities, also those whose match lies outside the right image (the paths carry the
    surface into the left band; see :class:`~stereoslam.stereo.configs.SGMConfig` ``border``);
    the left-right check keeps such winners, which it cannot test. Columns without any possible
    match stay NaN."""
    W, Dp = a.shape
    nvec = Dp // LANES
    for x in range(W):
        klo = max(0, x - (W - 1) - dmin)
        khi = min(D - 1, x - dmin)
        if extrapolate and klo <= khi:
            klo = 0
            khi = D - 1
        if klo > khi:
            disp_row[x] = np.nan
            sbest[x] = -1
            for k in range(Dp):
                srow[x, k] = np.uint16(a[x, k] + b[x, k])  # read by the left-right check
            continue
        r = sum_argmin(a, x * Dp, b, x * Dp, srow, x * Dp, nvec, klo, khi)
        best = np.int64(r & 0xFFFF)
        cb = np.int64((r >> 16) & 0xFFFF)
        second = np.int64((r >> 32) & 0xFFFF)
        sbest[x] = best
        if uratio > 0 and second != 0xFFFF and second * (100 - uratio) < cb * 100:
            disp_row[x] = np.nan
            sbest[x] = -1
            continue
        d = np.float32(dmin + best)
        if subpix != 0 and best > klo and best < khi:
            d = refine_subpixel(d, srow[x, best - 1], cb, srow[x, best + 1], subpix)
        disp_row[x] = d
    if lr_diff >= 0:
        if D <= 256:
            lr_check_sum_row(srow, D, dmin, lr_diff, disp_row, sbest, sright.view(np.uint16))
        else:
            lr_check_row(srow, D, dmin, lr_diff, disp_row, sbest, sright, KEY_MAX, KEY_SHIFT)


@nb.njit(cache=True)
def _lr_window_start(wmin, warg):
    """The empty window of :func:`lr_window_step`."""
    for k in range(wmin.shape[0]):
        wmin[k] = np.uint16(0xFFFF)
        warg[k] = np.uint16(255)


@nb.njit(cache=True)
def _lr_window_finish(warg, rk, dmin, lr_diff, disp_row, best):
    """The right columns still in the window after the last left pixel into ``rk``, then the
    check itself (see :func:`lr_check_sum_row`)."""
    W = rk.shape[0]
    Dp = warg.shape[0]
    for k in range(Dp):
        xo = W - 1 - dmin - k
        if xo >= 0 and xo <= W - 1:
            rk[xo] = warg[k]
    for x in range(W):
        b = best[x]
        xr = x - dmin - b
        if b < 0 or xr < 0 or xr > W - 1:  # no pixel, or a match outside the right image
            continue
        if abs(np.int64(rk[xr]) - b) > lr_diff:
            disp_row[x] = np.nan


@nb.njit(cache=True)
def lr_check_sum_row(srow, D, dmin, lr_diff, disp_row, best, scratch):
    """:func:`~stereoslam.stereo._wta_kernels.lr_check_row` (``D <= 256``, the same results) on
    the uint16 sums ``srow`` (W, Dp) (each < 0xFFFF): the right-referenced winners come from a
    window of ``Dp`` right columns slid over the left pixels in order (:func:`lr_window_step`,
    whose lane ``k`` holds right column ``x - dmin - k``), in ``scratch`` (>= W + 2 Dp) uint16.

    Measured (Motorcycle, 64 d, one thread, an AVX2 EPYC): about 4 ms a frame against 9.8 ms for the
    int32 keys ``cost << 8 | k`` updated per pixel in a reversed right row (lr_check_row's
    strided column order kept the store buffer from forwarding shifted loads, but each pixel
    still read and wrote 8 vectors of keys built with 6 operations each)."""
    W, Dp = srow.shape
    nvec = Dp // LANES
    wmin = scratch[0:Dp]
    warg = scratch[Dp : 2 * Dp]
    rk = scratch[2 * Dp : 2 * Dp + W]
    _lr_window_start(wmin, warg)
    for x in range(W):
        # candidates k of pixel x: its match x - dmin - k inside the right image, k < D
        klo = min(max(0, x - (W - 1) - dmin), Dp)
        khi = max(min(D - 1, x - dmin), -1)
        out = lr_window_step(srow, x * Dp, wmin, warg, nvec, klo, khi)
        xo = x - dmin - Dp  # the right column that left the window
        if xo >= 0 and xo <= W - 1:
            rk[xo] = np.uint16(out)
    _lr_window_finish(warg, rk, dmin, lr_diff, disp_row, best)


@nb.njit(cache=True, parallel=True)
def padded_hamming_volume(CL, CR, dmin, D, invalid, vol):
    """Hamming pixel costs of the census codes ``CL``, ``CR`` (H, W) uint64 into ``vol``
    (H, W, Dp) uint8 (``Dp = padded_depth(D)``): ``vol[y, x, k] = popcount(CL[y, x] ^
    CR[y, x - dmin - k])`` where ``0 <= x - dmin - k < W`` and ``k < D``, else ``invalid``
    (the first ``D`` lanes equal ``pixel_cost_volume_kernel``'s volume). Rows in parallel,
    each pixel one vector Hamming kernel (:func:`_padded_hamming_row`; its uint64-lane first
    version was 1.6x faster than the numba loops with a slice view per pixel and a second pass
    for the invalid disparities)."""
    H, W = CL.shape
    Dp = vol.shape[2]
    for y in nb.prange(H):
        rpad = np.empty(padded_len(W, dmin, Dp), np.uint64)
        _padded_hamming_row(CL, CR, y, dmin, D, invalid, vol, rpad)


@nb.njit(cache=True)
def _padded_hamming_row(CL, CR, y, dmin, D, invalid, vol, rpad):
    """Row ``y`` of :func:`padded_hamming_volume` (a plain function: loops inside a ``prange``
    body compile to slower code): the reversed padded right row (``rpad``'s memory, uint64
    scratch of ``padded_len(W, dmin, Dp)``) split into byte planes, then one
    :func:`hamming_costs_planes` per pixel."""
    W = CL.shape[1]
    Dp = vol.shape[2]
    O = max(0, -dmin)
    nvec = Dp // LANES
    row = y * W * Dp
    # the reversed padded right row as 8 byte planes, in rpad's memory (8 bytes per code)
    n = rpad.shape[0]
    planes = rpad.view(np.uint8).reshape((8, n))
    cr = CR[y]
    for j in range(n):
        c = cr[min(max(W - 1 - (j - O), 0), W - 1)]
        for p in range(8):
            planes[p, j] = np.uint8((c >> np.uint64(8 * p)) & np.uint64(0xFF))
    for x in range(W):
        k0 = min(D, max(0, x - dmin - (W - 1)))
        k1 = max(k0, min(D, x - dmin + 1))
        hamming_costs_planes(CL[y, x], planes, W - 1 - x + dmin + O, vol, row + x * Dp, nvec, k0, k1,
                             invalid)

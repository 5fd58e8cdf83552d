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
    hamming_costs_planes4,
    hamming_costs_planes6,
    lr_block_row1,
    lr_block_row2,
    lr_block_row3,
    lr_block_row4,
    lr_block_row5,
    lr_block_row6,
    lr_block_row7,
    lr_block_row8,
    lr_window_step,
    row_argmin,
    row_argmin3,
    sweep_row2,
    sweep_row2_plus,
    sweep_row4,
    sweep_row4_plus,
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
    first / second diagonal path vectors ``bufs`` (3, W + 1, Dp + LANES) uint16, their minima
    ``mins`` (2, W + 1) uint64 of the previous and the current row (by row parity; the packed
    return value of :func:`path_update4`: the vertical path's minimum in bits 16-31, the
    diagonals' in bits 32-47 and 48-63) and the horizontal path's vectors ``hb`` (3, Dp + LANES).

    Each direction's vectors are updated in place, one slot per column: the vertical path's
    vector of column ``x`` in slot ``x``, the diagonals' in slot ``(x - s * yi) mod W`` and
    ``(x + s * yi) mod W`` in row ``yi`` of a sweep with column step ``s`` (+1 forward, -1
    reverse), so that the step into pixel ``x`` reads its predecessor's vector from the very
    slot it writes (see :func:`sgm_sweep4`). Every vector ends in one chunk of PAD (the
    ``d + 1`` neighbour of its last lane, see :func:`path_update4`), and the lane before every
    vector of ``bufs`` is PAD too (its ``d - 1`` neighbour of lane 0, read by a shifted load).
    Slot ``W`` of ``bufs``, column ``W`` of ``mins`` and row 2 of ``hb`` are an all-zero vector
    (in ``bufs`` followed by its PAD chunk): a path start ``L_r = C`` is a step from it with
    minimum 0 (``min(0, P1, P1, P2) = 0``), so starts need no separate code."""
    # one PAD chunk before the first vector too: the lane before every vector is PAD (read as
    # the d - 1 neighbour of lane 0 by a load shifted by one lane, see path_update4)
    n = 3 * (W + 1) * (Dp + LANES)
    bufs = np.full(LANES + n, PAD, np.uint16)[LANES:].reshape((3, W + 1, Dp + LANES))
    bufs[:, W, :Dp] = 0
    hb = np.full((3, Dp + LANES), PAD, np.uint16)
    hb[2, :] = 0
    return bufs, np.zeros((2, W + 1), np.uint64), hb


@nb.njit(cache=True, nogil=True)
def sgm_sweep4(C, D, img, lut, P1, diagonals, reverse, yi0, yi1, bufs, mins, hb, S,
               fuse, other, dmin, uratio, subpix, lr_diff, disp, rowbuf, srow, sb, sr, extrapolate=False,
               CL=None, CR=None, invalid=0, rpad=None, hv_shift=0):
    """:func:`sgm_sweep` restructured for speed, with the same results on the first ``D``
    disparities. Volumes are padded to whole SIMD chunks: ``C`` (H, W, Dp) uint8, ``S``,
    ``other`` (H, W, Dp) uint16 with ``Dp = padded_depth(D)`` (lanes ``>= D`` of ``C`` are
    ignored, those of the sums are garbage); path state of :func:`sweep_state4`. The sums of
    row ``y`` go to ``S[y]``, or, with ``fuse``, plus ``other[y]`` to ``srow`` (W, Dp) uint16
    (:func:`sweep_row4_plus <stereoslam.stereo._sgm_simd_kernels.sweep_row4_plus>`), and then
    the winner-take-all of :func:`wta_summed_row` runs on them into ``disp[y]`` (``sb``, ``sr``
    (W,) int64 scratch). ``rowbuf`` is not used (it held the row's own sums, which the
    winner-take-all then added to ``other[y]`` into ``srow``: adding ``other[y]`` in the sweep,
    whose pixel loop hides the cold loads, and reading ``srow`` only in the winner search was
    0.94-0.95x the time of ``_match_sgm`` on Art, Teddy and KITTI 000046, two threads).

    Per pixel the directions are one :func:`path_update4` (vector code with no run-time overlap
    checks and no store-forwarding stalls: 1.7x faster than the numba loops it replaced), a
    whole row at a time in :func:`sweep_row4` (the pixel loop in vector code too, the P2 of the
    row from :func:`_row_p2` first, the vertical and diagonal vectors updated in place, see
    :func:`sweep_state4`: 0.83-0.90x the time of one call per pixel on Motorcycle, 64 and 80
    d, 4 directions, one thread; 0.91-0.97x with 2);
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
    (one pass over the volume less than a separate :func:`padded_hamming_volume`).

    ``hv_shift`` (0 or 1): the horizontal and the vertical paths enter the sums times
    ``1 << hv_shift`` (``SGMConfig.hv_weight``), the diagonal ones once, as in
    :func:`~stereoslam.stereo._sgm_weighted_kernels.sgm_pass_weighted` (a vector shift per chunk:
    no cost). With 1 a sweep's sum is at most ``6 (255 + 4000) = 25530`` and the two sweeps'
    51060: still uint16, as the winner-take-all needs (a larger weight would wrap it)."""
    H, W, Dp = C.shape
    nvec = Dp // LANES
    dlast = D - LANES * (nvec - 1)
    BS = Dp + LANES  # stride of the path vectors
    W1 = W + 1
    p1 = np.uint16(P1)
    step = -1 if reverse else 1
    # sums stored to S (read back only by the other sweep, much later) bypass the caches
    stream = (not fuse) and S.ctypes.data % 32 == 0
    # per row: the P2 of each pixel's four steps, packed as path_update4 packs the minima
    # (horizontal bits 0-15, vertical 16-31, diagonals 32-47 and 48-63), in one pass before
    # the sweep of the row so that its pixel loop loads one word (a path start is a step from
    # the zero vector: any P2 gives the same result there)
    p2q = np.empty(W, np.uint64)
    g4 = np.empty((4, W), np.uint8)
    lut16 = lut.astype(np.uint16)
    for yi in range(yi0, yi1):
        y = H - 1 - yi if reverse else yi
        yp = y - step if yi > 0 else y
        q = (yi + 1) & 1
        r = yi & 1
        _row_p2(img, lut16, y, yp, reverse, p2q, g4)
        # the diagonal paths' slots of this row: column x in slot (x + shift) mod W (in place:
        # the predecessor of x in the row before used the same slot, see sweep_state4)
        ashift = (-step * yi) % W
        bshift = (step * yi) % W
        crow = y * W * Dp
        T = srow if fuse else S[y]
        if CL is not None:
            _padded_hamming_row(CL, CR, y, dmin, D, invalid, C, rpad)
        if fuse:
            if diagonals:
                sweep_row4_plus(hb, bufs, C, T, p2q, mins, 0, W1 * BS, 2 * W1 * BS, ashift, bshift, q * W1,
                                r * W1, crow, W, reverse, yi == 0, p1, nvec, dlast, False, hv_shift, other[y])
            else:
                sweep_row2_plus(hb, bufs, C, T, p2q, mins, 0, W1 * BS, 2 * W1 * BS, ashift, bshift, q * W1,
                                r * W1, crow, W, reverse, yi == 0, p1, nvec, dlast, False, hv_shift, other[y])
            wta_summed_row(srow, D, dmin, uratio, subpix, lr_diff, disp[y], sb, sr, extrapolate)
        elif diagonals:
            sweep_row4(hb, bufs, C, T, p2q, mins, 0, W1 * BS, 2 * W1 * BS, ashift, bshift, q * W1, r * W1,
                       crow, W, reverse, yi == 0, p1, nvec, dlast, stream, hv_shift)
        else:
            sweep_row2(hb, bufs, C, T, p2q, mins, 0, W1 * BS, 2 * W1 * BS, ashift, bshift, q * W1, r * W1,
                       crow, W, reverse, yi == 0, p1, nvec, dlast, stream, hv_shift)


@nb.njit(cache=True)
def _row_p2(img, lut16, y, yp, reverse, p2q, g4):
    """``p2q[x]`` (W,) uint64: the P2 (:func:`_p2_table` as uint16 ``lut16``) of the steps into
    pixel ``(x, y)`` of a sweep, packed in 16-bit fields: from the horizontal predecessor (bits
    0-15), the vertical one in row ``yp`` (16-31), the first and the second diagonal one
    (32-47, 48-63); a predecessor outside the image is replaced by the nearest column (its P2
    is never used: a path start ignores it). Forward sweeps come from ``x - 1`` (horizontal,
    first diagonal) and ``x + 1`` (second diagonal), reverse ones the other way round. First
    the four intensity differences in uint8 lanes (``g4`` (4, W) uint8 scratch; the loop
    vectorises), then the table: 2x faster than both in one loop."""
    W = img.shape[1]
    cur = img[y]
    prev = img[yp]
    gh = g4[0]
    gv = g4[1]
    ga = g4[2]
    gb = g4[3]
    for x in range(1, W - 1):
        c = cur[x]
        h = cur[x + 1] if reverse else cur[x - 1]
        gh[x] = max(c, h) - min(c, h)
        v = prev[x]
        gv[x] = max(c, v) - min(c, v)
        a = prev[x + 1] if reverse else prev[x - 1]
        ga[x] = max(c, a) - min(c, a)
        b = prev[x - 1] if reverse else prev[x + 1]
        gb[x] = max(c, b) - min(c, b)
    for x in (0, W - 1):
        xl = max(x - 1, 0)
        xr = min(x + 1, W - 1)
        g = np.int64(cur[x])
        gh[x] = abs(g - np.int64(cur[xr if reverse else xl]))
        gv[x] = abs(g - np.int64(prev[x]))
        ga[x] = abs(g - np.int64(prev[xr if reverse else xl]))
        gb[x] = abs(g - np.int64(prev[xl if reverse else xr]))
    for x in range(W):
        p2q[x] = np.uint64(lut16[gh[x]]) | (np.uint64(lut16[gv[x]]) << np.uint64(16)) | \
            (np.uint64(lut16[ga[x]]) << np.uint64(32)) | (np.uint64(lut16[gb[x]]) << np.uint64(48))


def lr_sum_scratch_len(W: int, Dp: int) -> int:
    """Length of the uint16 ``scratch`` of :func:`lr_check_sum_row`: the window (2 Dp) and the
    right-referenced winners (W)."""
    return 2 * Dp + W


def lr_scratch_len(W: int, Dp: int, dmin: int) -> int:
    """Length of the int64 ``sright`` scratch of :func:`wta_sum_row` (it holds the
    :func:`lr_sum_scratch_len` uint16 slots of :func:`lr_check_sum_row`, or the W int64 ones of
    ``lr_check_row`` when D > 256)."""
    return W + Dp + abs(dmin) + 1


@nb.njit(cache=True, inline="always")
def _wta_klo(x, W, D, dmin, extrapolate):
    """The lowest candidate of pixel ``x`` in :func:`wta_sum_row` (> :func:`_wta_khi`: none)."""
    klo = max(0, x - (W - 1) - dmin)
    if extrapolate and klo <= min(D - 1, x - dmin):
        return 0
    return klo


@nb.njit(cache=True, inline="always")
def _wta_khi(x, W, D, dmin, extrapolate):
    """The highest candidate of pixel ``x`` in :func:`wta_sum_row`."""
    khi = min(D - 1, x - dmin)
    if extrapolate and max(0, x - (W - 1) - dmin) <= khi:
        return D - 1
    return khi


@nb.njit(cache=True)
def wta_summed_row(srow, D, dmin, uratio, subpix, lr_diff, disp_row, sbest, sright, extrapolate=False):
    """:func:`wta_sum_row` on the costs already summed in ``srow`` (W, Dp) uint16, as
    :func:`sweep_row4_plus <stereoslam.stereo._sgm_simd_kernels.sweep_row4_plus>` leaves them
    (the same results; the winner search only reads them: :func:`_summed_argmins`)."""
    wta_sum_row(srow, None, D, dmin, uratio, subpix, lr_diff, disp_row, srow, sbest, sright, extrapolate)


@nb.njit(cache=True)
def _summed_argmins(srow, D, dmin, sbest, extrapolate):
    """The vector part of :func:`wta_summed_row`: ``sbest[x]`` = :func:`row_argmin`'s packed
    result of pixel ``x`` (-1 where it has no candidate), three pixels with the same
    candidates a call (:func:`row_argmin3 <stereoslam.stereo._sgm_simd_kernels.row_argmin3>`;
    four a call spilled registers inside ``sgm_sweep4``)."""
    W, Dp = srow.shape
    nvec = Dp // LANES
    for x0 in range(0, W, 3):
        if x0 + 2 < W:
            k0 = _wta_klo(x0, W, D, dmin, extrapolate)
            k3 = _wta_khi(x0 + 2, W, D, dmin, extrapolate)
            k1 = _wta_klo(x0 + 2, W, D, dmin, extrapolate)
            k2 = _wta_khi(x0, W, D, dmin, extrapolate)
            if k0 == k1 and k2 == k3 and k0 <= k2:  # the same candidates for all three
                o = x0 * Dp
                r0, r1, r2 = row_argmin3(srow, o, o + Dp, o + 2 * Dp, nvec, k0, k0, k0, k2, k2, k2)
                sbest[x0] = r0
                sbest[x0 + 1] = r1
                sbest[x0 + 2] = r2
                continue
        for x in range(x0, min(x0 + 3, W)):
            klo = _wta_klo(x, W, D, dmin, extrapolate)
            khi = _wta_khi(x, W, D, dmin, extrapolate)
            sbest[x] = -1 if klo > khi else row_argmin(srow, x * Dp, nvec, klo, khi)


@nb.njit(cache=True)
def wta_sum_row(a, b, D, dmin, uratio, subpix, lr_diff, disp_row, srow, sbest, sright, extrapolate=False):
    """:func:`~stereoslam.stereo._wta_kernels.wta_row` (same arguments and results) on the
    costs ``a + b`` of one row, ``a``, ``b`` (W, Dp) uint16 with ``Dp = padded_depth(D)``
    (lanes ``>= D`` ignored; the sums must not exceed 0xFFFE, true of two sweeps' sums);
    ``b = None``: the costs are ``srow`` itself (``a`` is ``srow``, :func:`wta_summed_row`).

    The sums go to ``srow`` (W, Dp) uint16 scratch and each pixel's winner, its cost and the
    uniqueness competitor come from one :func:`row_argmin <stereoslam.stereo._sgm_simd_kernels.row_argmin>`
    pass over them (:func:`_summed_argmins`; uint16 vector code, about half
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
    # first the vector part of every pixel (sbest holds row_argmin's packed result, -1 where
    # there is no candidate; _summed_argmins), then the scalar tests: apart, the vector chains
    # of reductions overlap and the tests' mispredicted branches stall nothing (interleaved
    # pixel by pixel, pairing gained nothing)
    if b is not None:  # the sums, also read by the left-right check
        for x in range(W):
            for k in range(Dp):
                srow[x, k] = np.uint16(a[x, k] + b[x, k])
    _summed_argmins(srow, D, dmin, sbest, extrapolate)
    for x in range(W):
        r = sbest[x]
        if r < 0:
            disp_row[x] = np.nan
            continue
        klo = max(0, x - (W - 1) - dmin)
        khi = min(D - 1, x - dmin)
        if extrapolate:
            klo = 0
            khi = D - 1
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
def _lr_window_finish(warg, rk, dmin):
    """The right columns still in the window after the last left pixel into ``rk`` (see
    :func:`_right_winners`)."""
    W = rk.shape[0]
    Dp = warg.shape[0]
    for k in range(Dp):
        xo = W - 1 - dmin - k
        if xo >= 0 and xo <= W - 1:
            rk[xo] = warg[k]


@nb.njit(cache=True)
def _lr_check_rk(rk, dmin, lr_diff, disp_row, best):
    """The check of :func:`lr_check_sum_row` from the right-referenced winners ``rk``."""
    W = rk.shape[0]
    for x in range(W):
        b = best[x]
        xr = x - dmin - b
        if b < 0 or xr < 0 or xr > W - 1:  # no pixel, or a match outside the right image
            continue
        if abs(np.int64(rk[xr]) - b) > lr_diff:
            disp_row[x] = np.nan


@nb.njit(cache=True)
def _right_winners(srow, D, dmin, scratch):
    """The right-referenced winners of :func:`lr_check_sum_row` (``D <= 256``): ``rk[xr]``, the
    first ``k`` of the smallest ``srow[xr + dmin + k, k]`` of right column ``xr`` over its
    candidates (255 where it has none), in ``scratch`` (>= :func:`lr_sum_scratch_len`) uint16,
    which holds the window too.

    Returns
    -------
    rk : (W,) uint16
        A view of ``scratch``.
    """
    W, Dp = srow.shape
    nvec = Dp // LANES
    wmin = scratch[0:Dp]
    warg = scratch[Dp : 2 * Dp]
    rk = scratch[2 * Dp : 2 * Dp + W]
    # the window in registers, moved a chunk per 16 left pixels (lr_block_row<n>, which masks
    # k >= D in the last two chunks only: Dp = padded_depth(D)), else in memory, moved a lane
    # per pixel (lr_window_step)
    if nvec <= 8 and Dp - D < LANES:
        if nvec == 1:
            lr_block_row1(srow, rk, W, D, dmin)
        elif nvec == 2:
            lr_block_row2(srow, rk, W, D, dmin)
        elif nvec == 3:
            lr_block_row3(srow, rk, W, D, dmin)
        elif nvec == 4:
            lr_block_row4(srow, rk, W, D, dmin)
        elif nvec == 5:
            lr_block_row5(srow, rk, W, D, dmin)
        elif nvec == 6:
            lr_block_row6(srow, rk, W, D, dmin)
        elif nvec == 7:
            lr_block_row7(srow, rk, W, D, dmin)
        else:
            lr_block_row8(srow, rk, W, D, dmin)
        return rk
    _lr_window_start(wmin, warg)
    for x in range(W):
        # candidates k of pixel x: its match x - dmin - k inside the right image, k < D
        klo = min(max(0, x - (W - 1) - dmin), Dp)
        khi = max(min(D - 1, x - dmin), -1)
        out = lr_window_step(srow, x * Dp, wmin, warg, nvec, klo, khi)
        xo = x - dmin - Dp  # the right column that left the window
        if xo >= 0 and xo <= W - 1:
            rk[xo] = np.uint16(out)
    _lr_window_finish(warg, rk, dmin)
    return rk


@nb.njit(cache=True)
def lr_check_sum_row(srow, D, dmin, lr_diff, disp_row, best, scratch):
    """:func:`~stereoslam.stereo._wta_kernels.lr_check_row` (``D <= 256``, the same results) on
    the uint16 sums ``srow`` (W, Dp) (each < 0xFFFF): the right-referenced winners come from a
    window of ``Dp`` right columns slid over the left pixels in order (:func:`lr_window_step`,
    whose lane ``k`` holds right column ``x - dmin - k``; where ``Dp <= 128`` is
    ``padded_depth(D)`` it moves a chunk per 16 left pixels,
    :func:`lr_block_row<n> <stereoslam.stereo._sgm_simd_kernels.lr_block_row1>`), in
    ``scratch`` (>= :func:`lr_sum_scratch_len`) uint16 (:func:`_right_winners`).

    Measured (Motorcycle, 64 d, one thread, an AVX2 EPYC): about 4 ms a frame against 9.8 ms for the
    int32 keys ``cost << 8 | k`` updated per pixel in a reversed right row (lr_check_row's
    strided column order kept the store buffer from forwarding shifted loads, but each pixel
    still read and wrote 8 vectors of keys built with 6 operations each)."""
    rk = _right_winners(srow, D, dmin, scratch)
    _lr_check_rk(rk, dmin, lr_diff, disp_row, best)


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


@nb.njit(cache=True, inline="always")
def _reversed_planes(cr, planes, O, nplanes):
    """``planes[p, j]`` (p < ``nplanes``, a constant after inlining: the loop over the planes
    unrolls) = byte ``p`` of ``cr[W - 1 - (j - O)]``, the column clamped to the row."""
    W = cr.shape[0]
    n = planes.shape[1]
    for p in range(nplanes):
        pl = planes[p]
        sh = np.uint64(8 * p)
        # the row's columns, reversed (a loop over a reversed view, indexed from 0, that
        # vectorises), then the clamped ends; one pixel at a time over all planes, as before,
        # took 0.245 against 0.202 ms per half of Art's rows, and the Hamming rows went from
        # 1.93 to 1.81 ms (KITTI 5.09 to 4.73, one thread)
        top = min(n, O + W)
        src = cr[::-1]
        dst = pl[O:top]
        for i in range(top - O):
            dst[i] = np.uint8((src[i] >> sh) & np.uint64(0xFF))
        hi = np.uint8((cr[W - 1] >> sh) & np.uint64(0xFF))
        for j in range(min(O, n)):
            pl[j] = hi
        lo = np.uint8((cr[0] >> sh) & np.uint64(0xFF))
        for j in range(top, n):
            pl[j] = lo


@nb.njit(cache=True)
def _padded_hamming_row(CL, CR, y, dmin, D, invalid, vol, rpad):
    """Row ``y`` of :func:`padded_hamming_volume` (a plain function: loops inside a ``prange``
    body compile to slower code): the reversed padded right row (``rpad``'s memory, uint64
    scratch of ``padded_len(W, dmin, Dp)``) split into byte planes, then one
    :func:`hamming_costs_planes` per pixel, over the planes that hold bits of the row's codes
    only (6 of 8 for census 7x7: -25 % of the popcounts)."""
    W = CL.shape[1]
    Dp = vol.shape[2]
    O = max(0, -dmin)
    nvec = Dp // LANES
    row = y * W * Dp
    # the byte planes that hold bits of this row's codes (census codes of w*h - 1 bits: 6 of
    # the 8 for 7x7); the others are zero on both sides and add nothing to the popcounts
    used = np.uint64(0)
    cl = CL[y]
    cr = CR[y]
    for x in range(W):
        used |= cl[x] | cr[x]
    nplanes = 8
    while nplanes > 0 and (used >> np.uint64(8 * (nplanes - 1))) == 0:
        nplanes -= 1
    # the reversed padded right row as byte planes, in rpad's memory (8 bytes per code)
    n = rpad.shape[0]
    planes = rpad.view(np.uint8).reshape((8, n))
    if nplanes > 6:
        _reversed_planes(cr, planes, O, 8)
    elif nplanes > 4:
        _reversed_planes(cr, planes, O, 6)
    else:
        _reversed_planes(cr, planes, O, 4)
    if nplanes > 6:
        for x in range(W):
            k0 = min(D, max(0, x - dmin - (W - 1)))
            k1 = max(k0, min(D, x - dmin + 1))
            hamming_costs_planes(cl[x], planes, W - 1 - x + dmin + O, vol, row + x * Dp, nvec, k0, k1, invalid)
    elif nplanes > 4:
        for x in range(W):
            k0 = min(D, max(0, x - dmin - (W - 1)))
            k1 = max(k0, min(D, x - dmin + 1))
            hamming_costs_planes6(cl[x], planes, W - 1 - x + dmin + O, vol, row + x * Dp, nvec, k0, k1, invalid)
    else:
        for x in range(W):
            k0 = min(D, max(0, x - dmin - (W - 1)))
            k1 = max(k0, min(D, x - dmin + 1))
            hamming_costs_planes4(cl[x], planes, W - 1 - x + dmin + O, vol, row + x * Dp, nvec, k0, k1, invalid)

"""numba kernels of Birchfield-Tomasi pixel-to-pixel stereo (IJCV 1999 / ICCV 1998).

Scanline DP over matches ``(x, delta)`` (left column ``x``, right column ``y = x - delta``,
``0 <= delta < D``); a match sequence costs
``N_occ * kappa_occ - N_m * kappa_r + sum d_BT(x, y)``, with ``N_occ`` the number of
occlusions (runs of unmatched pixels, each charged once). With ``phi(x, delta)`` the best cost of
a sequence ending in match ``(x, delta)``:

``phi(x, delta) = d_BT - kappa_r + min{
    phi(x-1, delta)                                         (no gap),
    kappa_occ + min_{delta' > delta} phi(x-1, delta')       (right pixels skipped; the
                                                             disparity drops: allowed only if the
                                                             left intensity varies at x - 1),
    kappa_occ + min_{delta' < delta} phi(y-1+delta', delta') (left pixels skipped; the
                                                             disparity rises: allowed only if the
                                                             left intensity varies at x),
    start }``

where "varies at x" means ``max - min`` of ``I_L(x-1..x+1) >= edge_threshold`` and
``start = kappa_occ`` if ``y > 0`` else 0 (left pixels left of the first match are outside the
right view). A sequence may end anywhere; ending before the last left pixel costs one more
occlusion. Ties prefer the order listed. Unmatched left pixels are NaN.

Two implementations give identical results: the reference row kernel (:func:`bt_row` /
:func:`bt_image_ref`, int64 states, one scanline at a time) and the fast kernel
(:func:`bt_image_fast`, int16 states, a block of scanlines per SIMD loop; used whenever
:func:`fast_path_ok`). The postprocessing :func:`bt_propagate` treats all lines of a block at
once (the tests pin it to a one-line-at-a-time reference).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from stereoslam.stereo._block_kernels import bt_cost_row

INF = np.int64(1) << 40


@nb.njit(cache=True)
def bt_row(cost, l, D, kocc, kr, edge, back, disp):
    """One scanline. ``cost`` (N, D) uint8 BT dissimilarity (index delta); ``l`` (N,) uint8;
    ``back`` (N, D) int32 scratch (back pointers: predecessor delta, -1 start, -2 impossible);
    output ``disp`` (N,) float32.

    The prefix minima over the matches of one right pixel ``y`` are kept indexed by the left
    column ``x = y + delta`` of their last term, so only three columns of them (and two of
    ``phi``) are alive: ``Rm[x, k] = min_{k' <= k} phi(x - k + k', k')``, updated as
    ``Rm[x, k] = min(Rm[x-1, k-1], phi(x, k))`` (ties keep the smaller ``k'``) and queried at
    ``Rm[x-2, k-1]`` for the match ``(x, k)``. No state of a column depends on another state of
    the same column, so the loop over ``delta`` is written with selects and vectorises.
    """
    N = l.shape[0]
    phi_prev = np.full(D, INF, np.int64)
    phi_cur = np.full(D, INF, np.int64)
    # rm[c, k + 1] holds Rm at delta k; rm[c, 0] = INF pads delta -1
    rm = np.full((3, D + 1), INF, np.int64)
    ra = np.zeros((3, D + 1), np.int32)
    suf = np.empty(D + 1, np.int64)
    sufarg = np.empty(D + 1, np.int32)
    var = np.empty(N, np.bool_)
    for x in range(N):
        a = np.int32(l[max(x - 1, 0)])
        b = np.int32(l[x])
        c = np.int32(l[min(x + 1, N - 1)])
        var[x] = max(a, max(b, c)) - min(a, min(b, c)) >= edge
    best_end = INF
    bx = -1
    bk = -1
    for x in range(N):
        suf[D] = INF
        sufarg[D] = -1
        if x > 0:
            for k in range(D - 1, -1, -1):
                v = phi_prev[k]
                if v <= suf[k + 1]:
                    suf[k] = v
                    sufarg[k] = k
                else:
                    suf[k] = suf[k + 1]
                    sufarg[k] = sufarg[k + 1]
        c0 = x % 3  # Rm column x
        c1 = (x + 2) % 3  # column x - 1
        c2 = (x + 1) % 3  # column x - 2
        gap_down = x > 0 and var[x - 1]
        gap_up = var[x]
        endc = kocc if x < N - 1 else 0
        rm0 = rm[c0]
        rm1 = rm[c1]
        rm2 = rm[c2]
        ra0 = ra[c0]
        ra1 = ra[c1]
        ra2 = ra[c2]
        bx_row = back[x]
        crow = cost[x]
        for k in range(D):
            y = x - k
            best = kocc if y > 0 else np.int64(0)
            arg = np.int32(-1)
            v = phi_prev[k]
            t = (y > 0) & (v < INF) & (v <= best)
            best = v if t else best
            arg = np.int32(k) if t else arg
            v = kocc + suf[k + 1]
            t = gap_down & (suf[k + 1] < INF) & (v < best)
            best = v if t else best
            arg = sufarg[k + 1] if t else arg
            v = kocc + rm2[k]
            t = gap_up & (y > 0) & (rm2[k] < INF) & (v < best)
            best = v if t else best
            arg = ra2[k] if t else arg
            ok = y >= 0
            ph = best + np.int64(crow[k]) - kr
            ph = ph if ok else INF
            phi_cur[k] = ph
            bx_row[k] = arg if ok else np.int32(-2)
            t = (k == 0) | (rm1[k] > ph)
            rm0[k + 1] = ph if t else rm1[k]
            ra0[k + 1] = np.int32(k) if t else ra1[k]
        # best end state of this column (first minimum in k)
        m = INF
        for k in range(D):
            m = min(m, phi_cur[k])
        if m < INF and m + endc < best_end:
            best_end = m + endc
            bx = x
            bk = 0
            while phi_cur[bk] != m:
                bk += 1
        for k in range(D):
            phi_prev[k] = phi_cur[k]
    for x in range(N):
        disp[x] = np.nan
    x = bx
    k = bk
    while x >= 0 and k >= 0:
        disp[x] = k
        p = back[x, k]
        if p < 0:
            break
        if p >= k:
            x = x - 1
        else:
            x = x - k - 1 + p
        k = p


@nb.njit(cache=True, parallel=True)
def bt_image_ref(L, R, D, kocc, kr, edge, disp):
    """Reference Birchfield-Tomasi DP of every row (rows in parallel, int64 states); the BT costs of a row are computed
    on the fly (:func:`bt_cost_row`, impossible disparities 255)."""
    H, N = L.shape
    for y in nb.prange(H):
        back = np.empty((N, D), np.int32)
        cost = np.empty((N, D), np.uint8)
        bt_cost_row(L[y], R[y], 0, D, np.uint8(255), cost)
        bt_row(cost, L[y], D, kocc, kr, edge, back, disp[y])


# ---------------------------------------------------------------- lane-parallel fast path
#
# The same DP, run on a block of ``nl`` scanlines at once with the scanline index innermost:
# every state array is (..., nl), so each step of the recursion (the suffix-min scan over delta, the
# transitions, the running end-state search) is a straight SIMD loop over lanes with exactly
# the per-row semantics and tie rules of :func:`bt_row` (the rows' DPs are independent; only
# the intensity-variation flags and the costs differ between lanes). The BT cost is computed
# inline from per-lane neighbourhood minima / maxima (the formula of :func:`bt_cost_row` at
# ``dmin = 0``; pinned to it by the tests).
#
# All states are int16. Overflow-freedom (kappa_occ, kappa_r >= 0, 0 <= d_BT <= 255): a
# reachable ``phi(x, delta)`` is ``best + d_BT - kappa_r`` with ``best <= start <= kappa_occ``
# (the start is always a candidate), so ``phi <= kappa_occ + 255``; by induction every candidate
# of column x is ``>= -kappa_r * x`` (occlusions cost >= 0), so ``phi >= -kappa_r * N``. Hence
# with ``FAST_INF = 2**14``: finite states lie in ``[-kappa_r N, kappa_occ + 255]``, transition
# candidates and end costs in ``[-kappa_r N, 2 kappa_occ + 255]``, and the largest sum formed,
# ``kappa_occ + FAST_INF``, stays below 2**15 whenever :func:`fast_path_ok` holds
# (``kappa_occ <= 8000`` so ``2 kappa_occ + 255 < FAST_INF``; ``kappa_r N <= 32000``).
# Every int16 result is formed with an explicit cast so LLVM keeps 16-bit vector lanes.
#
# Vectorisation notes (measured with LLVM's remarks and timings, numba 0.68 / LLVM 20): the
# lane count must be a runtime value (a constant trip count makes LLVM fully unroll the lane
# loops or refuse the runtime alias checks, and the code stays scalar). LLVM hoists the alias
# checks of a lane loop out of the enclosing delta loop, comparing the address ranges over
# *all* delta: a loop must therefore never read a row of an array it writes other rows of,
# and the rotating state buffers are separate arrays swapped by reference (slices of one
# array, or a descending delta loop, fail the hoisted check at run time and the scalar
# fallback runs, 5-10x slower). The
# running first-minimum over delta is not fused into the transition loop (it blocks
# vectorisation) but read off the next column's suffix-min scan (``suf[0], sufa[0]``, ties to
# the smaller delta, as in :func:`bt_row`); the guards of :func:`bt_row` that are implied
# by the invariants are dropped (see the transition loop). On AVX2 (no masked 16-bit loads)
# every select of a lane loop must be branch-free and the transition and end-state loops live
# in functions of their own (:func:`_bt_column`, :func:`_bt_end_step`, :func:`_bt_suffix_step`),
# else LLVM leaves them scalar there: 540 ms against 62 ms (CPU time, Motorcycle, 128
# disparities, ``NUMBA_CPU_NAME=haswell``), where AVX-512 vectorised them either way. 128 lanes amortise the per-delta
# loop overhead best (measured: 16 / 32 / 64 / 128 / 256 lanes: 15.8 / 10.4 / 8.5 / 7.7 /
# 8.9 ms at 324 x 248, 160 d); back pointers are stored as ``predecessor + 2`` (0:
# impossible, 1: start), uint8 when D <= 253, else uint16: (N, D, 128) per block (14 MB at
# 704 x 160).

LANES = 128
FAST_INF = np.int16(1 << 14)


BACK_BUDGET = 32 << 20  # bytes of back pointers per block


def fast_path_ok(N: int, kocc: int, kr: int) -> bool:
    """Whether the int16 lane kernel is exact for width ``N`` and the penalties (see above)."""
    return 0 <= kocc <= 8000 and 0 <= kr and kr * N <= 32000


def lanes_for(N: int, D: int) -> int:
    """Rows per block for width ``N`` and ``D`` disparities: :data:`LANES`, fewer (a multiple
    of 16, at least 16) where a block's back pointers would exceed :data:`BACK_BUDGET`."""
    per_lane = max(1, N * D * (1 if D <= 253 else 2))
    return int(max(16, min(LANES, BACK_BUDGET // per_lane // 16 * 16)))


@nb.njit(cache=True, inline="never")
def _bt_suffix_step(nl, k, pk, s1, sa1, s0, sa0):
    """One delta of the suffix-minimum scan of :func:`_bt_block`: ``s0 = min(pk, s1)`` (ties: ``pk``)
    with its argument."""
    for lane in range(nl):
        v = pk[lane]
        w = s1[lane]
        wa = sa1[lane]
        m = -np.int16(v <= w)  # 0 or -1: branch-free selects keep the loads unconditional
        s0[lane] = min(v, w)
        sa0[lane] = (k & m) | (wa & ~m)


@nb.njit(cache=True, inline="never")
def _bt_end_step(nl, xm1, endc, m, am, best_end, bx, bk):
    """The running best end state of :func:`_bt_block` after column ``xm1``."""
    for lane in range(nl):
        mm = m[lane]
        e = np.int16(mm + endc)
        be = best_end[lane]
        bxo = bx[lane]
        bko = bk[lane]
        amv = am[lane]
        t = (mm < FAST_INF) & (e < be)
        m16 = -np.int16(t)
        m32 = -np.int32(t)
        best_end[lane] = (e & m16) | (be & ~m16)
        bx[lane] = (xm1 & m32) | (bxo & ~m32)
        bk[lane] = (amv & m16) | (bko & ~m16)


@nb.njit(cache=True, inline="never")
def _bt_column(x, kv, nl, kocc, kr, pp, suf, sufa, rm2, ra2, rm1, ra1, rm0, ra0, pc, bxr, ir2, rmn, rmx, cl2, cmn,
               cmx, gd, gu):
    """The transitions of column ``x`` of :func:`_bt_block` for ``delta < kv``, every lane.

    The guards of :func:`bt_row` are implied here: best <= start <= kappa_occ < INF, so an INF
    candidate (v = INF or kappa_occ + INF) never wins; at y = 0 (k = x) the no-gap and left-gap
    candidates read never-written (INF) states (pp[x]: delta x of column x - 1; rm2[x]: delta
    x - 1 of column x - 2); rm1[0] is the INF pad, so k = 0 always takes phi.

    A function of its own (not inlined), whose lane loop indexes the 2-D states directly: inside
    :func:`_bt_block` LLVM vectorises neither this loop nor the row-view version of it for AVX2.
    Every select is branch-free (``(a & m) | (b & ~m)`` with ``m`` 0 or -1, or ``min``): from a
    ternary numba emits a branch, LLVM sinks the load of the unchosen operand into it, and a
    conditional 16-bit load vectorises only with AVX-512BW's masked loads (AVX2 has none), so
    on AVX2 the whole kernel ran scalar (slower than the int64 reference).
    """
    i16 = np.int16
    for k in range(kv):
        y = x - k
        start = kocc if y > 0 else i16(0)
        kk = i16(k)
        for lane in range(nl):
            best = start
            arg = i16(-1)
            v = pp[k, lane]
            s1v = suf[k + 1, lane]
            sa1v = sufa[k + 1, lane]
            r2v = rm2[k, lane]
            a2v = ra2[k, lane]
            g1 = gd[lane]
            g2 = gu[lane]
            t = v <= best
            best = v if t else best
            arg = kk if t else arg
            v = i16(kocc + s1v)
            m = -i16(g1 & (v < best))
            best = (v & m) | (best & ~m)
            arg = (sa1v & m) | (arg & ~m)
            v = i16(kocc + r2v)
            m = -i16(g2 & (v < best))
            best = (v & m) | (best & ~m)
            arg = (a2v & m) | (arg & ~m)
            il = cl2[lane]
            ir = ir2[y, lane]
            d1 = max(i16(0), max(i16(il - rmx[y, lane]), i16(rmn[y, lane] - il)))
            d2 = max(i16(0), max(i16(ir - cmx[lane]), i16(cmn[lane] - ir)))
            ph = i16(best + i16(min(d1, d2) >> 1) - kr)
            pc[k, lane] = ph
            bxr[k, lane] = arg + i16(2)
            q = rm1[k, lane]
            a1v = ra1[k, lane]
            m = -i16(q > ph)
            rm0[k + 1, lane] = min(q, ph)
            ra0[k + 1, lane] = (kk & m) | (a1v & ~m)


@nb.njit(cache=True)
def _bt_block(L, R, r0, nl, D, kocc_, kr_, edge, back_dtype, disp):
    """Rows ``r0 .. r0 + nl - 1`` of :func:`bt_image_fast` (rows past the image repeat the
    last one; their results are dropped)."""
    H, N = L.shape
    i16 = np.int16
    INF = FAST_INF
    kocc = i16(kocc_)
    kr = i16(kr_)
    nrow = min(nl, H - r0)
    # per-lane BT neighbourhoods of the doubled intensities, and the variation flags
    il2 = np.empty((N, nl), np.int16)
    ir2 = np.empty((N, nl), np.int16)
    lmn = np.empty((N, nl), np.int16)
    lmx = np.empty((N, nl), np.int16)
    rmn = np.empty((N, nl), np.int16)
    rmx = np.empty((N, nl), np.int16)
    var = np.empty((N, nl), np.bool_)
    for lane in range(nl):
        r = r0 + min(lane, nrow - 1)
        for side in range(2):
            I = L[r] if side == 0 else R[r]
            for x in range(N):
                c = 2 * np.int32(I[x])
                a = np.int32(I[max(x - 1, 0)]) + np.int32(I[x])
                b = np.int32(I[min(x + 1, N - 1)]) + np.int32(I[x])
                mn = min(c, min(a, b))
                mx = max(c, max(a, b))
                if side == 0:
                    il2[x, lane] = c
                    lmn[x, lane] = mn
                    lmx[x, lane] = mx
                    p = np.int32(I[max(x - 1, 0)])
                    q = np.int32(I[x])
                    s = np.int32(I[min(x + 1, N - 1)])
                    var[x, lane] = max(p, max(q, s)) - min(p, min(q, s)) >= edge
                else:
                    ir2[x, lane] = c
                    rmn[x, lane] = mn
                    rmx[x, lane] = mx
    # separate buffers rotated by reference (LLVM's alias checks then see disjoint ranges)
    pp = np.full((D, nl), INF, np.int16)  # phi of column x - 1
    pc = np.full((D, nl), INF, np.int16)  # phi of column x
    suf = np.full((D + 1, nl), INF, np.int16)
    sufa = np.full((D + 1, nl), -1, np.int16)
    rm0 = np.full((D + 1, nl), INF, np.int16)  # Rm of column x, x - 1, x - 2
    rm1 = np.full((D + 1, nl), INF, np.int16)
    rm2 = np.full((D + 1, nl), INF, np.int16)
    ra0 = np.zeros((D + 1, nl), np.int16)
    ra1 = np.zeros((D + 1, nl), np.int16)
    ra2 = np.zeros((D + 1, nl), np.int16)
    back = np.empty((N, D, nl), back_dtype.dtype)
    best_end = np.full(nl, INF, np.int16)
    bx = np.full(nl, -1, np.int32)
    bk = np.full(nl, -1, np.int16)
    gd = np.empty(nl, np.bool_)
    # States never written keep their initial INF: at column x the matches delta > x are
    # impossible, and every buffer (phi of x - 2, Rm of x - 3, suffix minima of x - 2) was
    # impossible there too; their back pointers are never followed (a path only visits
    # finite states).
    for x in range(N + 1):
        if x > 0:
            pp, pc = pc, pp
            rm0, rm1, rm2 = rm2, rm0, rm1
            ra0, ra1, ra2 = ra2, ra0, ra1
            # suffix minima of column x - 1 (ties: the smaller delta); suf[0], sufa[0] are
            # then its first minimum, i.e. the best end state of column x - 1
            for k in range(min(D, x) - 1, -1, -1):
                pk = pp[k]
                s1 = suf[k + 1]
                sa1 = sufa[k + 1]
                s0 = suf[k]
                sa0 = sufa[k]
                _bt_suffix_step(nl, i16(k), pk, s1, sa1, s0, sa0)
            endc = kocc if x < N else i16(0)
            m = suf[0]
            am = sufa[0]
            _bt_end_step(nl, np.int32(x - 1), endc, m, am, best_end, bx, bk)
            if x == N:
                break
            for lane in range(nl):
                gd[lane] = var[x - 1, lane]
        else:
            for lane in range(nl):
                gd[lane] = False
        kv = min(D, x + 1)  # matches (x, k) with y = x - k >= 0
        _bt_column(x, kv, nl, kocc, kr, pp, suf, sufa, rm2, ra2, rm1, ra1, rm0, ra0, pc, back[x], ir2, rmn, rmx,
                   il2[x], lmn[x], lmx[x], gd, var[x])
    # backtrack all lanes together, column by column (a path's next column is always smaller),
    # so the back pointers are read in memory order
    curk = np.empty(nl, np.int32)
    for lane in range(nrow):
        out = disp[r0 + lane]
        for x in range(N):
            out[x] = np.nan
        curk[lane] = bk[lane]
    for x in range(N - 1, -1, -1):
        bx_ = back[x]
        for lane in range(nrow):
            k = curk[lane]
            if bx[lane] != x or k < 0:
                continue
            disp[r0 + lane, x] = k
            p = np.int32(bx_[k, lane]) - 2
            if p < 0:
                bx[lane] = -1
                continue
            bx[lane] = x - 1 if p >= k else x - k - 1 + p
            curk[lane] = p


@nb.njit(cache=True, parallel=True)
def bt_image_fast(L, R, D, kocc, kr, edge, nl, disp):
    """:func:`bt_image_ref` computed ``nl`` rows at a time (blocks in parallel; the callers
    pass :data:`LANES`), bit-identical to it whenever :func:`fast_path_ok` holds."""
    H, N = L.shape
    if N == 0:
        return
    nblk = (H + nl - 1) // nl
    for b in nb.prange(nblk):
        r0 = b * nl
        # the last block gets only the lanes it needs (a multiple of 16, the SIMD width)
        lanes = min(nl, (H - r0 + 15) // 16 * 16)
        if D <= 253:
            _bt_block(L, R, r0, lanes, D, kocc, kr, edge, np.empty(0, np.uint8), disp)
        else:
            _bt_block(L, R, r0, lanes, D, kocc, kr, edge, np.empty(0, np.uint16), disp)


PROP_BLOCK = 256


@nb.njit(cache=True)
def _propagate_cols(d, img, c0, c1, reliable, edge, only_nan, out):
    """Propagation (see :func:`bt_propagate`) along axis 0 of the columns ``c0 .. c1 - 1`` of ``d`` / ``img``
    (n, m) into ``out``, all columns at once (the column index innermost, so every step is a
    SIMD loop; the same run detection, nearest-run choice, edge stops and tie rule)."""
    n = d.shape[0]
    w = c1 - c0
    if n == 0 or w <= 0:
        return
    run = np.empty((n, w), np.int32)
    rel = np.empty((n, w), np.bool_)
    vdown = np.empty((n, w), np.float32)
    ddown = np.empty((n, w), np.int32)
    cur = np.empty(w, np.float32)
    dist = np.empty(w, np.int32)
    nan = np.float32(np.nan)
    far = np.int32(n + 1)
    # length of the run of equal values ending at each pixel (NaN never equals: runs of 1)
    # (LLVM checks the aliasing of the row slices once per column block, over all rows, so a
    # loop never reads a row of an array it writes; running values live in (w,) buffers)
    for j in range(w):
        dist[j] = 0
    for i in range(n):
        di = d[i, c0:c1]
        dp = d[max(i - 1, 0), c0:c1]
        ri = run[i]
        for j in range(w):
            t = dist[j] + 1 if (i > 0) & (di[j] == dp[j]) else np.int32(1)
            dist[j] = t
            ri[j] = t
    # Descending passes take the row index from an array: LLVM cannot then hoist the alias
    # checks of the row slices out of the row loop (hoisted over a descending loop they fail
    # at run time and the scalar loop runs: 2x slower).
    rev = np.empty(n, np.int64)
    for t in range(n):
        rev[t] = n - 1 - t
    # whole run length, carried back from the run's last pixel; reliable: finite and long
    for t in range(n):
        i = rev[t]
        di = d[i, c0:c1]
        dn = d[min(i + 1, n - 1), c0:c1]
        ri = run[i]
        reli = rel[i]
        for j in range(w):
            v = di[j]
            t = dist[j] if (i < n - 1) & (v == dn[j]) else ri[j]
            dist[j] = t
            reli[j] = ((v - v) == 0) & (t >= reliable)
    # nearest reliable value above (and its distance), reset at intensity edges
    for j in range(w):
        cur[j] = nan
        dist[j] = far
    for i in range(n):
        di = d[i, c0:c1]
        reli = rel[i]
        ii = img[i, c0:c1]
        ip = img[max(i - 1, 0), c0:c1]
        vi = vdown[i]
        ddi = ddown[i]
        for j in range(w):
            e = (i > 0) & (abs(np.int32(ii[j]) - np.int32(ip[j])) >= edge)
            r = reli[j]
            c = di[j] if r else (nan if e else cur[j])
            dd = np.int32(0) if r else (far if e else dist[j]) + np.int32(1)
            cur[j] = c
            dist[j] = dd
            vi[j] = c
            ddi[j] = dd
    # nearest below, and the choice
    for j in range(w):
        cur[j] = nan
        dist[j] = far
    for t in range(n):
        i = rev[t]
        di = d[i, c0:c1]
        reli = rel[i]
        ii = img[i, c0:c1]
        inx = img[min(i + 1, n - 1), c0:c1]
        vi = vdown[i]
        ddi = ddown[i]
        oi = out[i, c0:c1]
        for j in range(w):
            e = (i < n - 1) & (abs(np.int32(ii[j]) - np.int32(inx[j])) >= edge)
            r = reli[j]
            b = di[j] if r else (nan if e else cur[j])
            db = np.int32(0) if r else (far if e else dist[j]) + np.int32(1)
            cur[j] = b
            dist[j] = db
            v = di[j]
            a = vi[j]
            da = ddi[j]
            fa = (a - a) == 0
            fb = (b - b) == 0
            both = a if da < db else (b if db < da else min(a, b))
            res = both if (fa & fb) else (a if fa else (b if fb else v))
            keep = r | (only_nan & ((v - v) == 0))
            oi[j] = v if keep else res


@nb.njit(cache=True)
def _transpose(a, out):
    """``out[:] = a.T`` in cache blocks."""
    n, m = a.shape
    for i0 in range(0, n, 32):
        for j0 in range(0, m, 32):
            for i in range(i0, min(i0 + 32, n)):
                for j in range(j0, min(j0 + 32, m)):
                    out[j, i] = a[i, j]


@nb.njit(cache=True, parallel=True)
def _propagate_axis0(d, img, reliable, edge, only_nan, out):
    m = d.shape[1]
    nblk = (m + PROP_BLOCK - 1) // PROP_BLOCK
    for b in nb.prange(nblk):
        c0 = b * PROP_BLOCK
        _propagate_cols(d, img, c0, min(m, c0 + PROP_BLOCK), reliable, edge, only_nan, out)


@nb.njit(cache=True)
def bt_propagate(disp, img, reliable, edge, out):
    """BT postprocessing: along columns (every non-reliable pixel), then along rows (pixels
    still invalid); equal to the one-line-at-a-time reference of the tests, computed with the
    line index innermost (the row pass on transposed copies)."""
    H, W = disp.shape
    tmp = np.empty((H, W), np.float32)
    _propagate_axis0(disp, img, reliable, edge, False, tmp)
    tT = np.empty((W, H), np.float32)
    iT = np.empty((W, H), np.uint8)
    oT = np.empty((W, H), np.float32)
    _transpose(tmp, tT)
    _transpose(img, iT)
    _propagate_axis0(tT, iT, reliable, edge, True, oT)
    _transpose(oT, out)

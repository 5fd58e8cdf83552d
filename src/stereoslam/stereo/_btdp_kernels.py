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
# the per-row semantics of :func:`bt_row` (the rows' DPs are independent; only the
# intensity-variation flags and the costs differ between lanes). The BT cost is computed
# inline (the formula of :func:`bt_cost_row` at ``dmin = 0``; pinned to it by the tests): the left
# pixel's neighbourhood minima / maxima per column and lane, the right pixel's from its
# transposed uint8 row and the two neighbours.
#
# The forward pass keeps values only: ``phi`` of every state, (N, D, nl) int16, and the running
# minima (suffix minima of the previous column, the diagonal prefix minima ``Rm``); no argument
# is carried. The backtrack recovers each visited state's predecessor from the stored ``phi``
# with the tie rule of :func:`bt_row`: with ``b = phi - d_BT + kappa_r`` the winning candidate's
# value, the no-gap match wins if ``phi(x-1, delta) <= start`` and equals ``b``, else the start if
# ``b = start``, else the right-skip gap if allowed and ``kappa_occ + min_{delta' > delta}
# phi(x-1, delta') = b`` (its argument: the smallest such ``delta'``), else the left-skip gap (the
# smallest ``delta' < delta`` on the diagonal with ``kappa_occ + phi = b``). Only gap states (a
# few per row) scan; the rest is O(1) per pixel. This halves the forward pass's memory traffic
# and select work against carrying arguments (Motorcycle, 64 d, one thread: 35 -> 24 ms). The
# backtrack (:func:`_bt_backtrack`) walks one lane at a time and recomputes d_BT from the image
# rows; the BT neighbourhoods are computed per column in SIMD loops over lanes; the suffix minima
# of a column are one call (:func:`_bt_suffix`). Together: 35 -> 17 ms for the DP on AVX2
# (one thread; the same run's SAD 9x9: 18 ms).
#
# At large disparity ranges (the humanoid-robot pipeline's 160) more things count. The
# right-skip test of the backtrack needs no minimum: the candidate is ``>= b`` whenever the gap is
# allowed, so it wins iff some ``phi(x-1, delta') = b - kappa_occ`` (the first such is its
# argument); the forward pass keeps every :data:`SUF_BLOCK`-th suffix minimum of each column
# (``bsuf``, 1/16 of ``phi``), so the search scans to the next block start and goes on only if
# the stored minimum there equals the target (the full scans, ~12 per row of ~130 strided
# loads, were a quarter of the DP at 640 x 480 and 160 disparities). The transition loop
# (:func:`_bt_column`) is bound by what it loads per state, not by its operations: the right
# pixel's BT neighbourhood rebuilt inline from one uint8 array of transposed right rows (instead
# of three int16 neighbourhood arrays), the per-lane values of a column and the right rows at
# the fixed row stride :data:`LANES` (one base register with constant offsets each: with a
# pointer per array LLVM ran out of registers and reloaded them from the stack in the loop),
# and one gap bound instead of two masks. Measured against the previous kernel (one thread, CPU
# time, median of 9 interleaved runs, the pipeline bench's 324 x 248 / 640 x 480 frames, native
# znver3 and haswell code alike): the DP -24 % at 160 disparities, -16 % at 64; with the
# propagation (``bt`` as the pipeline bench calls it) -20 % and -13 %.
#
# All states are int16. Overflow-freedom (kappa_occ, kappa_r >= 0, 0 <= d_BT <= 255): a
# reachable ``phi(x, delta)`` is ``best + d_BT - kappa_r`` with ``best <= start <= kappa_occ``
# (the start is always a candidate), so ``phi <= kappa_occ + 255``; by induction every candidate
# of column x is ``>= -kappa_r * x`` (occlusions cost >= 0), so ``phi >= -kappa_r * N``. Hence
# with ``FAST_INF = 2**14``: finite states lie in ``[-kappa_r N, kappa_occ + 255]``, transition
# candidates and end costs in ``[-kappa_r N, 2 kappa_occ + 255]``, and the largest sum formed,
# ``kappa_occ + FAST_INF``, stays below 2**15 whenever :func:`fast_path_ok` holds
# (``kappa_occ <= 8000`` so ``2 kappa_occ + 255 < FAST_INF``; ``kappa_r N <= 32000``). A gap
# candidate ``v`` enters the minimum as ``max(v, g)``: ``g = -2**15`` where the gap is allowed
# (``v`` itself), ``2**15 - 1`` where it is not (never below ``start``).
# Every int16 result is formed with an explicit cast so LLVM keeps 16-bit vector lanes.
#
# Vectorisation notes (measured with LLVM's remarks and timings, numba 0.68 / LLVM 20): the
# lane count must be a runtime value (a constant trip count makes LLVM fully unroll the lane
# loops or refuse the runtime alias checks, and the code stays scalar). LLVM hoists the alias
# checks of a lane loop out of the enclosing delta loop, comparing the address ranges over
# *all* delta: a loop must therefore never read a row of an array it writes other rows of,
# and the rotating state buffers are separate arrays swapped by reference (slices of one
# array, or a descending delta loop, fail the hoisted check at run time and the scalar
# fallback runs, 5-10x slower). On AVX2 (no masked 16-bit loads) every select of a lane loop
# must be branch-free (``min`` or ``(a & m) | b``) and the transition and end-state loops live
# in functions of their own (:func:`_bt_column`, :func:`_bt_end_step`, :func:`_bt_suffix`),
# else LLVM leaves them scalar there (AVX-512 vectorised them either way). 128 lanes amortise the
# per-delta loop overhead best (32 / 64 / 128 lanes, Motorcycle, forward pass then: 33 / 26 / 24 ms); the
# ``phi`` volume is (N, D, 128) int16 per block (12 MB at 741 x 64).

LANES = 128
FAST_INF = np.int16(1 << 14)
#: an int16 above every candidate: the value of a gap that is not allowed
_NO_GAP = np.int16(0x7FFF)
#: the int16 below every candidate: the gap bound where the gap is allowed
_GAP_OK = np.int16(-0x8000)
#: the backtrack's right-skip search keeps every SUF_BLOCK-th suffix minimum of each column
SUF_BLOCK = 16


BACK_BUDGET = 32 << 20  # bytes of the phi volume per block


def fast_path_ok(N: int, kocc: int, kr: int) -> bool:
    """Whether the int16 lane kernel is exact for width ``N`` and the penalties (see above)."""
    return 0 <= kocc <= 8000 and 0 <= kr and kr * N <= 32000


def lanes_for(N: int, D: int) -> int:
    """Rows per block for width ``N`` and ``D`` disparities: :data:`LANES`, fewer (a multiple
    of 16, at least 16) where a block's int16 ``phi`` volume would exceed :data:`BACK_BUDGET`."""
    per_lane = max(1, N * D * 2)
    return int(max(16, min(LANES, BACK_BUDGET // per_lane // 16 * 16)))


@nb.njit(cache=True, inline="never")
def _bt_suffix(kv, nl, pp, run, suf, rev):
    """The suffix minima ``suf[k] = min_{k' >= k} pp[k']`` of one column for ``k < kv``, every lane
    (``suf[kv]`` holds INF on entry): ``k = rev[t]`` descends (``rev[t] = D - 1 - t``; from an
    index array, so LLVM checks the aliasing per ``k`` instead of once, hoisted and failing, over
    the descending loop), the running minimum in ``run`` (nl,)."""
    D = rev.shape[0]
    for lane in range(nl):
        run[lane] = FAST_INF
    for t in range(D - kv, D):
        k = rev[t]
        pk = pp[k]
        sk = suf[k]
        for lane in range(nl):
            v = min(run[lane], pk[lane])
            run[lane] = v
            sk[lane] = v


@nb.njit(cache=True, inline="never")
def _bt_store_blocks(nl, suf, dst):
    """``dst[j] = suf[j * SUF_BLOCK]`` (``dst`` (ceil(D / SUF_BLOCK), nl)): the suffix minima of a column
    at the block starts, for :func:`_bt_backtrack`."""
    for j in range(dst.shape[0]):
        src = suf[j * SUF_BLOCK]
        d = dst[j]
        for lane in range(nl):
            d[lane] = src[lane]


@nb.njit(cache=True, inline="never")
def _bt_end_step(nl, xm1, endc, m, best_end, bx):
    """The running best end cost of :func:`_bt_block` and its column after column ``xm1``
    (``m``: the column's minimum; the first strictly better column wins)."""
    for lane in range(nl):
        mm = m[lane]
        e = np.int16(mm + endc)
        be = best_end[lane]
        bxo = bx[lane]
        t = (mm < FAST_INF) & (e < be)
        m16 = -np.int16(t)
        m32 = -np.int32(t)
        best_end[lane] = (e & m16) | (be & ~m16)
        bx[lane] = (xm1 & m32) | (bxo & ~m32)


@nb.njit(cache=True, inline="never")
def _bt_column(x, kv, nl, kocc, kr, pp, suf, rm2, rm1, rm0, pc, rt, inv):
    """The values ``phi(x, delta)`` of column ``x`` of :func:`_bt_block` for ``delta < kv``, every
    lane, and the prefix minima ``Rm`` of the column.

    ``rt`` ((N + 2) * LANES,) uint8: the right rows transposed and edge-replicated, column y at
    ``rt[(y + 1) * LANES + lane]``; the right pixel's doubled BT neighbourhood is rebuilt from
    columns y - 1 .. y + 1 (one uint8 stream from L2 instead of three int16 arrays, and one row
    pointer with constant offsets instead of three: 10-14 % of the DP at 160 disparities).

    ``inv`` (5 * LANES,) int16, the per-lane values of the column (:func:`_bt_invariants`): the
    gap bounds ``g1`` / ``g2`` of the right-skip / left-skip gaps (``max(v, g)`` is ``v`` where
    allowed, g = :data:`_GAP_OK`, else :data:`_NO_GAP`: one operation and one load per gap,
    against two of each for ``(v & mask) | no_gap``) and the left pixel's doubled intensity and
    neighbourhood minimum / maximum (:func:`_bt_neighbourhood`). One array at the fixed stride
    :data:`LANES` is one base register with constant offsets: five separate arrays left LLVM
    short of registers, reloading pointers from the stack in the loop (2-3 % of the DP). The guards of
    :func:`bt_row` are implied: best <= start <= kappa_occ < INF, so an INF candidate (v = INF
    or kappa_occ + INF) never wins; at y = 0 (k = x) the no-gap and left-gap candidates read
    never-written (INF) states (pp[x]: delta x of column x - 1; rm2[x]: delta x - 1 of column x
    - 2); rm1[0] is the INF pad, so Rm at k = 0 is phi.

    A function of its own (not inlined), whose lane loop indexes the 2-D states directly: inside
    :func:`_bt_block` LLVM vectorises neither this loop nor the row-view version of it for AVX2.
    """
    i16 = np.int16
    for k in range(kv):
        y = x - k
        start = kocc if y > 0 else i16(0)
        rr = rt[y * LANES:(y + 3) * LANES]  # columns y - 1, y, y + 1 of the right rows
        for lane in range(nl):
            best = min(start, pp[k, lane])
            v = i16(kocc + suf[k + 1, lane])
            best = min(best, max(v, inv[lane]))
            v = i16(kocc + rm2[k, lane])
            best = min(best, max(v, inv[LANES + lane]))
            il = inv[2 * LANES + lane]
            q = i16(rr[LANES + lane])
            ir = i16(q + q)
            u = i16(i16(rr[lane]) + q)
            w = i16(i16(rr[2 * LANES + lane]) + q)
            d1 = max(i16(il - max(ir, max(u, w))), i16(min(ir, min(u, w)) - il))
            d2 = max(i16(ir - inv[4 * LANES + lane]), i16(inv[3 * LANES + lane] - ir))
            c = max(i16(0), min(d1, d2))
            ph = i16(best + i16(i16(c >> 1) - kr))
            pc[k, lane] = ph
            rm0[k + 1, lane] = min(rm1[k, lane], ph)


@nb.njit(cache=True, inline="never")
def _bt_neighbourhood(nl, a, b, c, edge, i2, mn, mx, var):
    """Column ``x`` of :func:`_bt_block` for the left image, every lane: ``a, b, c`` its intensities
    at ``x - 1, x, x + 1`` (edge-replicated); ``i2 = 2 I(x)``, ``mn`` / ``mx`` the minimum / maximum
    of ``2 I(x)`` and ``I(x) + I(x -+ 1)`` (the doubled BT half-pixel interpolants); ``var`` -1
    where ``max - min`` of the three intensities is ``>= edge``, else 0."""
    i16 = np.int16
    e = np.int32(edge)
    for lane in range(nl):
        p = a[lane]
        q = b[lane]
        s = c[lane]
        q2 = i16(q + q)
        u = i16(p + q)
        w = i16(s + q)
        i2[lane] = q2
        mn[lane] = min(q2, min(u, w))
        mx[lane] = max(q2, max(u, w))
        var[lane] = -i16(np.int32(i16(max(p, max(q, s)) - min(p, min(q, s)))) >= e)


@nb.njit(cache=True, inline="never")
def _bt_gap_masks(nl, var, g):
    """``g = _GAP_OK`` where ``var`` is -1, else :data:`_NO_GAP`: the gap bound of :func:`_bt_column`."""
    for lane in range(nl):
        m = var[lane]
        g[lane] = (_GAP_OK & m) | (_NO_GAP & ~m)


@nb.njit(cache=True, inline="never")
def _bt_invariants(nl, g1, g2, cl2, cmn, cmx, inv):
    """The per-lane values of :func:`_bt_column` for one column, packed at stride :data:`LANES`."""
    for lane in range(nl):
        inv[lane] = g1[lane]
        inv[LANES + lane] = g2[lane]
        inv[2 * LANES + lane] = cl2[lane]
        inv[3 * LANES + lane] = cmn[lane]
        inv[4 * LANES + lane] = cmx[lane]


@nb.njit(cache=True, inline="always")
def _bt_cost_at(L, R, row, x, y):
    """The BT dissimilarity of left pixel ``x`` and right pixel ``y`` of row ``row`` of ``L, R`` (uint8),
    as :func:`_bt_column` computes it (from the image rows: the backtrack reads them nearly in
    order, where the lane-major neighbourhood arrays would miss the cache)."""
    i32 = np.int32
    N = L.shape[1]
    lq = i32(L[row, x])
    lp = i32(L[row, max(x - 1, 0)])
    ls = i32(L[row, min(x + 1, N - 1)])
    rq = i32(R[row, y])
    rp = i32(R[row, max(y - 1, 0)])
    rs = i32(R[row, min(y + 1, N - 1)])
    il = lq + lq
    ir = rq + rq
    d1 = max(il - max(ir, max(rp + rq, rs + rq)), min(ir, min(rp + rq, rs + rq)) - il)
    d2 = max(ir - max(il, max(lp + lq, ls + lq)), min(il, min(lp + lq, ls + lq)) - ir)
    return max(0, min(d1, d2)) >> 1


@nb.njit(cache=True)
def _bt_block(L, R, r0, nl, D, kocc_, kr_, edge, disp):
    """Rows ``r0 .. r0 + nl - 1`` of :func:`bt_image_fast` (rows past the image repeat the
    last one; their results are dropped)."""
    H, N = L.shape
    i16 = np.int16
    INF = FAST_INF
    kocc = i16(kocc_)
    kr = i16(kr_)
    nrow = min(nl, H - r0)
    # the block's rows transposed (lane innermost, edge-replicated), then the left image's per-lane
    # BT neighbourhoods of the doubled intensities and the variation masks, one SIMD loop per
    # column (the right image's are rebuilt from ``rt`` in the transition loop)
    lt = np.empty((N + 2, nl), np.int16)
    rt = np.empty((N + 2) * LANES, np.uint8)  # row stride LANES (see _bt_column)
    for lane in range(nl):
        r = r0 + min(lane, nrow - 1)
        for x in range(N):
            lt[x + 1, lane] = L[r, x]
            rt[(x + 1) * LANES + lane] = R[r, x]
        lt[0, lane] = L[r, 0]
        rt[lane] = R[r, 0]
        lt[N + 1, lane] = L[r, N - 1]
        rt[(N + 1) * LANES + lane] = R[r, N - 1]
    il2 = np.empty((N, nl), np.int16)
    lmn = np.empty((N, nl), np.int16)
    lmx = np.empty((N, nl), np.int16)
    var = np.empty((N, nl), np.int16)  # -1 where the left intensity varies at x, else 0
    for x in range(N):
        _bt_neighbourhood(nl, lt[x], lt[x + 1], lt[x + 2], edge, il2[x], lmn[x], lmx[x], var[x])
    phi = np.empty((N, D, nl), np.int16)
    # the impossible matches delta > x keep INF: the forward pass and the backtrack read them
    for x in range(min(N, D)):
        for k in range(x + 1, D):
            for lane in range(nl):
                phi[x, k, lane] = INF
    # suffix minima of every column at the block starts, for the backtrack's right-skip search
    bsuf = np.empty((N, (D + SUF_BLOCK - 1) // SUF_BLOCK, nl), np.int16)
    pinf = np.full((D, nl), INF, np.int16)  # "column -1"
    suf = np.full((D + 1, nl), INF, np.int16)
    run = np.empty(nl, np.int16)
    rev = np.empty(D, np.int64)
    for t in range(D):
        rev[t] = D - 1 - t
    # separate buffers rotated by reference (LLVM's alias checks then see disjoint ranges)
    rm0 = np.full((D + 1, nl), INF, np.int16)  # Rm of column x, x - 1, x - 2
    rm1 = np.full((D + 1, nl), INF, np.int16)
    rm2 = np.full((D + 1, nl), INF, np.int16)
    best_end = np.full(nl, INF, np.int16)
    bx = np.full(nl, -1, np.int32)
    g1 = np.empty(nl, np.int16)
    g2 = np.empty(nl, np.int16)
    inv = np.empty(5 * LANES, np.int16)  # nl <= LANES (lanes_for)
    # States never written keep their initial INF: at column x the matches delta > x are
    # impossible, and every buffer (phi of x - 2, Rm of x - 3, suffix minima of x - 2) was
    # impossible there too.
    for x in range(N + 1):
        if x > 0:
            rm0, rm1, rm2 = rm2, rm0, rm1
            pp = phi[x - 1]
            # suffix minima of column x - 1; suf[0] is then its minimum, the end cost
            _bt_suffix(min(D, x), nl, pp, run, suf, rev)
            _bt_store_blocks(nl, suf, bsuf[x - 1])
            endc = kocc if x < N else i16(0)
            _bt_end_step(nl, np.int32(x - 1), endc, suf[0], best_end, bx)
            if x == N:
                break
            _bt_gap_masks(nl, var[x - 1], g1)
        else:
            pp = pinf
            for lane in range(nl):
                g1[lane] = _NO_GAP
        _bt_gap_masks(nl, var[x], g2)
        kv = min(D, x + 1)  # matches (x, k) with y = x - k >= 0
        _bt_invariants(nl, g1, g2, il2[x], lmn[x], lmx[x], inv)
        _bt_column(x, kv, nl, kocc, kr, pp, suf, rm2, rm1, rm0, phi[x], rt, inv)
    _bt_backtrack(L, R, r0, nrow, D, kocc, kr, phi, bsuf, var, bx, disp)


@nb.njit(cache=True)
def _bt_backtrack(L, R, r0, nrow, D, kocc, kr, phi, bsuf, var, bx, disp):
    """The disparities of rows ``r0 .. r0 + nrow - 1`` from a block's ``phi`` (N, D, nl), its block
    suffix minima ``bsuf`` (N, ceil(D / SUF_BLOCK), nl) (:func:`_bt_store_blocks`), gap masks ``var``
    (N, nl) and best end columns ``bx`` (nl,).

    One lane (row) at a time from its end state (the first minimum over delta of its best end
    column), following the predecessors recovered from ``phi`` (see the notes above): the
    steps of one path form a tight loop whose next state the branch predictor guesses (the
    no-gap match), so the loads of ``phi`` overlap; measured 25-30 % faster than all lanes column
    by column. The BT cost is recomputed from the image rows (:func:`_bt_cost_at`).
    """
    N = phi.shape[0]
    i32 = np.int32
    INF = i32(FAST_INF)
    ko = i32(kocc)
    kri = i32(kr)
    for lane in range(nrow):
        row = r0 + lane
        out = disp[row]
        for x in range(N):
            out[x] = np.nan
        x = bx[lane]
        k = -1
        if x >= 0:
            m = INF
            for kk in range(D):
                v = i32(phi[x, kk, lane])
                if v < m:
                    m = v
                    k = kk
        if k < 0:
            continue
        cur = i32(phi[x, k, lane])
        while True:
            out[x] = k
            y = x - k
            b = cur - _bt_cost_at(L, R, row, x, y) + kri  # the winning candidate
            start = ko if y > 0 else i32(0)
            ng = i32(phi[x - 1, k, lane]) if x > 0 else INF
            p = -1
            if b == min(ng, start):  # no gap (wins ties with the start), or the start
                if ng <= start:
                    p = k
            else:
                if x > 0 and var[x - 1, lane] != 0:  # right pixels skipped: the first minimum beyond k
                    # the candidate is >= b: it wins iff some phi(x - 1, k' > k) = b - kocc, the
                    # first such k' its argument; past the next block start only if the block
                    # suffix minimum there is b - kocc
                    t = b - ko
                    e = min(D, (k + SUF_BLOCK) // SUF_BLOCK * SUF_BLOCK)
                    for kk in range(k + 1, e):
                        if i32(phi[x - 1, kk, lane]) == t:
                            p = kk
                            break
                    if p < 0 and e < D and i32(bsuf[x - 1, e // SUF_BLOCK, lane]) == t:
                        for kk in range(e, D):
                            if i32(phi[x - 1, kk, lane]) == t:
                                p = kk
                                break
                if p < 0:  # left pixels skipped: the first k' < k on the diagonal
                    t = b - ko
                    for kk in range(k):
                        if i32(phi[y - 1 + kk, kk, lane]) == t:
                            p = kk
                            break
            if p < 0:
                break
            if p == k:
                x -= 1
                cur = ng
            else:
                x = x - 1 if p > k else x - k - 1 + p
                k = p
                cur = i32(phi[x, k, lane])


@nb.njit(cache=True, parallel=True)
def bt_image_fast(L, R, D, kocc, kr, edge, nl, disp):
    """:func:`bt_image_ref` computed ``nl`` rows at a time (blocks in parallel; the callers
    pass :func:`lanes_for`; at most :data:`LANES`, the stride of the kernel's per-lane arrays),
    bit-identical to it whenever :func:`fast_path_ok` holds."""
    H, N = L.shape
    if N == 0:
        return
    nl = max(1, min(nl, LANES))
    nblk = (H + nl - 1) // nl
    for b in nb.prange(nblk):
        r0 = b * nl
        # the last block gets only the lanes it needs (a multiple of 16, the SIMD width)
        lanes = min(nl, (H - r0 + 15) // 16 * 16)
        _bt_block(L, R, r0, lanes, D, kocc, kr, edge, disp)


PROP_BLOCK = 64


@nb.njit(cache=True)
def _propagate_cols(d, img, c0, c1, reliable, edge, only_nan, out, f, rel, relb, vb, db, cur, dist, prev):
    """Propagation (see :func:`bt_propagate`) along axis 0 of the columns ``c0 .. c1 - 1`` of ``d`` / ``img``
    (n, m) into ``out``, all columns at once (the column index innermost, so every step is a
    SIMD loop; the same run detection, nearest-run choice, edge stops and tie rule).

    Three passes: (1) down, the length of the run of equal values ending at each pixel; (2) up,
    the whole run's length carried from its last pixel, hence reliability, and the nearest
    reliable value below with its distance; (3) down, the nearest reliable value above and the
    choice. ``f, rel, vb, db`` (n, >= c1 - c0) and ``cur, dist, prev`` (>= c1 - c0,) are scratch;
    ``relb`` is ``rel`` (uint8) viewed as bool: pass 2 stores uint8 and pass 3 loads bool, the
    combination LLVM vectorises on AVX2. A distance is only compared while its value is finite,
    so an intensity edge resets the value alone. (LLVM checks the aliasing of the row slices
    once per column block, over all rows, so a loop never reads a row of an array it writes;
    running values live in the 1-D buffers; every int result is cast to int32, else numba
    widens to int64 and the lanes halve.)
    """
    n = d.shape[0]
    w = c1 - c0
    if n == 0 or w <= 0:
        return
    i32 = np.int32
    nan = np.float32(np.nan)
    rel32 = i32(reliable)
    edge32 = i32(edge)
    # 1. run length ending at each pixel (NaN never equals: runs of 1)
    f0 = f[0]
    for j in range(w):
        f0[j] = 1
        prev[j] = 1
    for i in range(1, n):
        di = d[i, c0:c1]
        dp = d[i - 1, c0:c1]
        fi = f[i]
        for j in range(w):
            m = -i32(di[j] == dp[j])
            v = i32(i32(prev[j] + i32(1)) & m) | (i32(1) & ~m)
            prev[j] = v
            fi[j] = v
    # 2. bottom-up. Descending passes take the row index from an array: LLVM cannot then hoist
    # the alias checks of the row slices out of the row loop (hoisted over a descending loop they
    # fail at run time and the scalar loop runs: 2x slower).
    rev = np.empty(n, np.int64)
    for t in range(n):
        rev[t] = n - 1 - t
    for j in range(w):
        cur[j] = nan
        dist[j] = 0
    for t in range(n):
        i = rev[t]
        inx = min(i + 1, n - 1)
        notlast = i != n - 1
        di = d[i, c0:c1]
        dn = d[inx, c0:c1]
        fi = f[i]
        ii = img[i, c0:c1]
        inn = img[inx, c0:c1]
        reli = rel[i]
        vbi = vb[i]
        dbi = db[i]
        for j in range(w):
            v = di[j]
            ms = -i32((v == dn[j]) & notlast)
            tot = i32((prev[j] & ms) | (fi[j] & ~ms))
            prev[j] = tot
            r = ((v - v) == 0) & (tot >= rel32)
            e = (abs(i32(ii[j]) - i32(inn[j])) >= edge32) & notlast
            cb = cur[j]
            dj = dist[j]
            c = v if r else (nan if e else cb)
            dd = i32(i32(dj + i32(1)) & -i32(not r))
            cur[j] = c
            dist[j] = dd
            reli[j] = np.uint8(r)
            vbi[j] = c
            dbi[j] = dd
    # 3. top-down, and the choice (both sides: the nearer, ties the smaller value)
    for j in range(w):
        cur[j] = nan
        dist[j] = 0
    for i in range(n):
        ip_ = max(i - 1, 0)
        notfirst = i != 0
        di = d[i, c0:c1]
        relbi = relb[i]
        ii = img[i, c0:c1]
        ip = img[ip_, c0:c1]
        vbi = vb[i]
        dbi = db[i]
        oi = out[i, c0:c1]
        for j in range(w):
            v = di[j]
            r = relbi[j]
            e = (abs(i32(ii[j]) - i32(ip[j])) >= edge32) & notfirst
            ca = cur[j]
            dj = dist[j]
            a = v if r else (nan if e else ca)
            da = i32(i32(dj + i32(1)) & -i32(not r))
            cur[j] = a
            dist[j] = da
            b = vbi[j]
            dbv = dbi[j]
            fa = (a - a) == 0
            fb = (b - b) == 0
            both = a if da < dbv else (b if dbv < da else min(a, b))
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
    """:func:`_propagate_cols` over blocks of :data:`PROP_BLOCK` columns (in parallel; a block's
    scratch, about 13 bytes a pixel, stays in L2)."""
    n, m = d.shape
    B = PROP_BLOCK
    nblk = (m + B - 1) // B
    for b in nb.prange(nblk):
        c0 = b * B
        f = np.empty((n, B), np.int32)
        rel = np.empty((n, B), np.uint8)
        vb = np.empty((n, B), np.float32)
        db = np.empty((n, B), np.int32)
        cur = np.empty(B, np.float32)
        dist = np.empty(B, np.int32)
        prev = np.empty(B, np.int32)
        _propagate_cols(d, img, c0, min(m, c0 + B), reliable, edge, only_nan, out, f, rel, rel.view(np.bool_), vb,
                        db, cur, dist, prev)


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

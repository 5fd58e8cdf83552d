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

Two implementations give identical results: the reference row kernel (:func:`mldp_row` /
:func:`mldp_image`, int64 states, one scanline at a time; also the tag RAM of
:func:`mldp_image_tags`) and the lane kernel (:func:`mldp_image_fast`, int32 states, a block of
scanlines per SIMD loop; used whenever :func:`fast_path_ok`).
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


# ---------------------------------------------------------------- lane-parallel fast path
#
# The same DP on a block of ``nl`` scanlines at once, the scanline index innermost: each step of
# the recursion is a SIMD loop over lanes with the per-row semantics and tie rule of
# :func:`mldp_row` (the geometry ``i, d, j`` is the same for every lane; only the intensities
# differ). States are int32: every state with ``j >= 0`` is reachable and at most the cost of
# occluding all ``i + j <= 2 N`` pixels, so finite states stay below ``2 N occ`` and every
# candidate below ``2 N occ + max(lut)``; unreachable states (``j < 0``) hold FAST_INF and a
# candidate built on one (``FAST_INF`` plus one cost) never wins and is never stored.
# :func:`fast_path_ok` checks that all of these fit int32.
#
# The lane loops are small functions called on row views once per state (see
# :func:`_mldp_column`), with branch-free selects, int32 casts on every result, the table
# lookup in a loop of its own, and the ``d + 1`` state of the same column in a one-row buffer
# (``up``) rather than in another row of the array being written: so LLVM vectorises them on
# AVX2 as well as AVX-512 (Motorcycle, 128 disparities, CPU time on an AVX2 EPYC: 68 ms
# against the row kernel's 180 ms; SAD 9x9 31 ms in the same run). 128 lanes (64: 85 ms).

FAST_INF = np.int32(1 << 30)
#: scanlines per block (SIMD lanes of the DP)
MLDP_LANES = 128


def fast_path_ok(N: int, lut, occ: int) -> bool:
    """Whether the int32 lane kernel is exact for scanlines of ``N`` pixels and these costs."""
    top = int(np.max(lut)) if len(lut) else 0
    return int(np.min(lut)) >= 0 and occ >= 0 and 2 * N * occ + top < (1 << 29)


@nb.njit(cache=True, inline="always")
def _select3(match, left, up, occ):
    """The add-compare-select of one ML-DP state: ``(best, tag)`` of the match cost ``match``
    (tag 0), ``left + occ`` (tag 1) and ``up + occ`` (tag -1), the first minimum winning ties.
    int32 throughout and branch-free (numba widens int32 + int32 to int64, halving the SIMD
    lanes; a ternary becomes a branch LLVM may not if-convert), so the lane loops vectorise."""
    i32 = np.int32
    best = match
    v = i32(left + occ)
    m = i32(-i32(v < best))  # 0 or -1
    best = min(best, v)
    tag = i32(m & i32(1))
    v = i32(up + occ)
    m = i32(-i32(v < best))
    best = min(best, v)
    tag = i32(m | (tag & ~m))
    return best, tag


@nb.njit(cache=True, inline="never")
def _mldp_match_step(lcol, rcol, lut, occ, pm, po, up, ci, ti, cst):
    """State ``(i, d)`` with ``j = i - d >= 1`` of every lane: ``pm``/``po`` the lanes' ``C(i - 1,
    d)``/``C(i - 1, d - 1)``, ``up`` their ``C(i, d + 1)`` on entry and ``C(i, d)`` on exit, ``ci``
    and ``ti`` the outputs ``C(i, d)`` and tags; ``cst`` int32 scratch. Ties as in
    :func:`mldp_row` (match, then +1, then -1)."""
    i32 = np.int32
    nl = ci.shape[0]
    # the table lookup (a gather whose bounds LLVM cannot know) in a loop of its own, so that
    # the DP loop below vectorises
    for lane in range(nl):
        cst[lane] = lut[abs(i32(lcol[lane]) - i32(rcol[lane]))]
    for lane in range(nl):  # int32 and branch-free (_select3): the loop vectorises
        best, tag = _select3(i32(pm[lane] + cst[lane]), po[lane], up[lane], occ)
        ci[lane] = best
        ti[lane] = np.int8(tag)
        up[lane] = best


@nb.njit(cache=True, inline="never")
def _mldp_fill_step(po, occ, up, ci, ti, start):
    """State ``(i, d)`` of every lane where ``j = 0`` (``start``: only the left occlusion, tag
    +1, from ``po = C(i - 1, d - 1)``) or ``j < 0`` (unreachable: FAST_INF, tag 0)."""
    i32 = np.int32
    nl = ci.shape[0]
    if start:
        for lane in range(nl):
            best = i32(po[lane] + occ)
            ci[lane] = best
            ti[lane] = 1
            up[lane] = best
    else:
        for lane in range(nl):
            ci[lane] = FAST_INF
            ti[lane] = 0
            up[lane] = FAST_INF


@nb.njit(cache=True)
def _mldp_column(i, D, lcol, Rt, lut, occ, cp, cc, up, cst, tags_i):
    """States ``(i, d)`` of every lane, ``d = D - 1 .. 0``: ``cp``/``cc`` (D + 2, nl) int32 hold
    ``C(i - 1, .)``/``C(i, .)`` at row ``d + 1`` (rows 0 and D + 1 are FAST_INF pads), ``up``
    (nl,) and ``cst`` (nl,) int32 scratch, ``tags_i`` (D, nl) int8 output.

    The lane loops run in small functions on row views, one call per state: a lane loop nested
    in the loop over ``d`` (2-D indexing) runs scalar, about 6x slower (measured on AVX2)."""
    up[:] = FAST_INF  # C(i, D): the pad
    for d in range(D - 1, -1, -1):
        j = i - d
        if j >= 1:
            _mldp_match_step(lcol, Rt[j - 1], lut, occ, cp[d + 1], cp[d], up, cc[d + 1], tags_i[d], cst)
        else:
            _mldp_fill_step(cp[d], occ, up, cc[d + 1], tags_i[d], j == 0)


@nb.njit(cache=True)
def _mldp_backtrack(tags, r0, nrow, disp):
    """Backtrack lanes ``0 .. nrow - 1`` of the tags ``(N, D, nl)`` of a block into rows ``r0 ..`` of
    ``disp``, all lanes together, column by column: every path visits each column once (a 0 or
    +1 tag steps to i - 1, a -1 stays), so the tags are read in memory order."""
    N = tags.shape[0]
    curd = np.zeros(max(nrow, 0), np.int64)
    for i in range(N, 0, -1):
        tg = tags[i - 1]
        for lane in range(nrow):
            d = curd[lane]
            t = tg[d, lane]
            while t == -1:
                d += 1
                t = tg[d, lane]
            if t == 0:
                disp[r0 + lane, i - 1] = d
            else:
                disp[r0 + lane, i - 1] = np.nan
                d -= 1
            curd[lane] = d


@nb.njit(cache=True, inline="always")
def _lane_block_start(L, R, r0, nl, D):
    """The start of a block of ``nl`` rows from ``r0``: ``(rows inside the image, L^T, R^T,
    previous and current cost columns)``. ``L^T``, ``R^T`` are ``(W, nl)`` uint8 with one lane
    per row (rows past the image repeat the last one); the cost columns are ``(D + 2, nl)`` int32,
    the previous one at the DP's start (0 at state 1, ``FAST_INF`` elsewhere)."""
    H, N = L.shape
    nrow = min(nl, H - r0)
    Lt = np.empty((N, nl), np.uint8)
    Rt = np.empty((N, nl), np.uint8)
    for lane in range(nl):
        r = r0 + min(lane, nrow - 1)
        for x in range(N):
            Lt[x, lane] = L[r, x]
            Rt[x, lane] = R[r, x]
    cp = np.full((D + 2, nl), FAST_INF, np.int32)
    cc = np.full((D + 2, nl), FAST_INF, np.int32)
    for lane in range(nl):
        cp[1, lane] = 0
    return nrow, Lt, Rt, cp, cc


@nb.njit(cache=True)
def _mldp_block(L, R, r0, nl, D, lut, occ, disp):
    """Rows ``r0 .. r0 + nl - 1`` of :func:`mldp_image_fast` (rows past the image repeat the
    last one; their results are dropped)."""
    N = L.shape[1]
    nrow, Lt, Rt, cp, cc = _lane_block_start(L, R, r0, nl, D)
    up = np.empty(nl, np.int32)
    cst = np.empty(nl, np.int32)
    tags = np.empty((N, D, nl), np.int8)
    for i in range(1, N + 1):
        _mldp_column(i, D, Lt[i - 1], Rt, lut, occ, cp, cc, up, cst, tags[i - 1])
        cp, cc = cc, cp
    _mldp_backtrack(tags, r0, nrow, disp)


@nb.njit(cache=True, parallel=True)
def mldp_image_fast(L, R, D, lut, occ, nl, disp):
    """:func:`mldp_image` computed ``nl`` rows at a time (blocks in parallel), bit-identical to
    it whenever :func:`fast_path_ok` holds; ``lut`` (256,) int32, ``occ`` int32."""
    H, N = L.shape
    if N == 0:
        return
    nblk = (H + nl - 1) // nl
    for b in nb.prange(nblk):
        r0 = b * nl
        lanes = min(nl, (H - r0 + 15) // 16 * 16)
        _mldp_block(L, R, r0, lanes, D, lut, occ, disp)


# ---------------------------------------------------------------- quadratic-cost lane kernel
#
# The costs of :func:`~stereoslam.stereo.mldp.mldp_costs` are ``min(cap, rint(c a^2))`` of ``a =
# |I_l - I_r|``: where the float32 formula ``min(cap, int(float32(a^2) * c32 + 0.5))`` equals the
# table for all 256 values of ``a`` (:func:`quad_coefficient` checks it; IEEE float32 gives the
# same result in the kernel as in numpy), :func:`mldp_image_quad` computes the cost inline
# instead of looking it up. The lookup (a gather: scalar on AVX2) then leaves the DP loop, which
# runs as one function per column over all ``d`` and lanes (the ``C(i, d + 1)`` dependency in
# the one-row buffer ``up``; the descending ``d`` taken from an index array so that LLVM checks
# the aliasing per state, not hoisted over the whole descending loop). Motorcycle, 64
# disparities, one thread, AVX2 EPYC: 41 -> 19 ms (CPU), on ``NUMBA_CPU_NAME=haswell`` code too.

#: largest ``c32 * 255^2`` for which :func:`mldp_image_quad` is used (float32 integers exact)
QUAD_TOP = float(1 << 24)


def quad_coefficient(lut, cfg_scale: float, cap: int):
    """The float32 ``c32`` with ``min(cap, int(float32(a^2) * c32 + 0.5)) == lut[a]`` for every ``a`` in 0..255
    (``cap`` 0: none), tried at the nearest float32 to ``cfg_scale`` and its neighbours; None if
    none fits (then the table kernel :func:`mldp_image_fast` runs)."""
    lut = np.asarray(lut)
    if lut.shape != (256,) or not np.isfinite(cfg_scale) or cfg_scale < 0 or cfg_scale * 65025.0 >= QUAD_TOP:
        return None
    a2 = (np.arange(256, dtype=np.int64) ** 2).astype(np.float32)
    c = np.float32(cfg_scale)
    capv = np.int64(cap) if cap > 0 else np.int64(1) << 62
    for step in (0, 1, -1, 2, -2, 3, -3):
        c32 = c
        for _ in range(abs(step)):
            c32 = np.nextafter(c32, np.float32(np.inf if step > 0 else -np.inf), dtype=np.float32)
        f = (a2 * c32 + np.float32(0.5)).astype(np.int64)
        if np.array_equal(np.minimum(f, capv), lut):
            return np.float32(c32)
    return None


@nb.njit(cache=True, inline="never")
def _mldp_quad_column(i, dm, lcol, Rt, c32, cap, occ, cp, cc, up, tags_i, rev):
    """States ``(i, d)`` with ``j = i - d >= 1`` (``d = dm .. 0``, descending: ``d = rev[t]`` for ``t
    = D - 1 - dm .. D - 1``) of every lane, the cost computed inline; ``up`` holds ``C(i, dm +
    1)`` on entry. Branch-free selects, int32 casts on every result (see :func:`_mldp_match_step`)."""
    i32 = np.int32
    f32 = np.float32
    nl = up.shape[0]
    D = rev.shape[0]
    half = f32(0.5)
    for t in range(D - 1 - dm, D):
        d = rev[t]
        j = i - d
        for lane in range(nl):
            a = abs(i32(lcol[lane]) - i32(Rt[j - 1, lane]))
            s = min(i32(f32(i32(a * a)) * c32 + half), cap)
            best, tag = _select3(i32(cp[d + 1, lane] + s), cp[d, lane], up[lane], occ)
            cc[d + 1, lane] = best
            tags_i[d, lane] = np.int8(tag)
            up[lane] = best


@nb.njit(cache=True)
def _mldp_quad_block(L, R, r0, nl, D, c32, cap, occ, disp):
    """Rows ``r0 .. r0 + nl - 1`` of :func:`mldp_image_quad` (rows past the image repeat the last
    one; their results are dropped)."""
    N = L.shape[1]
    nrow, Lt, Rt, cp, cc = _lane_block_start(L, R, r0, nl, D)
    up = np.empty(nl, np.int32)
    rev = np.empty(D, np.int64)
    for t in range(D):
        rev[t] = D - 1 - t
    tags = np.empty((N, D, nl), np.int8)
    for i in range(1, N + 1):
        ti = tags[i - 1]
        # d > i (j < 0): unreachable; d = i (j = 0): only the left occlusion; then j >= 1
        for d in range(D - 1, i, -1):
            _mldp_fill_step(cp[d], occ, up, cc[d + 1], ti[d], False)
        if i < D:
            _mldp_fill_step(cp[i], occ, up, cc[i + 1], ti[i], True)
        else:
            for lane in range(nl):
                up[lane] = FAST_INF  # C(i, D): the pad
        _mldp_quad_column(i, min(D - 1, i - 1), Lt[i - 1], Rt, c32, cap, occ, cp, cc, up, ti, rev)
        cp, cc = cc, cp
    _mldp_backtrack(tags, r0, nrow, disp)


@nb.njit(cache=True, parallel=True)
def mldp_image_quad(L, R, D, c32, cap, occ, nl, disp):
    """:func:`mldp_image` with the cost ``min(cap, int(float32(a^2) * c32 + 0.5))`` computed inline,
    ``nl`` rows at a time (blocks in parallel); bit-identical to it for the table of which
    :func:`quad_coefficient` returned ``c32`` (``cap`` int32, 2**30 for none) whenever
    :func:`fast_path_ok` holds."""
    H, N = L.shape
    if N == 0:
        return
    nblk = (H + nl - 1) // nl
    for b in nb.prange(nblk):
        r0 = b * nl
        lanes = min(nl, (H - r0 + 15) // 16 * 16)
        _mldp_quad_block(L, R, r0, lanes, D, c32, cap, occ, disp)

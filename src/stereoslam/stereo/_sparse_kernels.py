"""numba kernels of sparse census stereo ("Stereo Calculation of Significant Points Using a
FPGA"): census on row segments, scanline Hamming search with uniqueness and subpixel, the
left-right check, and matching against the right image's own points.

The kernels search the closed range ``[dmin, d_last]``: ``d_last = max_disparity - 1`` is the
last searched disparity of the public half-open range (see "Disparity ranges" in
:mod:`stereoslam.stereo`); :func:`stereoslam.stereo.sparse.match_sparse` converts.

The census code layout is exactly :func:`stereoslam.features.census.census_transform`'s (row-major
window scan skipping the centre, ``code = (code << 1) | (I(q) < I(p))``, replicate border); the
tests check equality. Computing it only on the row segments a search touches is what makes the
sparse step cheap: the dense transform would cost more than the whole matching."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from stereoslam.features._census_kernels import popcount64

NO_MATCH = -1

# rejection codes stored in ``status``
ACCEPTED = 0
REJ_NO_CANDIDATE = 1
REJ_MAX_COST = 2
REJ_UNIQUENESS = 3
REJ_LR = 4


@njit(cache=True)
def merge_intervals(rows, starts, ends, width):
    """Merge per-row column intervals ``[start, end]`` (clipped to ``[0, width)``) into disjoint
    segments. Inputs need not be sorted. Returns (seg_rows, seg_x0, seg_x1) int64."""
    n = rows.shape[0]
    key = np.empty(n, np.int64)
    for i in range(n):
        key[i] = rows[i] * (width + 1) + max(0, starts[i])
    order = np.argsort(key)
    seg_r = np.empty(n, np.int64)
    seg_a = np.empty(n, np.int64)
    seg_b = np.empty(n, np.int64)
    m = 0
    for t in range(n):
        i = order[t]
        a = max(0, starts[i])
        b = min(width - 1, ends[i])
        if b < a:
            continue
        r = rows[i]
        if m > 0 and seg_r[m - 1] == r and a <= seg_b[m - 1] + 1:
            if b > seg_b[m - 1]:
                seg_b[m - 1] = b
        else:
            seg_r[m] = r
            seg_a[m] = a
            seg_b[m] = b
            m += 1
    return seg_r[:m].copy(), seg_a[:m].copy(), seg_b[:m].copy()


@njit(cache=True, parallel=True)
def census_segments(img, seg_r, seg_a, seg_b, win_w, win_h, out):
    """Census codes of ``img`` on the segments ``out[r, a..b]`` (others left untouched).

    Segments are processed in parallel: long ones (>= 25 px) must not overlap (merge them
    first with :func:`merge_intervals`); short ones may, as each code is written once, whole.

    Row-vectorised: for each window offset the comparison bit is shifted into the whole
    segment at once. The inner loops run over slices indexed from 0 so that LLVM can drop
    numba's negative-index wraparound check and emit SIMD code (5x faster than per-pixel
    loops); columns whose neighbour falls outside the image use the replicated edge pixel."""
    h, w = img.shape
    rx = win_w // 2
    ry = win_h // 2
    one = np.uint64(1)
    for s in prange(seg_r.shape[0]):
        y = seg_r[s]
        a = seg_a[s]
        b = seg_b[s]
        if b - a < 24:
            # short segment: per-pixel codes (slicing costs more than it saves here)
            for x in range(a, b + 1):
                cen = img[y, x]
                code = np.uint64(0)
                if y >= ry and y + ry < h and x >= rx and x + rx < w:
                    for yy in range(y - ry, y + ry + 1):
                        for xx in range(x - rx, x + rx + 1):
                            if yy == y and xx == x:
                                continue
                            code = (code << one) | np.uint64(img[yy, xx] < cen)
                    out[y, x] = code
                    continue
                for dy in range(-ry, ry + 1):
                    yy = min(max(y + dy, 0), h - 1)
                    for dx in range(-rx, rx + 1):
                        if dy == 0 and dx == 0:
                            continue
                        xx = min(max(x + dx, 0), w - 1)
                        code = (code << one) | np.uint64(img[yy, xx] < cen)
                out[y, x] = code
            continue
        o = out[y, a : b + 1]
        c = img[y, a : b + 1]
        o[:] = 0
        for dy in range(-ry, ry + 1):
            nrow = img[min(max(y + dy, 0), h - 1)]
            for dx in range(-rx, rx + 1):
                if dy == 0 and dx == 0:
                    continue
                lo = max(a, -dx)
                hi = min(b, w - 1 - dx)
                for x in range(a, min(lo, b + 1)):
                    o[x - a] = (o[x - a] << one) | np.uint64(nrow[0] < c[x - a])
                if hi >= lo:
                    os_ = o[lo - a : hi - a + 1]
                    cs = c[lo - a : hi - a + 1]
                    ns = nrow[lo + dx : hi + dx + 1]
                    for i in range(hi - lo + 1):
                        os_[i] = (os_[i] << one) | np.uint64(ns[i] < cs[i])
                for x in range(max(hi + 1, a), b + 1):
                    o[x - a] = (o[x - a] << one) | np.uint64(nrow[w - 1] < c[x - a])


@njit(cache=True, inline="always")
def _subpixel(cm, c0, cp, mode):
    """Offset of the cost minimum from three costs: mode 1 parabola, 2 equiangular (V)."""
    if mode == 1:
        den = cm - 2.0 * c0 + cp
    else:
        den = 2.0 * max(cm - c0, cp - c0)
    if den <= 0.0:
        return 0.0
    off = (cm - cp) / (2.0 * den) if mode == 1 else (cm - cp) / den
    return min(0.5, max(-0.5, off))


@njit(cache=True, inline="always")
def _agg_cost(cl, cr, v, ul, ur, agg):
    """Sum of Hamming distances of the census codes over a (2 agg + 1)^2 block centred on
    left ``(ul, v)`` and right ``(ur, v)`` (rows and columns clamped to the image)."""
    h, w = cl.shape
    tot = 0
    for dy in range(-agg, agg + 1):
        yy = min(max(v + dy, 0), h - 1)
        for dx in range(-agg, agg + 1):
            xl = min(max(ul + dx, 0), w - 1)
            xr = min(max(ur + dx, 0), w - 1)
            tot += popcount64(cl[yy, xl] ^ cr[yy, xr])
    return tot


@njit(cache=True, inline="always")
def _accumulate_row(acc, c, crow, start, m, w):
    """``acc[j] += popcount(c ^ crow[clamp(start + j)])`` for ``j < m`` (replicate clamp)."""
    lo = min(m, max(0, -start))
    hi = max(lo, min(m, w - start))
    for j in range(lo):
        acc[j] += popcount64(c ^ crow[0])
    if hi > lo:
        a = acc[lo:hi]
        r = crow[start + lo : start + hi]
        for j in range(hi - lo):
            a[j] += popcount64(c ^ r[j])
    for j in range(hi, m):
        acc[j] += popcount64(c ^ crow[w - 1])


@njit(cache=True, parallel=True)
def scanline_search(cl, cr, us, vs, dmin, d_last, agg, max_cost, ratio, sub_mode, costs):
    """Minimum Hamming distance along the scanline for each left point.

    For point ``i`` at ``(us[i], vs[i])`` the candidates are right pixels ``x = u - d``,
    ``d in [dmin, d_last]``, ``x >= 0``. The cost sums the Hamming distances between the codes of
    the ``(2 agg + 1)^2`` blocks around left ``(u, v)`` and right ``(x, v)`` (block pixels
    clamped to the image; ``agg = 0``: the single codes' distance). ``best`` is the smallest cost
    (ties: the smaller ``d``), ``second`` the smallest cost with ``|d - d_best| >= 2`` (-1 when
    none). A point is rejected when it has no candidate, ``best > max_cost``, or
    ``best > ratio * second``. Subpixel ``sub_mode`` 0 none, 1 parabola, 2 equiangular through
    the costs at ``d_best -+ 1``. ``costs`` is an (N, D) int32 scratch array, indexed by
    ``t = d_last - d`` so that the right pixels of a row are read in ascending order (SIMD).
    Returns (disparity float32, integer disparity int64 (-1 when rejected), best int32,
    second int32, status int8)."""
    n = us.shape[0]
    h, w = cl.shape
    disp = np.full(n, np.nan, np.float32)
    dint = np.full(n, -1, np.int64)
    best_c = np.full(n, -1, np.int32)
    second_c = np.full(n, -1, np.int32)
    status = np.zeros(n, np.int8)
    nd = d_last - dmin + 1
    for i in prange(n):
        u = us[i]
        v = vs[i]
        t0 = max(0, d_last - u)
        if t0 >= nd:
            status[i] = REJ_NO_CANDIDATE
            continue
        m = nd - t0
        acc = costs[i, t0:nd]
        acc[:] = 0
        for dy in range(-agg, agg + 1):
            yy = min(max(v + dy, 0), h - 1)
            lrow = cl[yy]
            rrow = cr[yy]
            for dx in range(-agg, agg + 1):
                c = lrow[min(max(u + dx, 0), w - 1)]
                _accumulate_row(acc, c, rrow, u - d_last + t0 + dx, m, w)
        best = 1 << 30
        bj = -1
        for j in range(m - 1, -1, -1):  # ascending d: ties keep the smaller d
            if acc[j] < best:
                best = acc[j]
                bj = j
        second = -1
        for j in range(m):
            if (j < bj - 1 or j > bj + 1) and (second < 0 or acc[j] < second):
                second = acc[j]
        best_c[i] = best
        second_c[i] = second
        if best > max_cost:
            status[i] = REJ_MAX_COST
            continue
        if second >= 0 and best > ratio * second:
            status[i] = REJ_UNIQUENESS
            continue
        d = np.float64(d_last - (t0 + bj))
        dint[i] = d_last - (t0 + bj)
        if sub_mode != 0 and bj > 0 and bj < m - 1:
            # acc[bj + 1] is d - 1, acc[bj - 1] is d + 1
            d += _subpixel(np.float64(acc[bj + 1]), np.float64(best), np.float64(acc[bj - 1]), sub_mode)
        disp[i] = np.float32(d)
    return disp, dint, best_c, second_c, status


@njit(cache=True, parallel=True)
def lr_check(cl, cr, us, vs, disp_int, dmin, d_last, agg, tol, costs):
    """Right-to-left search from the matched right pixel ``xr = u - d``: the best left pixel
    ``x = xr + dd``, ``dd in [dmin, d_last]``, ``x < W`` (same block cost, ties: smaller ``dd``)
    must lie within ``tol`` of ``u``. ``costs`` is an (N, D) int32 scratch array. Returns a bool
    mask; entries with ``disp_int < 0`` are False."""
    n = us.shape[0]
    h, w = cl.shape
    ok = np.zeros(n, np.bool_)
    nd = d_last - dmin + 1
    for i in prange(n):
        d = disp_int[i]
        if d < 0:
            continue
        u = us[i]
        v = vs[i]
        xr = u - d
        m = min(nd, w - xr - dmin)
        if m <= 0:
            continue
        acc = costs[i, 0:m]
        acc[:] = 0
        for dy in range(-agg, agg + 1):
            yy = min(max(v + dy, 0), h - 1)
            lrow = cl[yy]
            rrow = cr[yy]
            for dx in range(-agg, agg + 1):
                c = rrow[min(max(xr + dx, 0), w - 1)]
                _accumulate_row(acc, c, lrow, xr + dmin + dx, m, w)
        best = 1 << 30
        bj = -1
        for j in range(m):
            if acc[j] < best:
                best = acc[j]
                bj = j
        ok[i] = bj >= 0 and abs(xr + dmin + bj - u) <= tol
    return ok


@njit(cache=True)
def point_search(cq, cc, uq, vq, uc, vc, row_start, row_end, dmin, d_last, sign, row_tol, agg,
                 max_cost, ratio):
    """Match query points against candidate points (significant points found in both images).

    Candidates must be sorted by row with ``row_start[r]:row_end[r]`` their index range on row
    ``r``. The disparity of a pair is ``sign * (uq - uc)`` and must lie in ``[dmin, d_last]``;
    candidates may be ``row_tol`` rows off. The cost aggregates census distances of ``cq``
    around the query and ``cc`` around the candidate (:func:`_agg_cost`). ``second`` is the best
    cost among candidates whose disparity differs from the best by >= 2. Returns (candidate
    index int64, best int32, second int32, status int8)."""
    n = uq.shape[0]
    h = row_start.shape[0]
    idx = np.full(n, NO_MATCH, np.int64)
    best_c = np.full(n, -1, np.int32)
    second_c = np.full(n, -1, np.int32)
    status = np.zeros(n, np.int8)
    for i in range(n):
        best = 1 << 30
        bj = -1
        bdy = 1 << 30
        r0 = max(0, vq[i] - row_tol)
        r1 = min(h - 1, vq[i] + row_tol)
        for r in range(r0, r1 + 1):
            for j in range(row_start[r], row_end[r]):
                d = sign * (uq[i] - uc[j])
                if d < dmin or d > d_last:
                    continue
                cost = _agg_cost2(cq, cc, vq[i], uq[i], vc[j], uc[j], agg)
                dy = abs(vc[j] - vq[i])
                if cost < best or (cost == best and dy < bdy):
                    best = cost
                    bj = j
                    bdy = dy
        if bj < 0:
            status[i] = REJ_NO_CANDIDATE
            continue
        bd = sign * (uq[i] - uc[bj])
        second = -1
        for r in range(r0, r1 + 1):
            for j in range(row_start[r], row_end[r]):
                d = sign * (uq[i] - uc[j])
                if d < dmin or d > d_last or abs(d - bd) < 2:
                    continue
                cost = _agg_cost2(cq, cc, vq[i], uq[i], vc[j], uc[j], agg)
                if second < 0 or cost < second:
                    second = cost
        best_c[i] = best
        second_c[i] = second
        if best > max_cost:
            status[i] = REJ_MAX_COST
        elif second >= 0 and best > ratio * second:
            status[i] = REJ_UNIQUENESS
        else:
            idx[i] = bj
    return idx, best_c, second_c, status


@njit(cache=True, inline="always")
def _agg_cost2(cq, cc, vq, uq, vc, uc, agg):
    """:func:`_agg_cost` between blocks on possibly different rows ``vq`` and ``vc``."""
    h, w = cq.shape
    tot = 0
    for dy in range(-agg, agg + 1):
        yq = min(max(vq + dy, 0), h - 1)
        yc = min(max(vc + dy, 0), h - 1)
        for dx in range(-agg, agg + 1):
            xq = min(max(uq + dx, 0), w - 1)
            xc = min(max(uc + dx, 0), w - 1)
            tot += popcount64(cq[yq, xq] ^ cc[yc, xc])
    return tot


@njit(cache=True, parallel=True)
def refine_local(cl, cr, us, vs, d0, radius, dmin, d_last, agg, sub_mode):
    """Re-search the disparities ``d0[i] - radius .. d0[i] + radius`` (within ``[dmin, d_last]``,
    right pixel ``>= 0``) of matched points with the block cost of :func:`scanline_search`; keep
    the best (ties: closest to ``d0``) and fit the subpixel offset (``sub_mode`` as there).
    Entries with ``d0 < 0`` or without a candidate stay NaN. Returns float32 disparities."""
    n = us.shape[0]
    h, w = cl.shape
    out = np.full(n, np.nan, np.float32)
    for i in prange(n):
        if d0[i] < 0:
            continue
        u = us[i]
        v = vs[i]
        lo = max(dmin, d0[i] - radius)
        hi = min(d_last, d0[i] + radius, u)
        best = 1 << 30
        bd = -1
        for d in range(lo, hi + 1):
            c = 0
            for dy in range(-agg, agg + 1):
                yy = min(max(v + dy, 0), h - 1)
                for dx in range(-agg, agg + 1):
                    xl = min(max(u + dx, 0), w - 1)
                    xr = min(max(u - d + dx, 0), w - 1)
                    c += popcount64(cl[yy, xl] ^ cr[yy, xr])
            if c < best or (c == best and abs(d - d0[i]) < abs(bd - d0[i])):
                best = c
                bd = d
        if bd < 0:
            continue
        res = np.float64(bd)
        if sub_mode != 0 and bd - 1 >= lo and bd + 1 <= hi:
            cm = 0
            cp = 0
            for dy in range(-agg, agg + 1):
                yy = min(max(v + dy, 0), h - 1)
                for dx in range(-agg, agg + 1):
                    xl = min(max(u + dx, 0), w - 1)
                    cm += popcount64(cl[yy, xl] ^ cr[yy, min(max(u - (bd - 1) + dx, 0), w - 1)])
                    cp += popcount64(cl[yy, xl] ^ cr[yy, min(max(u - (bd + 1) + dx, 0), w - 1)])
            res += _subpixel(np.float64(cm), np.float64(best), np.float64(cp), sub_mode)
        out[i] = np.float32(res)
    return out

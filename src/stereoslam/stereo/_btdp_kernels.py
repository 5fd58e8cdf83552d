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
def bt_image(L, R, D, kocc, kr, edge, disp):
    """Birchfield-Tomasi DP of every row (rows in parallel); the BT costs of a row are computed
    on the fly (:func:`bt_cost_row`, impossible disparities 255)."""
    H, N = L.shape
    for y in nb.prange(H):
        back = np.empty((N, D), np.int32)
        cost = np.empty((N, D), np.uint8)
        bt_cost_row(L[y], R[y], 0, D, np.uint8(255), cost)
        bt_row(cost, L[y], D, kocc, kr, edge, back, disp[y])


@nb.njit(cache=True)
def _propagate_line(d, img, reliable, edge, only_nan, out):
    """Propagate reliable runs of ``d`` (1-D) into the other pixels, nearest run first,
    stopping where ``|img[i+1] - img[i]| >= edge``; ties take the smaller disparity."""
    n = d.shape[0]
    rel = np.zeros(n, np.bool_)
    i = 0
    while i < n:
        if not np.isfinite(d[i]):
            i += 1
            continue
        j = i + 1
        while j < n and d[j] == d[i]:
            j += 1
        if j - i >= reliable:
            for t in range(i, j):
                rel[t] = True
        i = j
    vdown = np.full(n, np.nan, np.float32)
    ddown = np.full(n, n + 1, np.int64)
    cur = np.float32(np.nan)
    dist = n + 1
    for i in range(n):
        if rel[i]:
            cur = d[i]
            dist = 0
        else:
            if i > 0 and abs(np.int32(img[i]) - np.int32(img[i - 1])) >= edge:
                cur = np.float32(np.nan)
                dist = n + 1
            dist += 1
        vdown[i] = cur
        ddown[i] = dist
    cur = np.float32(np.nan)
    dist = n + 1
    for i in range(n - 1, -1, -1):
        if rel[i]:
            cur = d[i]
            dist = 0
        else:
            if i < n - 1 and abs(np.int32(img[i]) - np.int32(img[i + 1])) >= edge:
                cur = np.float32(np.nan)
                dist = n + 1
            dist += 1
        out[i] = d[i]
        if rel[i] or (only_nan and np.isfinite(d[i])):
            continue
        a = vdown[i]
        b = cur
        if np.isfinite(a) and np.isfinite(b):
            if ddown[i] < dist:
                out[i] = a
            elif dist < ddown[i]:
                out[i] = b
            else:
                out[i] = min(a, b)
        elif np.isfinite(a):
            out[i] = a
        elif np.isfinite(b):
            out[i] = b


@nb.njit(cache=True, parallel=True)
def bt_propagate(disp, img, reliable, edge, out):
    """BT postprocessing: along columns (every non-reliable pixel), then along rows (pixels
    still invalid)."""
    H, W = disp.shape
    tmp = np.empty((H, W), np.float32)
    for x in nb.prange(W):
        col = np.empty(H, np.float32)
        im = np.empty(H, np.uint8)
        res = np.empty(H, np.float32)
        for y in range(H):
            col[y] = disp[y, x]
            im[y] = img[y, x]
        _propagate_line(col, im, reliable, edge, False, res)
        for y in range(H):
            tmp[y, x] = res[y]
    for y in nb.prange(H):
        _propagate_line(tmp[y], img[y], reliable, edge, True, out[y])

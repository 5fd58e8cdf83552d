"""numba kernels of the self-similar landmark detector (integer scanline test).

``scan_row`` is the per-row state-free function a streaming model can call row by row.
"""

from __future__ import annotations

import numpy as np
from numba import njit

SQRT2_NUM = 181  # sqrt(2) ~ 181 / 128
SQRT2_SHIFT = 7


@njit(cache=True, inline="always")
def side_test(row, c, t, direction, min_contrast):
    """One self-similarity test on one side of centre ``c`` at offset ``t``.

    a = I(c + t), b = I(c + round(sqrt2 t)), e = I(c + 2t) (mirrored for direction = -1):
    pass when |a - b| >= min_contrast and 2 |a - e| < |a - b|.
    """
    s = (SQRT2_NUM * t + (1 << (SQRT2_SHIFT - 1))) >> SQRT2_SHIFT
    a = np.int32(row[c + direction * t])
    b = np.int32(row[c + direction * s])
    e = np.int32(row[c + direction * 2 * t])
    dab = abs(a - b)
    return dab >= min_contrast and 2 * abs(a - e) < dab


@njit(cache=True)
def candidate_score(row, c, t_min, w, k, min_contrast, max_gap):
    """Scanline self-similarity score of centre ``c``: tests at t = t_min, t_min + k, ..., <= w,
    a test passing when both sides pass; returns (passes, t_first, t_last) of the best run of
    passing tests in which at most ``max_gap`` consecutive failures are bridged."""
    n = row.shape[0]
    best = 0
    best_lo = 0
    best_hi = 0
    cur = 0
    cur_lo = 0
    cur_hi = 0
    gap = 0
    t = t_min
    while t <= w:
        if c - 2 * t < 0 or c + 2 * t >= n:
            break
        ok = side_test(row, c, t, 1, min_contrast) and side_test(row, c, t, -1, min_contrast)
        if ok:
            if cur == 0:
                cur_lo = t
            cur += 1
            cur_hi = t
            gap = 0
            if cur > best:
                best = cur
                best_lo = cur_lo
                best_hi = cur_hi
        elif cur > 0:
            gap += 1
            if gap > max_gap:
                cur = 0
                gap = 0
        t += k
    return best, best_lo, best_hi


@njit(cache=True)
def scan_row(row, t_min, w, k, min_contrast, max_gap, min_tests, out_c, out_lo, out_hi, out_score):
    """Test every centre of one row; consecutive accepted centres form a run whose midpoint
    (floor) is reported with the run's best score and the union of its t ranges. Returns the count."""
    n = row.shape[0]
    m = 0
    run_start = -1
    run_best = 0
    run_lo = 0
    run_hi = 0
    for c in range(2 * t_min, n - 2 * t_min):
        sc, lo, hi = candidate_score(row, c, t_min, w, k, min_contrast, max_gap)
        if sc >= min_tests:
            if run_start < 0:
                run_start = c
                run_best = sc
                run_lo = lo
                run_hi = hi
            else:
                run_best = max(run_best, sc)
                run_lo = min(run_lo, lo)
                run_hi = max(run_hi, hi)
        elif run_start >= 0:
            if m < out_c.shape[0]:
                out_c[m] = (run_start + c - 1) // 2
                out_lo[m] = run_lo
                out_hi[m] = run_hi
                out_score[m] = run_best
                m += 1
            run_start = -1
    if run_start >= 0 and m < out_c.shape[0]:
        out_c[m] = (run_start + n - 2 * t_min - 1) // 2
        out_lo[m] = run_lo
        out_hi[m] = run_hi
        out_score[m] = run_best
        m += 1
    return m


@njit(cache=True)
def scan_image(img, row_step, t_min, w, k, min_contrast, max_gap, min_tests, max_per_row):
    """All rows y = 0, row_step, ...: (N, 5) int64 array of
    (y, c, t_lo, t_hi, score), sorted by row then centre."""
    h, wd = img.shape
    rows = (h + row_step - 1) // row_step
    buf = np.zeros((rows, max_per_row, 4), np.int64)
    cnt = np.zeros(rows, np.int64)
    for r in range(rows):
        oc = np.zeros(max_per_row, np.int64)
        olo = np.zeros(max_per_row, np.int64)
        ohi = np.zeros(max_per_row, np.int64)
        osc = np.zeros(max_per_row, np.int64)
        m = scan_row(img[r * row_step], t_min, w, k, min_contrast, max_gap, min_tests, oc, olo, ohi, osc)
        cnt[r] = m
        for i in range(m):
            buf[r, i, 0] = oc[i]
            buf[r, i, 1] = olo[i]
            buf[r, i, 2] = ohi[i]
            buf[r, i, 3] = osc[i]
    out = np.zeros((cnt.sum(), 5), np.int64)
    n = 0
    for r in range(rows):
        for i in range(cnt[r]):
            out[n, 0] = r * row_step
            out[n, 1:] = buf[r, i]
            n += 1
    return out


@njit(cache=True)
def group_rows(cands, reach, centre_tol, max_active):
    """Vertical grouping of row centres ``cands`` (N, 5) sorted by row: a centre joins the active
    group (last row within ``reach`` rows above, last centre within ``centre_tol``) whose last
    centre is nearest, else starts a group. Returns (N,) int64 group labels."""
    n = cands.shape[0]
    labels = np.empty(n, np.int64)
    act_y = np.empty(max_active, np.int64)
    act_c = np.empty(max_active, np.int64)
    act_id = np.empty(max_active, np.int64)
    na = 0
    next_id = 0
    for i in range(n):
        y = cands[i, 0]
        u = cands[i, 1]
        # expire
        k = 0
        for a in range(na):
            if act_y[a] >= y - reach:
                act_y[k] = act_y[a]
                act_c[k] = act_c[a]
                act_id[k] = act_id[a]
                k += 1
        na = k
        best = -1
        bd = centre_tol + 1
        for a in range(na):
            d = abs(act_c[a] - u)
            if act_y[a] < y and d <= centre_tol and d < bd:
                bd = d
                best = a
        if best >= 0:
            labels[i] = act_id[best]
            act_y[best] = y
            act_c[best] = u
        else:
            labels[i] = next_id
            if na < max_active:
                act_y[na] = y
                act_c[na] = u
                act_id[na] = next_id
                na += 1
            next_id += 1
    return labels

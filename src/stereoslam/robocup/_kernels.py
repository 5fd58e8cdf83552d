"""numba kernels of the ChipVision2 colour-vision programs.

Every kernel is integer-exact and written per pixel / per row so that a streaming hardware model
can call the row functions (``ball_row``, ``lines_row``, ``transitions_row``, ``match_row``) one
image row at a time. Plain-Python references live in ``tests/robocup``.

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
"""

from __future__ import annotations

import numpy as np
from numba import njit

HUE_HEXCONE = 0
HUE_KENDER_PAPER = 1
HUE_FULL = 252  # the full hue circle is 0..251

# ----------------------------------------------------------------------------------------------
# hue and intensity


@njit(cache=True, inline="always")
def hue_pixel(r, g, b, variant):
    """Integer hue 0..251 of one pixel (see :mod:`stereoslam.robocup.hsi` for the rules)."""
    mx = max(r, max(g, b))
    mn = min(r, min(g, b))
    mid = r + g + b - mx - mn
    if variant == HUE_HEXCONE:
        c = mx - mn
        if c == 0:
            return 0
        hp = (42 * (mid - mn)) // c
        if r == mx:
            h = hp if g > b else 252 - hp
        elif g == mx:
            h = 84 - hp if r > b else 84 + hp
        else:
            h = 168 + hp if r > g else 168 - hp
    else:
        if mx == 0:
            return 0
        hp = (42 * (mid - mn)) // mx
        if r == mx:
            h = hp if g > b else 252 - hp
        elif g == mx:
            h = 84 + hp if r > b else 84 - hp
        else:
            h = 168 + hp if r > g else 168 - hp
    if h >= 252:
        h -= 252
    return h


@njit(cache=True)
def hue_intensity(rgb, variant):
    """(H, W, 3) uint8 -> hue (H, W) uint8 in 0..251 and intensity (R+G+B)//3 (H, W) uint8."""
    h, w = rgb.shape[0], rgb.shape[1]
    hue = np.empty((h, w), np.uint8)
    inten = np.empty((h, w), np.uint8)
    for y in range(h):
        for x in range(w):
            r = np.int32(rgb[y, x, 0])
            g = np.int32(rgb[y, x, 1])
            b = np.int32(rgb[y, x, 2])
            hue[y, x] = hue_pixel(r, g, b, variant)
            inten[y, x] = (r + g + b) // 3
    return hue, inten


@njit(cache=True)
def segment(rgb, variant, th_white, th_black, min_chroma, white_id, black_id, lut):
    """Class ID per pixel: white if I > th_white, black if I < th_black, background (0) if
    max - min < min_chroma, else ``lut[hue]``."""
    h, w = rgb.shape[0], rgb.shape[1]
    out = np.empty((h, w), np.uint8)
    for y in range(h):
        for x in range(w):
            r = np.int32(rgb[y, x, 0])
            g = np.int32(rgb[y, x, 1])
            b = np.int32(rgb[y, x, 2])
            i = (r + g + b) // 3
            if i > th_white:
                out[y, x] = white_id
            elif i < th_black:
                out[y, x] = black_id
            elif max(r, max(g, b)) - min(r, min(g, b)) < min_chroma:
                out[y, x] = 0
            else:
                out[y, x] = lut[hue_pixel(r, g, b, variant)]
    return out


# ----------------------------------------------------------------------------------------------
# majority filter


@njit(cache=True)
def majority(cls, n):
    """n x n majority filter of a class image (values < 16); window clipped at the borders.

    Ties: the centre pixel's class if it is among the most frequent, else the smallest class ID.
    """
    h, w = cls.shape
    r = n // 2
    out = np.empty((h, w), np.uint8)
    counts = np.zeros(16, np.int32)
    for y in range(h):
        y0 = max(0, y - r)
        y1 = min(h, y + r + 1)
        for x in range(w):
            x0 = max(0, x - r)
            x1 = min(w, x + r + 1)
            c0 = cls[y, x]
            if n == 3 and 0 < y < h - 1 and 0 < x < w - 1:
                # fast path: c0 in >= 5 of the 9 pixels is a strict majority
                same = ((cls[y - 1, x - 1] == c0) + (cls[y - 1, x] == c0) + (cls[y - 1, x + 1] == c0)
                        + (cls[y, x - 1] == c0) + (cls[y, x + 1] == c0) + (cls[y + 1, x - 1] == c0)
                        + (cls[y + 1, x] == c0) + (cls[y + 1, x + 1] == c0))
                if same >= 4:
                    out[y, x] = c0
                    continue
            for yy in range(y0, y1):
                for xx in range(x0, x1):
                    counts[cls[yy, xx]] += 1
            best = c0
            bestn = counts[c0]
            for k in range(16):
                if counts[k] > bestn:
                    bestn = counts[k]
                    best = k
            out[y, x] = best
            for yy in range(y0, y1):
                for xx in range(x0, x1):
                    counts[cls[yy, xx]] = 0
    return out


# ----------------------------------------------------------------------------------------------
# ball finder (section 3.5); state vector layout

B_MINX, B_MAXX, B_MINY, B_MAXY, B_PREV, B_FMINX, B_FMAXX, B_FMINY, B_FMAXY, B_FAREA = range(10)
BALL_STATE_SIZE = 10
EMPTY_MIN = 1 << 30


@njit(cache=True)
def ball_reset(st):
    st[B_MINX] = EMPTY_MIN
    st[B_MAXX] = -1
    st[B_MINY] = EMPTY_MIN
    st[B_MAXY] = -1
    st[B_PREV] = 0
    st[B_FMINX] = EMPTY_MIN
    st[B_FMAXX] = -1
    st[B_FMINY] = EMPTY_MIN
    st[B_FMAXY] = -1
    st[B_FAREA] = 0


@njit(cache=True)
def ball_row(row, y, ball_id, noise_px, min_w, min_h, st):
    """Feed one row of class IDs to the ball finder state ``st`` (int64, BALL_STATE_SIZE)."""
    w = row.shape[0]
    red = False
    for x in range(1, w):
        if row[x] == ball_id and row[x - 1] == ball_id:
            if st[B_MINX] > st[B_MAXX]:
                st[B_MINX] = x - 1
                st[B_MAXX] = x
                red = True
            elif x - 1 < st[B_MINX] - noise_px or x > st[B_MAXX] + noise_px:
                continue  # more than noise_px away from the running extent: noise
            else:
                if x - 1 < st[B_MINX]:
                    st[B_MINX] = x - 1
                if x > st[B_MAXX]:
                    st[B_MAXX] = x
                red = True
    if red:
        st[B_MAXY] = y
        if st[B_PREV] == 0:
            st[B_MINY] = y
        bw = st[B_MAXX] - st[B_MINX] + 1
        bh = st[B_MAXY] - st[B_MINY] + 1
        if bw >= min_w and bh >= min_h and bw * bh > st[B_FAREA]:
            st[B_FAREA] = bw * bh
            st[B_FMINX] = st[B_MINX]
            st[B_FMAXX] = st[B_MAXX]
            st[B_FMINY] = st[B_MINY]
            st[B_FMAXY] = st[B_MAXY]
    elif st[B_PREV] != 0:
        st[B_MINX] = EMPTY_MIN
        st[B_MAXX] = -1
        st[B_MINY] = EMPTY_MIN
        st[B_MAXY] = -1
    st[B_PREV] = 1 if red else 0


@njit(cache=True)
def ball_frame(cls, ball_id, noise_px, min_w, min_h):
    st = np.zeros(BALL_STATE_SIZE, np.int64)
    ball_reset(st)
    for y in range(cls.shape[0]):
        ball_row(cls[y], y, ball_id, noise_px, min_w, min_h, st)
    return st


# ----------------------------------------------------------------------------------------------
# Linealyzer (section 3.6); line memory layout (int64 rows)

(L_USED, L_ROW0, L_X0, L_W0, L_NROWS, L_LASTC, L_LASTROW, L_BSTART, L_S1, L_VALID, L_FROZEN,
 L_ENDX, L_ENDY, L_TAIL) = range(14)
LINE_FIELDS = 14


@njit(cache=True)
def line_segments(row, white_id, green_id, min_w, max_w, seg_c, seg_w):
    """Green-white-green segments of one row -> count; centres (floor of the run's midpoint)
    and widths written into ``seg_c``/``seg_w`` (the FIFO, in scan order)."""
    w = row.shape[0]
    n = 0
    x = 1
    while x < w:
        if row[x] == white_id and row[x - 1] == green_id:
            s = x
            while x < w and row[x] == white_id:
                x += 1
            if x < w and row[x] == green_id:
                width = x - s
                if min_w <= width <= max_w and n < seg_c.shape[0]:
                    seg_c[n] = (s + x - 1) // 2
                    seg_w[n] = width
                    n += 1
        else:
            x += 1
    return n


@njit(cache=True)
def _tail_update(mem, i, block, margin):
    m = mem[i, L_NROWS] % block
    if mem[i, L_VALID] == 1 and mem[i, L_FROZEN] == 0 and mem[i, L_TAIL] == 0 and m > 1:
        ds = (mem[i, L_LASTC] - mem[i, L_BSTART]) * (block - 1) - mem[i, L_S1] * (m - 1)
        if abs(ds) <= margin * (block - 1):
            mem[i, L_ENDX] = mem[i, L_LASTC]
            mem[i, L_ENDY] = mem[i, L_LASTROW]
    mem[i, L_TAIL] = 1


@njit(cache=True)
def lines_row(row, y, white_id, green_id, min_w, max_w, centre_tol, block, valid_rows, margin,
              tail_update, mem, seg_c, seg_w):
    """Feed one row of class IDs to the Linealyzer memory ``mem`` (int64, (max_lines, 14))."""
    nseg = line_segments(row, white_id, green_id, min_w, max_w, seg_c, seg_w)
    nl = mem.shape[0]
    for k in range(nseg):  # read the FIFO
        c = seg_c[k]
        found = -1
        for i in range(nl):
            if (mem[i, L_USED] == 1 and mem[i, L_LASTROW] == y - 1
                    and abs(c - mem[i, L_LASTC]) <= centre_tol):
                found = i
                break
        if found < 0:
            for i in range(nl):
                if mem[i, L_USED] == 0:
                    mem[i, :] = 0
                    mem[i, L_USED] = 1
                    mem[i, L_ROW0] = y
                    mem[i, L_X0] = c
                    mem[i, L_W0] = seg_w[k]
                    mem[i, L_NROWS] = 1
                    mem[i, L_LASTC] = c
                    mem[i, L_LASTROW] = y
                    mem[i, L_BSTART] = c
                    mem[i, L_ENDX] = c
                    mem[i, L_ENDY] = y
                    break
            continue
        i = found
        mem[i, L_LASTC] = c
        mem[i, L_LASTROW] = y
        mem[i, L_NROWS] += 1
        nr = mem[i, L_NROWS]
        if (nr - 1) % block == 0:
            mem[i, L_BSTART] = c
        if nr % block == 0:
            s = c - mem[i, L_BSTART]
            b = nr // block
            if b == 1:
                mem[i, L_S1] = s
            elif mem[i, L_FROZEN] == 0:
                if abs(s - mem[i, L_S1]) <= margin:
                    if nr >= valid_rows:
                        mem[i, L_VALID] = 1
                    if mem[i, L_VALID] == 1:
                        mem[i, L_ENDX] = c
                        mem[i, L_ENDY] = y
                else:
                    mem[i, L_FROZEN] = 1
    # FIFO empty: tail updates of lines that ended, then purge bad lines
    for i in range(nl):
        if mem[i, L_USED] == 1:
            if tail_update and mem[i, L_LASTROW] == y - 1:
                _tail_update(mem, i, block, margin)
            if mem[i, L_VALID] == 0 and mem[i, L_ROW0] + mem[i, L_NROWS] < y:
                mem[i, L_USED] = 0


@njit(cache=True)
def lines_end(mem, block, margin, tail_update):
    """End of frame: tail updates of lines still running at the last row."""
    for i in range(mem.shape[0]):
        if mem[i, L_USED] == 1 and tail_update and mem[i, L_TAIL] == 0:
            _tail_update(mem, i, block, margin)


@njit(cache=True)
def lines_frame(cls, white_id, green_id, min_w, max_w, centre_tol, block, valid_rows, margin,
                tail_update, max_lines):
    mem = np.zeros((max_lines, LINE_FIELDS), np.int64)
    w = cls.shape[1]
    seg_c = np.zeros(w // 2 + 1, np.int64)
    seg_w = np.zeros(w // 2 + 1, np.int64)
    for y in range(cls.shape[0]):
        lines_row(cls[y], y, white_id, green_id, min_w, max_w, centre_tol, block, valid_rows,
                  margin, tail_update, mem, seg_c, seg_w)
    lines_end(mem, block, margin, tail_update)
    return mem


# ----------------------------------------------------------------------------------------------
# colour-transition stereo (section 3.7)

R_ROW, R_XL, R_XR, R_D, R_FROM, R_TO, R_KIND = range(7)
RESULT_FIELDS = 7
KIND_FULL, KIND_PARTIAL_FROM, KIND_PARTIAL_TO = 0, 1, 2


@njit(cache=True)
def transitions_row(row, tx, tfrom, tto):
    """Colour transitions of one row (FIFO): x of the first pixel of the new class, from, to."""
    n = 0
    for x in range(1, row.shape[0]):
        if row[x] != row[x - 1]:
            tx[n] = x
            tfrom[n] = row[x - 1]
            tto[n] = row[x]
            n += 1
    return n


@njit(cache=True)
def _emit(out, nout, y, xl, xr, cfrom, cto, kind):
    if nout < out.shape[0]:
        out[nout, R_ROW] = y
        out[nout, R_XL] = xl
        out[nout, R_XR] = xr
        out[nout, R_D] = xl - xr
        out[nout, R_FROM] = cfrom
        out[nout, R_TO] = cto
        out[nout, R_KIND] = kind
        nout += 1
    return nout


@njit(cache=True)
def match_row(y, lx, lf, lt, nl, rx, rf, rt, nr, cam_size, min_disp, max_disp, partial, out, nout):
    """Match one row's right transitions against a CAM of up to ``cam_size`` left transitions;
    an entry is in range when ``min_disp <= x_l - x_r < max_disp``.

    ``out`` is the FIFO_res (int64, (N, RESULT_FIELDS)); returns the new ``nout``.
    """
    head = 0  # CAM = left transitions [head, head + cam_size)
    for j in range(nr):
        if head >= nl:
            break
        end = min(nl, head + cam_size)
        good = -1
        for a in range(head, end):
            if lf[a] == rf[j] and lt[a] == rt[j]:
                d = lx[a] - rx[j]
                if min_disp <= d < max_disp:
                    good = a
                    break
        if good >= 0:
            nout = _emit(out, nout, y, lx[good], rx[j], rf[j], rt[j], KIND_FULL)
            head = good + 1
            continue
        if not partial:
            continue
        fa = -1
        for a in range(head, end):
            d = lx[a] - rx[j]
            if lf[a] == rf[j] and min_disp <= d < max_disp:
                fa = a
                break
        if fa < 0:
            continue
        ta = -1
        for a in range(fa + 1, end):
            d = lx[a] - rx[j]
            if lt[a] == rt[j] and min_disp <= d < max_disp:
                ta = a
                break
        if ta < 0:
            continue
        nout = _emit(out, nout, y, lx[fa], rx[j], lf[fa], lt[fa], KIND_PARTIAL_FROM)
        nout = _emit(out, nout, y, lx[ta], rx[j], lf[ta], lt[ta], KIND_PARTIAL_TO)
        head = ta + 1
    return nout


@njit(cache=True)
def transition_stereo(cls_l, cls_r, cam_size, min_disp, max_disp, partial, cap):
    h, w = cls_l.shape
    lx = np.empty(w, np.int64)
    lf = np.empty(w, np.int64)
    lt = np.empty(w, np.int64)
    rx = np.empty(w, np.int64)
    rf = np.empty(w, np.int64)
    rt = np.empty(w, np.int64)
    out = np.zeros((cap, RESULT_FIELDS), np.int64)
    nout = 0
    for y in range(h):
        nl = transitions_row(cls_l[y], lx, lf, lt)
        nr = transitions_row(cls_r[y], rx, rf, rt)
        nout = match_row(y, lx, lf, lt, nl, rx, rf, rt, nr, cam_size, min_disp, max_disp, partial, out, nout)
    return out[:nout].copy()

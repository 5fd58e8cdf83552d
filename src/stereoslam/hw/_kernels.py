"""numba kernels of the streaming blocks; each works on the padded window rows of one output
row segment ``x0..x1-1`` (image column ``x`` is padded column ``x + rx``)."""

from __future__ import annotations

import numpy as np
from numba import njit

from stereoslam.features._census_kernels import popcount64 as _popcount64
from stereoslam.robocup._kernels import hue_pixel as _hue_pixel

_BIG = np.int64(1) << np.int64(62)


@njit(cache=True)
def _store(s, max_acc, wrap):
    """Quantize a non-negative sum into an unsigned register of max value ``max_acc``."""
    if s <= max_acc:
        return s, 0
    if wrap:
        return s & max_acc, 1
    return max_acc, 1


@njit(cache=True)
def _right_col(cmap, p, d, rx, width, cost_domain):
    """Padded column of the right pixel paired with padded left column ``p`` at disparity d.

    Pixel domain: the right window is the left window shifted by ``d`` (border logic applied
    to the right stream). Cost domain: the pair is (L[u], R[clamp(u - d)]) with ``u`` the image
    column the border logic gives for ``p``, i.e. the border repeats absolute-difference
    columns rather than pixels.
    """
    if cost_domain:
        u = cmap[p]
        rc = u - d
        if rc < 0:
            rc = 0
        elif rc > width - 1:
            rc = width - 1
        return rc + rx
    return p - d


@njit(cache=True)
def _window_compare(col, d, x0, x1, kw, max_acc, wrap, best, bd):
    """One disparity's PEs: sum ``kw`` column costs per pixel, quantize into the accumulator,
    and let the comparator keep it when strictly smaller (ties to the smaller ``d``).
    Returns the overflows of this disparity."""
    n_over = 0
    for x in range(max(x0, d), x1):
        s = 0
        for dx in range(kw):
            s += col[x - x0 + dx]
        q, o = _store(s, max_acc, wrap)
        n_over += o
        if q < best[x - x0]:
            best[x - x0] = q
            bd[x - x0] = d
    return n_over


@njit(cache=True)
def _emit_winners(x0, x1, min_d, n_d, edge_mode, best, bd, out_d, out_c):
    """Write the winner-take-all outputs (``edge_mode`` 1: invalid where a candidate was missing)."""
    for x in range(x0, x1):
        i = x - x0
        if edge_mode == 1 and x - (min_d + n_d - 1) < 0:
            out_d[i] = -1
            out_c[i] = -1
        else:
            out_d[i] = bd[i]
            out_c[i] = best[i] if bd[i] >= 0 else -1


@njit(cache=True)
def sad_wta_row(L, R, rx, min_d, n_d, x0, x1, max_acc, wrap, edge_mode, cmap, cost_domain, out_d, out_c):
    """D parallel SAD PEs and the winner-take-all comparator for one output row segment.

    ``L``, ``R``: (kh, W + 2rx) uint8 window rows. Candidate ``d`` compares left column ``x``
    with right column ``x - d``. ``edge_mode`` 0: a candidate with ``x - d < 0`` is not
    compared (the comparator sees no valid input); 1: the pixel is invalid unless every
    candidate has ``x - d >= 0``. Ties go to the smaller ``d`` (strict ``<``). Writes the
    disparity (or -1) and the winning quantized cost; returns the number of PE overflows.

    Each PE's window sum is formed as the sum of ``kw`` column sums of ``kh`` absolute
    differences (the same integer, computed once per column and disparity).
    """
    return _pe_wta_row(L, R, False, rx, min_d, n_d, x0, x1, max_acc, wrap, edge_mode, cmap, cost_domain,
                       out_d, out_c)


@njit(cache=True)
def census_row(P, rx, ry, x0, x1, offsets_y, offsets_x, greater, out):
    """Census codes of one row segment: bit ``k`` (MSB first in ``offsets`` order) is 1 when the
    neighbour at ``offsets[k]`` is greater (``greater``) / less (not ``greater``) than the centre."""
    nb = offsets_y.shape[0]
    for x in range(x0, x1):
        c = P[ry, x + rx]
        code = np.uint64(0)
        for k in range(nb):
            v = P[ry + offsets_y[k], x + rx + offsets_x[k]]
            bit = (v > c) if greater else (v < c)
            code = (code << np.uint64(1)) | np.uint64(1 if bit else 0)
        out[x - x0] = code
    return 0


@njit(cache=True)
def hamming_wta_row(CL, CR, rx, min_d, n_d, x0, x1, max_acc, wrap, edge_mode, cmap, cost_domain, out_d, out_c):
    """D parallel Hamming PEs summed over the aggregation window, then winner-take-all; same
    conventions (and column-sum formation) as :func:`sad_wta_row`, with uint64 census codes
    and ``popcount(left XOR right)`` (one POPCNT instruction) in place of absolute differences."""
    return _pe_wta_row(CL, CR, True, rx, min_d, n_d, x0, x1, max_acc, wrap, edge_mode, cmap, cost_domain,
                       out_d, out_c)


@njit(cache=True)
def _pe_wta_row(L, R, hamming, rx, min_d, n_d, x0, x1, max_acc, wrap, edge_mode, cmap, cost_domain, out_d,
                out_c):
    """The PEs and comparator of :func:`sad_wta_row` (``hamming`` False: absolute differences of
    uint8 pixels) and :func:`hamming_wta_row` (True: popcounts of XORed census codes)."""
    kh = L.shape[0]
    kw = 2 * rx + 1
    width = L.shape[1] - 2 * rx
    n = x1 - x0
    n_over = 0
    best = np.full(n, _BIG, np.int64)
    bd = np.full(n, -1, np.int64)
    col = np.zeros(n + 2 * rx, np.int64)
    for k in range(n_d):
        d = min_d + k
        if x1 - 1 - d < 0:
            break  # no pixel of the segment has this candidate (nor any larger one)
        for p in range(x0, x1 + 2 * rx):
            pr = _right_col(cmap, p, d, rx, width, cost_domain)
            s = 0
            if pr >= 0:
                for dy in range(kh):
                    if hamming:
                        s += _popcount64(L[dy, p] ^ R[dy, pr])
                    else:
                        a = np.int64(L[dy, p]) - np.int64(R[dy, pr])
                        s += a if a >= 0 else -a
            col[p - x0] = s
        n_over += _window_compare(col, d, x0, x1, kw, max_acc, wrap, best, bd)
    _emit_winners(x0, x1, min_d, n_d, edge_mode, best, bd, out_d, out_c)
    return n_over


@njit(cache=True)
def prewitt_and_row(P, x0, x1, yo, height, threshold, zero_frame, out_and, out_gx, out_gy):
    """Prewitt gradients, edge thresholds and their AND for one row segment.

    ``P`` is (3, W + 2) uint8. ``gx`` = right minus left column, ``gy`` = bottom minus top row
    (weights 1, 1, 1). With ``zero_frame`` the outermost image rows/columns output 0 (the
    window is not complete there). ``and = (|gx| > T) & (|gy| > T)``.
    """
    width = P.shape[1] - 2
    for x in range(x0, x1):
        i = x - x0
        if zero_frame and (yo == 0 or yo == height - 1 or x == 0 or x == width - 1):
            out_gx[i] = 0
            out_gy[i] = 0
            out_and[i] = 0
            continue
        gx = 0
        gy = 0
        for k in range(3):
            gx += np.int64(P[k, x + 2]) - np.int64(P[k, x])
            gy += np.int64(P[2, x + k]) - np.int64(P[0, x + k])
        out_gx[i] = gx
        out_gy[i] = gy
        ax = gx if gx >= 0 else -gx
        ay = gy if gy >= 0 else -gy
        out_and[i] = 1 if (ax > threshold and ay > threshold) else 0
    return 0


@njit(cache=True)
def thin_row(B, x0, x1, absolute, out):
    """One thinning pass of Kalomiros and Lygouras's rule on a row segment of the binary map ``B`` (3, W + 2),
    zero outside the image: correlate with the Prewitt x and y masks; the centre stays 1 only
    if it is 1 and neither result is > 1 (``absolute``: ``|result| > 1``)."""
    for x in range(x0, x1):
        i = x - x0
        if B[1, x + 1] == 0:
            out[i] = 0
            continue
        cx = 0
        cy = 0
        for r in range(3):
            for c in range(3):
                if B[r, x + c] != 0:
                    cx += c - 1
                    cy += r - 1
        if absolute:
            remove = cx > 1 or cx < -1 or cy > 1 or cy < -1
        else:
            remove = cx > 1 or cy > 1
        out[i] = 0 if remove else 1
    return 0


@njit(cache=True)
def harris_deriv_row(P, x0, x1, cw, scale, fixed, out_xx, out_xy, out_yy):
    """Stage 1 of Harris: 3x3 derivative masks (side weights 1, ``cw``, 1) on (3, W + 2)
    uint8 rows, then the products X², XY, Y². Float mode: float32 gradients times ``scale``
    and float32 products (written into float64 outputs exactly); fixed mode: exact integers."""
    for x in range(x0, x1):
        i = x - x0
        a = np.int32(P[0, x])
        b = np.int32(P[0, x + 1])
        c = np.int32(P[0, x + 2])
        d = np.int32(P[1, x])
        f = np.int32(P[1, x + 2])
        g = np.int32(P[2, x])
        hh = np.int32(P[2, x + 1])
        ii = np.int32(P[2, x + 2])
        gx = (c - a) + cw * (f - d) + (ii - g)
        gy = (g - a) + cw * (hh - b) + (ii - c)
        if fixed:
            out_xx[i] = np.float64(np.int64(gx) * np.int64(gx))
            out_xy[i] = np.float64(np.int64(gx) * np.int64(gy))
            out_yy[i] = np.float64(np.int64(gy) * np.int64(gy))
        else:
            fx = np.float32(gx) * scale
            fy = np.float32(gy) * scale
            out_xx[i] = fx * fx
            out_xy[i] = fx * fy
            out_yy[i] = fy * fy
    return 0


@njit(cache=True)
def harris_window_row_float(PXX, PXY, PYY, win, x0, x1, k, out):
    """Stage 2 of Harris in float32: the separable window over the (n, W + 2r) product rows —
    float32 sums along each window row (weights in order), then down the column — and
    ``R = A B - C² - k (A + B)²`` in float32 (the frame API's operation order)."""
    nw = win.shape[0]
    kk = np.float32(k)
    for x in range(x0, x1):
        sa = np.float32(0.0)
        sb = np.float32(0.0)
        sc = np.float32(0.0)
        for i in range(nw):
            s0 = np.float32(0.0)
            s1 = np.float32(0.0)
            s2 = np.float32(0.0)
            for j in range(nw):
                wj = win[j]
                s0 += wj * np.float32(PXX[i, x + j])
                s1 += wj * np.float32(PXY[i, x + j])
                s2 += wj * np.float32(PYY[i, x + j])
            wi = win[i]
            sa += wi * s0
            sc += wi * s1
            sb += wi * s2
        t = sa + sb
        out[x - x0] = sa * sb - sc * sc - kk * t * t
    return 0


@njit(cache=True)
def _round_shift(v, s):
    """``round(v / 2**s)`` with ties away from zero, for int64 ``v``."""
    if s <= 0:
        return v << (-s)
    half = np.int64(1) << (s - 1)
    if v >= 0:
        return (v + half) >> s
    return -((-v + half) >> s)


@njit(cache=True)
def _reg(v, lo, hi, wrap, bits):
    """Store ``v`` in a register ``[lo, hi]`` of ``bits`` bits; returns (value, overflowed)."""
    if lo <= v <= hi:
        return v, 0
    if not wrap:
        return (lo if v < lo else hi), 1
    m = (np.int64(1) << bits) - 1
    w = v & m
    if lo < 0 and w > hi:
        w -= np.int64(1) << bits
    return w, 1


@njit(cache=True)
def harris_window_row_fixed(PXX, PXY, PYY, wq, wbits, frac, kq, kbits, x0, x1,
                            acc_lo, acc_hi, acc_bits, r_lo, r_hi, r_bits, wrap, out, nover):
    """Stage 2 of Harris in fixed point.

    Integer products ``p`` (exact), integer weights ``wq`` (``2^wbits`` = 1); window-row sums
    ``h = sum_j wq_j p_j`` (exact), column sums ``S = sum_i wq_i h_i`` (scale ``2^(2 wbits)``),
    registers ``A, B, C = round(S / 2^(2 wbits - frac))`` (scale ``2^frac``, width
    ``acc_bits``); response ``R = A B - C² - (kq ((A + B)² >> kbits))`` at scale ``2^(2 frac)``,
    register width ``r_bits``. ``nover[0]`` counts A/B/C overflows, ``nover[1]`` R overflows.
    """
    nw = wq.shape[0]
    sh = 2 * wbits - frac
    for x in range(x0, x1):
        sa = np.int64(0)
        sb = np.int64(0)
        sc = np.int64(0)
        for i in range(nw):
            h0 = np.int64(0)
            h1 = np.int64(0)
            h2 = np.int64(0)
            for j in range(nw):
                h0 += wq[j] * np.int64(PXX[i, x + j])
                h1 += wq[j] * np.int64(PXY[i, x + j])
                h2 += wq[j] * np.int64(PYY[i, x + j])
            sa += wq[i] * h0
            sc += wq[i] * h1
            sb += wq[i] * h2
        A, o1 = _reg(_round_shift(sa, sh), acc_lo, acc_hi, wrap, acc_bits)
        B, o2 = _reg(_round_shift(sb, sh), acc_lo, acc_hi, wrap, acc_bits)
        C, o3 = _reg(_round_shift(sc, sh), acc_lo, acc_hi, wrap, acc_bits)
        nover[0] += o1 + o2 + o3
        t = A + B
        R = A * B - C * C - kq * ((t * t) >> kbits)
        R, o4 = _reg(R, r_lo, r_hi, wrap, r_bits)
        nover[1] += o4
        out[x - x0] = R
    return 0


@njit(cache=True)
def nms3x3_row(Rw, x0, x1, yo, height, threshold, border):
    """Stage 3 of Harris: threshold and 3x3 maximum with strict ties toward earlier raster
    neighbours, on (3, W + 2) response rows; pixels closer than ``border`` to the edge are 0."""
    width = Rw.shape[1] - 2
    out = np.zeros(x1 - x0, np.uint8)
    for x in range(x0, x1):
        if yo < border or yo >= height - border or x < border or x >= width - border:
            continue
        v = Rw[1, x + 1]
        if not v > threshold:
            continue
        ok = True
        for i in range(-1, 2):
            for j in range(-1, 2):
                if i == 0 and j == 0:
                    continue
                q = Rw[1 + i, x + 1 + j]
                if q > v:
                    ok = False
                elif q == v and (i < 0 or (i == 0 and j < 0)):
                    ok = False
        if ok:
            out[x - x0] = 1
    return out


@njit(cache=True)
def classify_row(P, x0, x1, variant, th_white, th_black, min_chroma, white_id, black_id, lut, out):
    """Pixel-wise colour class of packed ``R << 16 | G << 8 | B`` words (a (1, W) row):
    I = (R + G + B) // 3 > white -> white; I < black -> black; max - min < min_chroma ->
    background 0; else ``lut[hue]`` with the robocup engineer's per-pixel ``hue_pixel``."""
    for x in range(x0, x1):
        w = np.int64(P[0, x])
        r = np.int32((w >> 16) & 255)
        g = np.int32((w >> 8) & 255)
        b = np.int32(w & 255)
        i = (r + g + b) // 3
        mx = max(r, max(g, b))
        mn = min(r, min(g, b))
        if i > th_white:
            c = white_id
        elif i < th_black:
            c = black_id
        elif mx - mn < min_chroma:
            c = 0
        else:
            c = lut[_hue_pixel(r, g, b, variant)]
        out[x - x0] = c
    return 0


@njit(cache=True)
def majority_row(C, r, x0, x1, outside, out):
    """n x n majority vote on (n, W + 2r) class rows; ``outside`` marks pixels beyond the frame
    (not counted). The centre keeps its class when it is among the most frequent, else the
    smallest most frequent class wins."""
    n = 2 * r + 1
    counts = np.zeros(17, np.int64)
    for x in range(x0, x1):
        counts[:] = 0
        for i in range(n):
            for j in range(n):
                v = C[i, x + j]
                if v != outside:
                    counts[v] += 1
        c0 = C[r, x + r]
        m = 0
        for k in range(16):
            if counts[k] > m:
                m = counts[k]
        if counts[c0] == m:
            out[x - x0] = c0
        else:
            for k in range(16):
                if counts[k] == m:
                    out[x - x0] = k
                    break
    return 0


_UNREACHABLE = np.int64(1) << np.int64(60)


@njit(cache=True)
def mldp_clock(i, li, rsh, cost, new, D, lut, occ, tag_ram, normalize, max_cost, nover):
    """One clock of the ML-DP forward pass: left pixel ``i`` (1-based) enters, the ``D`` PEs
    update their states from the previous column (``cost``) into ``new`` and write one 2-bit
    tag each into their RAM bank at address ``i - 1``.

    ``rsh[d]`` is the right pixel ``j = i - d`` seen by PE ``d`` (a D-deep shift register).
    Transitions: match ``cost[d] + lut[|l - r|]`` (tag 0), left occlusion ``cost[d-1] + occ``
    (tag +1), right occlusion ``new[d+1] + occ`` (tag -1, rippling from PE D-1 down to 0).
    Strict comparisons, in that order. With ``normalize`` the column minimum is subtracted
    (tags unchanged, bounded registers); values above ``max_cost`` saturate and count.
    """
    for d in range(D - 1, -1, -1):
        j = i - d
        if j < 0:
            new[d] = _UNREACHABLE
            tag_ram[d, i - 1] = 0
            continue
        best = _UNREACHABLE
        tag = 0
        if j >= 1 and cost[d] < _UNREACHABLE:
            a = np.int64(li) - np.int64(rsh[d])
            best = cost[d] + lut[a if a >= 0 else -a]
        if d >= 1 and cost[d - 1] < _UNREACHABLE:
            v = cost[d - 1] + occ
            if v < best:
                best = v
                tag = 1
        if d + 1 < D and j >= 1 and new[d + 1] < _UNREACHABLE:
            v = new[d + 1] + occ
            if v < best:
                best = v
                tag = -1
        new[d] = best
        tag_ram[d, i - 1] = tag
    m = _UNREACHABLE
    if normalize:
        for d in range(D):
            if new[d] < m:
                m = new[d]
    for d in range(D):
        v = new[d]
        if v < _UNREACHABLE:
            if normalize:
                v -= m
            if v > max_cost:
                v = max_cost
                nover[0] += 1
        cost[d] = v
    return 0


@njit(cache=True)
def mldp_backtrack(tag_ram, N, D, out):
    """Backtracking, one clock per column from ``i = N`` down to 1, starting at ``d = 0``:
    the D banks are read at address ``i - 1`` in parallel, the path climbs the column while the
    tag is -1 (``d`` grows by the disparity change), then a 0 gives pixel ``i`` disparity ``d``
    and a +1 marks it occluded (-1 output) and lowers ``d``. ``out`` (N,) int64 in column order
    (the reorder shift register's output)."""
    d = 0
    for i in range(N, 0, -1):
        while d < D and tag_ram[d, i - 1] == -1:
            d += 1
        t = tag_ram[d, i - 1]
        if t == 0:
            out[i - 1] = d
        else:
            out[i - 1] = -1
            d -= 1
    return 0


@njit(cache=True)
def mldp_forward_row(l, r, D, lut, occ, tag_ram, cost, new, rsh, normalize, max_cost, nover):
    """All ``N`` forward clocks of one scanline (see :func:`mldp_clock`)."""
    N = l.shape[0]
    for d in range(D):
        cost[d] = _UNREACHABLE
        rsh[d] = 0
    cost[0] = 0
    for i in range(1, N + 1):
        for d in range(D - 1, 0, -1):
            rsh[d] = rsh[d - 1]
        rsh[0] = r[i - 1]
        mldp_clock(i, l[i - 1], rsh, cost, new, D, lut, occ, tag_ram, normalize, max_cost, nover)
    return 0

"""numba kernel of an SGM sweep whose horizontal and vertical paths weigh more than the diagonal ones.

``S = sum_r w_r L_r`` with ``w_r = hv_weight`` for the horizontal and the vertical directions
and 1 for the diagonal ones (``SGMConfig.hv_weight``); ``L_r`` is Hirschmüller's path cost, as
in :mod:`stereoslam.stereo._sgm_kernels`:
``L_r(p, d) = C(p, d) + min(L_r(p-r, d), L_r(p-r, d +- 1) + P1, min_k L_r(p-r, k) + P2(p)) -
min_k L_r(p-r, k)``, with ``L_r = C`` where a path enters the image, and ``P2(p)`` from the
table of :func:`~stereoslam.stereo._sgm_kernels._p2_table` at ``|I(p) - I(p - r)|``.

This is the reference of the weighting (plain loops): with ``hv_weight = 1`` it gives
:func:`~stereoslam.stereo._sgm_kernels.sgm_pass`'s sums exactly, and the fused vector sweep
:func:`~stereoslam.stereo._sgm_kernels.sgm_sweep4` (``hv_shift``), which the matcher runs for
weights 1 and 2, gives its sums exactly; weights 3 and 4 run this kernel.
:func:`sgm_pass_weighted_reference` is the same in plain Python (for the tests).
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: the largest ``hv_weight``: a sweep's weighted sum ``(2 w + 2) (255 + 4000)`` fits uint16
HV_WEIGHT_MAX = 4


#: padding of the path vectors (index -1 and D): above every path cost (<= 255 + 4000), and
#: ``PAD + P1`` fits uint16
PAD = np.uint16(60000)


@nb.njit(cache=True)
def _p2_lut(P1, P2, adaptive):
    lut = np.empty(256, np.int64)
    for g in range(256):
        lut[g] = max(P1, P2 // max(g, 1)) if adaptive else P2
    return lut


@nb.njit(cache=True)
def _step(C, y, x, buf, ip, io, pmin, P1, P2, S, w, first):
    """Path update at (x, y) from the vector ``buf[ip]`` (padded by PAD, minimum ``pmin``) into
    ``buf[io]``; adds ``w`` times it to ``S[y, x]`` (stores it when ``first``) and returns its
    minimum. A path start is a step from the all-zero vector (``min(0, P1, P2) = 0``). uint16
    lanes throughout, so that the loop vectorises."""
    D = C.shape[2]
    base = np.uint16(pmin + P2)
    p1 = np.uint16(P1)
    pm = np.uint16(pmin)
    nm = np.uint16(0xFFFF)
    for k in range(D):
        a = buf[ip, k + 1]
        b = np.uint16(buf[ip, k] + p1)
        e = np.uint16(buf[ip, k + 2] + p1)
        m = a if a < base else base
        m = m if m < b else b
        m = m if m < e else e
        v = np.uint16(np.uint16(C[y, x, k]) + np.uint16(m - pm))
        buf[io, k + 1] = v
        if first:
            S[y, x, k] = np.uint16(v * w)
        else:
            S[y, x, k] = np.uint16(S[y, x, k] + np.uint16(v * w))
        nm = nm if nm < v else v
    return nm


@nb.njit(cache=True, nogil=True)
def sgm_pass_weighted(C, img, P1, P2, adaptive, diagonals, reverse, hv_weight, S):
    """One sweep: ``S`` (H, W, D) uint16 receives ``hv_weight * (L_h + L_v)`` plus, with
    ``diagonals``, ``L_a + L_b`` of the sweep's directions (forward: from the left, the top,
    the top left and the top right; ``reverse`` mirrors both axes).

    Parameters
    ----------
    C : (H, W, D) uint8
        Pixel costs.
    img : (H, W) uint8
        Left image (adaptive P2).
    P1, P2 : int
        ``0 <= P1 <= P2 <= 4000``.
    adaptive : bool
    diagonals : bool
    reverse : bool
    hv_weight : int
        1..:data:`HV_WEIGHT_MAX`.
    S : (H, W, D) uint16
        Output.
    """
    H, W, D = C.shape
    P1 = np.int64(P1)
    lut = _p2_lut(P1, np.int64(P2), adaptive)
    w = np.uint16(hv_weight)
    one = np.uint16(1)
    step = -1 if reverse else 1
    # vectors: row (parity * 3 + direction) * W + x of the vertical (0) and the two diagonal
    # paths (1, 2) of the previous and the current image row, then the horizontal path's two
    # (nh, nh + 1) and the all-zero vector (nh + 2) that path starts step from
    nh = 6 * W
    zero = nh + 2
    buf = np.full((nh + 3, D + 2), PAD, np.uint16)
    buf[zero, 1:D + 1] = 0
    mins = np.zeros(nh + 3, np.uint16)
    for yi in range(H):
        y = H - 1 - yi if reverse else yi
        yp = min(H - 1, max(0, y - step))
        q = ((yi + 1) & 1) * 3 * W  # previous row's vectors
        r = (yi & 1) * 3 * W
        for xi in range(W):
            x = W - 1 - xi if reverse else xi
            xp = min(W - 1, max(0, x - step))
            xq = min(W - 1, max(0, x + step))
            g = np.int64(img[y, x])
            io = nh + (xi & 1)
            ip = zero if xi == 0 else nh + 1 - (xi & 1)
            mins[io] = _step(C, y, x, buf, ip, io, mins[ip], P1, lut[abs(g - np.int64(img[y, xp]))], S, w, True)
            ip = zero if yi == 0 else q + x
            io = r + x
            mins[io] = _step(C, y, x, buf, ip, io, mins[ip], P1, lut[abs(g - np.int64(img[yp, x]))], S, w,
                             False)
            if diagonals:
                ip = zero if yi == 0 or xi == 0 else q + W + xp
                io = r + W + x
                mins[io] = _step(C, y, x, buf, ip, io, mins[ip], P1, lut[abs(g - np.int64(img[yp, xp]))], S, one,
                                 False)
                ip = zero if yi == 0 or xi == W - 1 else q + 2 * W + xq
                io = r + 2 * W + x
                mins[io] = _step(C, y, x, buf, ip, io, mins[ip], P1, lut[abs(g - np.int64(img[yp, xq]))], S, one,
                                 False)


def sgm_pass_weighted_reference(C, img, P1, P2, adaptive, diagonals, reverse, hv_weight):
    """:func:`sgm_pass_weighted` in plain Python, one direction at a time (slow: tests only).

    Returns
    -------
    (H, W, D) uint16
    """
    C = np.asarray(C, np.int64)
    img = np.asarray(img, np.int64)
    H, W, D = C.shape
    s = -1 if reverse else 1
    dirs = [((s, 0), hv_weight), ((0, s), hv_weight)]  # predecessor is p - r
    if diagonals:
        dirs += [((s, s), 1), ((-s, s), 1)]
    total = np.zeros((H, W, D), np.int64)
    ys = range(H - 1, -1, -1) if reverse else range(H)
    xs = list(range(W - 1, -1, -1) if reverse else range(W))
    for (dx, dy), w in dirs:
        Lr = np.zeros((H, W, D), np.int64)
        for y in ys:
            for x in xs:
                px, py = x - dx, y - dy
                if not (0 <= px < W and 0 <= py < H):
                    Lr[y, x] = C[y, x]
                    continue
                g = abs(img[y, x] - img[py, px])
                p2 = max(P1, P2 // max(g, 1)) if adaptive else P2
                prev = Lr[py, px]
                pm = prev.min()
                cand = [prev, np.full(D, pm + p2)]
                cand.append(np.concatenate(([1 << 40], prev[:-1] + P1)))
                cand.append(np.concatenate((prev[1:] + P1, [1 << 40])))
                Lr[y, x] = C[y, x] + np.min(cand, axis=0) - pm
        total += w * Lr
    return total.astype(np.uint16)

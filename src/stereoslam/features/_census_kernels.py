"""numba kernels of the census transform and the Hamming distance (see :mod:`.census`)."""

from __future__ import annotations

import numba as nb
import numpy as np
from numba import types
from numba.extending import intrinsic


@intrinsic
def _llvm_ctpop64(typingctx, x):
    """LLVM ``ctpop`` on a uint64 (one POPCNT instruction on x86-64)."""
    if not isinstance(x, types.Integer):
        return None
    sig = types.uint64(types.uint64)

    def codegen(context, builder, signature, args):
        (val,) = args
        val = context.cast(builder, val, signature.args[0], types.uint64)
        return builder.ctpop(val)

    return sig, codegen


@nb.njit(cache=True, inline="always")
def popcount64(x):
    """Number of set bits of a uint64 (numba-callable; 0..64 as int64)."""
    return np.int64(_llvm_ctpop64(np.uint64(x)))


@nb.njit(cache=True, parallel=True)
def census_transform_kernel(img, win_w, win_h, greater, out):
    """Census of ``img`` (H, W) uint8 into ``out`` (H, W) uint64; see ``census_transform``.

    Bits are appended in raster order of the window (row by row from the top, left to right in
    each row), skipping the centre: ``code = (code << 1) | (I(neighbour) < I(centre))``; so the
    top-left neighbour ends in the most significant used bit and the bottom-right one in bit 0.
    Neighbours outside the image take the value of the nearest border pixel (replicate).
    With ``greater`` the bit is ``I(neighbour) > I(centre)`` instead (the wording of "Stereo
    Calculation of Significant Points Using a FPGA").
    Rows in parallel, each by :func:`census_row`.
    """
    H, W = img.shape
    rx = win_w // 2
    for y in nb.prange(H):
        census_row(img, y, win_w, win_h, greater, out[y], np.empty(W + 2 * rx, np.uint8),
                   np.zeros(W, np.uint8))


@nb.njit(cache=True, nogil=True)
def census_rows_kernel(img, y0, y1, win_w, win_h, greater, out):
    """Rows ``y0 <= y < y1`` of :func:`census_transform_kernel` into ``out`` (H, W) uint64, on
    the calling thread (no parallel region: for callers that split the rows between their own
    threads, such as SGM's two sweeps, each computing the codes of the rows it reaches first)."""
    W = img.shape[1]
    rx = win_w // 2
    Wp = -(-W // 128) * 128  # whole blocks of vector iterations: no scalar remainder loops
    pad = np.zeros(Wp + 2 * rx, np.uint8)
    acc = np.empty(Wp, np.uint8)
    if Wp == W:
        for y in range(y0, y1):
            acc[:] = 0
            census_row(img, y, win_w, win_h, greater, out[y], pad, acc)
        return
    o = np.empty(Wp, np.uint64)
    cen = np.zeros(Wp, np.uint8)
    for y in range(y0, y1):
        acc[:] = 0
        _census_row_padded(img, y, win_w, win_h, greater, o, pad, acc, cen, Wp)
        oy = out[y]
        for i in range(W):
            oy[i] = o[i]


@nb.njit(cache=True)
def _census_row_padded(img, y, win_w, win_h, greater, o, pad, acc, cen, Wp):
    """:func:`census_row` on rows padded to ``Wp`` (a multiple of 128) pixels: ``o`` (Wp,)
    uint64, ``pad`` (Wp + 2 rx,), ``acc`` (Wp,) uint8 (zeroed) and ``cen`` (Wp,) uint8 scratch;
    the codes of the first W pixels are those of census_row, the others garbage. Every inner
    loop runs over whole blocks of vector iterations (a row of 463 pixels left 79 to the
    scalar remainder of each of the 48 loops of a 7x7 window: Art 0.60 -> 0.44 ms an image,
    one thread)."""
    c = img[y]
    for i in range(img.shape[1]):  # the centre row (its lanes >= W compare garbage with garbage)
        cen[i] = c[i]
    _census_row_core(img, y, win_w, win_h, greater, o, pad, acc, cen, Wp)


@nb.njit(cache=True)
def census_row(img, y, win_w, win_h, greater, o, pad, acc):
    """Row ``y`` of :func:`census_transform_kernel` into ``o`` (W,) uint64 (``pad`` (W + 2 rx,)
    and ``acc`` (W,) uint8 scratch, ``acc`` zeroed).

    Row-vectorised (the technique of ``stereo._sparse_kernels.census_segments``): each
    neighbour row is copied once into a scratch row padded by ``rx`` replicated pixels on
    either side, and for every window offset the comparison bit is shifted into a whole row
    at once. The bits are first gathered in a uint8 row (32 lanes per 256-bit register
    instead of 4 uint64 ones), which is shifted into the uint64 codes every 8 bits: the same
    codes as shifting each bit into them. All inner loops index slices from 0, so LLVM drops
    numba's negative-index wraparound check and emits SIMD code. A plain function called
    from the parallel loop, not the loop's body itself: inside a ``prange`` body the same
    loops ran 3.5x slower.
    """
    _census_row_core(img, y, win_w, win_h, greater, o, pad, acc, img[y], img.shape[1])


@nb.njit(cache=True, inline="always")
def _census_row_core(img, y, win_w, win_h, greater, o, pad, acc, cen, n):
    """The loops of :func:`census_row` over ``n >= W`` lanes: ``cen`` the centre row (lanes
    ``>= W`` garbage), ``o`` / ``acc`` (>= n,), ``pad`` (>= n + 2 rx,) with ``acc`` zeroed; the
    codes of lanes ``< W`` are those of the row, the others garbage."""
    H, W = img.shape
    rx = win_w // 2
    ry = win_h // 2
    one = np.uint8(1)
    eight = np.uint64(8)
    for i in range(n):
        o[i] = 0
    nbits = 0  # bits in acc not yet in the codes
    for dy in range(-ry, ry + 1):
        nrow = img[min(max(y + dy, 0), H - 1)]
        for i in range(rx):
            pad[i] = nrow[0]
            pad[W + rx + i] = nrow[W - 1]
        pv = pad[rx : rx + W]
        for i in range(W):
            pv[i] = nrow[i]
        for dx in range(-rx, rx + 1):
            if dy == 0 and dx == 0:
                continue
            ns = pad[rx + dx : rx + dx + n]
            if greater:
                for i in range(n):
                    acc[i] = np.uint8((acc[i] << one) | np.uint8(ns[i] > cen[i]))
            else:
                for i in range(n):
                    acc[i] = np.uint8((acc[i] << one) | np.uint8(ns[i] < cen[i]))
            nbits += 1
            if nbits == 8:
                for i in range(n):
                    o[i] = (o[i] << eight) | np.uint64(acc[i])
                nbits = 0
    if nbits > 0:
        mask = np.uint8((1 << nbits) - 1)
        sh = np.uint64(nbits)
        for i in range(n):
            o[i] = (o[i] << sh) | np.uint64(acc[i] & mask)


@nb.njit(cache=True)
def hamming_kernel(a, b, out):
    """``out[k] = popcount(a[k] ^ b[k])`` over flat uint64 arrays."""
    for k in range(a.size):
        out[k] = popcount64(a[k] ^ b[k])

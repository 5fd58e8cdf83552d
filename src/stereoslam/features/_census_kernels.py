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
    With ``greater`` the bit is ``I(neighbour) > I(centre)`` instead (seed 001's wording).

    Row-vectorised (the technique of ``stereo._sparse_kernels.census_segments``): each
    neighbour row is copied once into a scratch row padded by ``rx`` replicated pixels on
    either side, and for every window offset the comparison bit is shifted into the codes of
    the whole row at once. All inner loops index slices from 0, so LLVM drops numba's
    negative-index wraparound check and emits SIMD code (about 5x faster than per-pixel loops).
    """
    H, W = img.shape
    rx = win_w // 2
    ry = win_h // 2
    one = np.uint64(1)
    for y in nb.prange(H):
        pad = np.empty(W + 2 * rx, np.uint8)
        o = out[y]
        c = img[y]
        for i in range(W):
            o[i] = 0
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
                ns = pad[rx + dx : rx + dx + W]
                if greater:
                    for i in range(W):
                        o[i] = (o[i] << one) | np.uint64(ns[i] > c[i])
                else:
                    for i in range(W):
                        o[i] = (o[i] << one) | np.uint64(ns[i] < c[i])


@nb.njit(cache=True)
def hamming_kernel(a, b, out):
    """``out[k] = popcount(a[k] ^ b[k])`` over flat uint64 arrays."""
    for k in range(a.size):
        out[k] = popcount64(a[k] ^ b[k])

"""numba kernels of :mod:`stereoslam.imgproc` (3x3 integer gradients, float 3x3 and separable
convolution). Border handling is an integer code: 0 = zero output on the 1-pixel frame the 3x3
window cannot cover (what a streaming line-buffer design produces), 1 = OpenCV's
BORDER_REFLECT_101 (``gfedcb|abcdefgh|gfedcba``)."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

BORDER_ZERO = 0
BORDER_REFLECT101 = 1


@njit(cache=True, inline="always")
def reflect101(i, n):
    """Index ``i`` mirrored into ``[0, n)`` without repeating the edge sample."""
    if n == 1:
        return 0
    while i < 0 or i >= n:
        if i < 0:
            i = -i
        if i >= n:
            i = 2 * n - 2 - i
    return i


@njit(cache=True, parallel=True)
def gradient3x3_u8(img, center_weight, border):
    """Integer 3x3 gradients of a uint8 image.

    ``gx = sum_k w_k (I[y+k, x+1] - I[y+k, x-1])`` and ``gy = sum_k w_k (I[y+1, x+k] - I[y-1, x+k])``
    with weights ``(1, c, 1)``, ``c = center_weight`` (1: Prewitt, 2: Sobel). Returns two int16
    maps (|g| <= 4 * 255 fits)."""
    h, w = img.shape
    gx = np.zeros((h, w), np.int16)
    gy = np.zeros((h, w), np.int16)
    c = np.int32(center_weight)
    for y in prange(h):
        if border == BORDER_ZERO and (y == 0 or y == h - 1):
            continue
        ym = reflect101(y - 1, h)
        yp = reflect101(y + 1, h)
        for x in range(w):
            if border == BORDER_ZERO and (x == 0 or x == w - 1):
                continue
            if x == 0 or x == w - 1:
                xm = reflect101(x - 1, w)
                xp = reflect101(x + 1, w)
            else:
                xm = x - 1
                xp = x + 1
            dx, dy = gradient3x3_at(img, ym, y, yp, xm, x, xp, c)
            gx[y, x] = np.int16(dx)
            gy[y, x] = np.int16(dy)
    return gx, gy


@njit(cache=True, inline="always")
def gradient3x3_at(img, ym, y, yp, xm, x, xp, c):
    """The integer gradients ``(gx, gy)`` of :func:`gradient3x3_u8` at ``(x, y)`` from the rows
    ``ym, y, yp`` and columns ``xm, x, xp`` of its 3x3 window (border handling is the
    caller's), centre weight ``c`` (int32)."""
    a = np.int32(img[ym, xm])
    b = np.int32(img[ym, x])
    cc = np.int32(img[ym, xp])
    d = np.int32(img[y, xm])
    f = np.int32(img[y, xp])
    g = np.int32(img[yp, xm])
    hh = np.int32(img[yp, x])
    i = np.int32(img[yp, xp])
    return (cc - a) + c * (f - d) + (i - g), (g - a) + c * (hh - b) + (i - cc)


@njit(cache=True, parallel=True)
def correlate3x3_f32(img, k, border):
    """``out[y, x] = sum_{i,j} k[i, j] * img[y + i - 1, x + j - 1]`` in float32 (correlation, as
    OpenCV's filter2D)."""
    h, w = img.shape
    out = np.zeros((h, w), np.float32)
    for y in prange(h):
        if border == BORDER_ZERO and (y == 0 or y == h - 1):
            continue
        for x in range(w):
            if border == BORDER_ZERO and (x == 0 or x == w - 1):
                continue
            acc = np.float32(0.0)
            for i in range(3):
                yy = reflect101(y + i - 1, h)
                for j in range(3):
                    xx = reflect101(x + j - 1, w)
                    acc += np.float32(k[i, j]) * np.float32(img[yy, xx])
            out[y, x] = acc
    return out


@njit(cache=True, parallel=True)
def separable_f32(img, kx, ky):
    """Separable correlation with 1-D kernels ``kx`` (along rows) then ``ky`` (along columns),
    BORDER_REFLECT_101, float32 accumulation (each output sums its taps in kernel order, so
    the row-wise loops give the same bits as a per-pixel loop)."""
    h, w = img.shape
    rx = kx.shape[0] // 2
    tmp = np.empty((h, w), np.float32)
    for y in prange(h):
        _separable_row_x(img, y, kx, tmp[y], np.empty(w + 2 * rx, np.float32))
    out = np.empty((h, w), np.float32)
    for y in prange(h):
        _separable_row_y(tmp, y, ky, out[y])
    return out


@njit(cache=True)
def _separable_row_x(img, y, kx, out, pad):
    """Row ``y`` of the horizontal pass: the row padded by reflection, then one loop over
    the row per tap (vectorises; loops directly in a ``prange`` body compile slower)."""
    w = img.shape[1]
    rx = kx.shape[0] // 2
    for i in range(w + 2 * rx):
        pad[i] = np.float32(img[y, reflect101(i - rx, w)])
    for x in range(w):
        out[x] = np.float32(0.0)
    for j in range(kx.shape[0]):
        kj = np.float32(kx[j])
        src = pad[j : j + w]
        for x in range(w):
            out[x] += kj * src[x]


@njit(cache=True)
def _separable_row_y(tmp, y, ky, out):
    """Row ``y`` of the vertical pass (one loop over the row per tap)."""
    h, w = tmp.shape
    ry = ky.shape[0] // 2
    for x in range(w):
        out[x] = np.float32(0.0)
    for i in range(ky.shape[0]):
        ki = np.float32(ky[i])
        src = tmp[reflect101(y + i - ry, h)]
        for x in range(w):
            out[x] += ki * src[x]

"""numba kernels of the radial-tangential (OpenCV "plumb bob") distortion model.

All kernels work on normalised image coordinates ``(x, y) = (X / Z, Y / Z)`` and the distortion
vector ``dist = (k1, k2, p1, p2, k3)``. The public, validated functions are in
:mod:`stereoslam.camera.projection`; the tests hold plain numpy references for every kernel.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _distort_one(x, y, k1, k2, p1, p2, k3):
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return xd, yd


@njit(cache=True)
def distort_normalized(xy, dist):
    """Apply the distortion to ``xy (N, 2)`` normalised coordinates; returns ``(N, 2)``."""
    n = xy.shape[0]
    out = np.empty((n, 2), dtype=np.float64)
    k1, k2, p1, p2, k3 = dist[0], dist[1], dist[2], dist[3], dist[4]
    for i in range(n):
        xd, yd = _distort_one(xy[i, 0], xy[i, 1], k1, k2, p1, p2, k3)
        out[i, 0] = xd
        out[i, 1] = yd
    return out


@njit(cache=True, inline="always")
def _undistort_one(xd, yd, k1, k2, p1, p2, k3, n_fixed, max_newton, tol):
    """Invert the distortion at one point.

    ``n_fixed`` fixed-point steps (OpenCV's scheme ``x <- (xd - tangential(x)) / radial(x)``)
    give a start that Newton's method (analytic 2x2 Jacobian) polishes until the step is below
    ``tol``. Returns ``(x, y, residual)`` where residual is ``|distort(x, y) - (xd, yd)|``.
    """
    x = xd
    y = yd
    for _ in range(n_fixed):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        if radial <= 0.0:
            break
        x = (xd - dx) / radial
        y = (yd - dy) / radial
    for _ in range(max_newton):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
        fx = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) - xd
        fy = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y - yd
        # Jacobian of the distorted point with respect to (x, y)
        j00 = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x
        j01 = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y
        j10 = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y
        j11 = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x
        det = j00 * j11 - j01 * j10
        if det == 0.0 or not np.isfinite(det):
            break
        sx = (j11 * fx - j01 * fy) / det
        sy = (-j10 * fx + j00 * fy) / det
        x -= sx
        y -= sy
        if abs(sx) + abs(sy) < tol:
            break
    xr, yr = _distort_one(x, y, k1, k2, p1, p2, k3)
    res = np.sqrt((xr - xd) ** 2 + (yr - yd) ** 2)
    return x, y, res


@njit(cache=True)
def undistort_normalized(xyd, dist, n_fixed, max_newton, tol, max_residual):
    """Invert the distortion for ``xyd (N, 2)``; points whose residual exceeds
    ``max_residual`` (no convergence, outside the model's invertible region) become NaN."""
    n = xyd.shape[0]
    out = np.empty((n, 2), dtype=np.float64)
    k1, k2, p1, p2, k3 = dist[0], dist[1], dist[2], dist[3], dist[4]
    for i in range(n):
        x, y, res = _undistort_one(xyd[i, 0], xyd[i, 1], k1, k2, p1, p2, k3,
                                   n_fixed, max_newton, tol)
        if res > max_residual or not np.isfinite(res):
            out[i, 0] = np.nan
            out[i, 1] = np.nan
        else:
            out[i, 0] = x
            out[i, 1] = y
    return out


@njit(cache=True)
def rectify_map(K_src, dist, M, K_new_inv, width, height, map_x, map_y):
    """Fill the inverse map of an undistort+rectify warp.

    For each output pixel ``p = (u, v, 1)`` the ray ``r = M @ K_new_inv @ p`` in the source
    camera frame (``M = R_rect^T``) is projected with the source camera's distortion and
    intrinsics; ``map_x, map_y (height, width) float32`` get the source pixel. Rays with
    ``r_z <= 0`` get ``-1`` (outside).
    """
    fx, s, cx = K_src[0, 0], K_src[0, 1], K_src[0, 2]
    fy, cy = K_src[1, 1], K_src[1, 2]
    k1, k2, p1, p2, k3 = dist[0], dist[1], dist[2], dist[3], dist[4]
    A = M @ K_new_inv
    for v in range(height):
        for u in range(width):
            X = A[0, 0] * u + A[0, 1] * v + A[0, 2]
            Y = A[1, 0] * u + A[1, 1] * v + A[1, 2]
            Z = A[2, 0] * u + A[2, 1] * v + A[2, 2]
            if Z <= 0.0:
                map_x[v, u] = -1.0
                map_y[v, u] = -1.0
                continue
            x = X / Z
            y = Y / Z
            xd, yd = _distort_one(x, y, k1, k2, p1, p2, k3)
            map_x[v, u] = fx * xd + s * yd + cx
            map_y[v, u] = fy * yd + cy

"""Non-maximum suppression, minimum-distance selection and subpixel refinement of corners."""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError
from stereoslam.features import _kernels


def _check_map(response) -> np.ndarray:
    r = np.asarray(response)
    if r.ndim != 2 or r.size == 0:
        raise InputError(f"response must be a non-empty (H, W) map; got shape {r.shape}")
    if r.dtype.kind not in "fiu":
        raise InputError(f"response must be numeric; got {r.dtype}")
    return np.ascontiguousarray(r, dtype=np.float32)


def nonmax_suppression_3x3(response, threshold: float, *, border: int = 1, strict_ties: bool = True):
    """Local maxima of a response map in 3x3 neighbourhoods (ChipVision2's corner filter).

    Parameters
    ----------
    response : (H, W) float or integer array
        Corner response (converted to float32), non-empty.
    threshold : float
        Keep only ``response > threshold``; finite.
    border : int
        Candidates must lie at least this many pixels (>= 1) from the image edge.
    strict_ties : bool
        True: a plateau of equal maxima keeps its first pixel in raster order. False: OpenCV's
        ``response == dilate(response)`` rule (every plateau pixel is kept).

    Returns
    -------
    uv : (N, 2) float32
        ``(u, v)`` = (column, row) of the maxima, integer-valued pixels, raster order.
    values : (N,) float32
        ``response`` at each maximum.

    Raises
    ------
    InputError
        If ``response`` is not a non-empty numeric 2-D array, ``border`` is not an integer
        >= 1 or ``threshold`` is not finite.
    """
    r = _check_map(response)
    if not isinstance(border, int | np.integer) or border < 1:
        raise InputError(f"border must be an integer >= 1; got {border!r}")
    if not np.isfinite(threshold):
        raise InputError(f"threshold must be finite; got {threshold}")
    rows, cols, vals = _kernels.nms3x3(r, np.float32(threshold), int(border), bool(strict_ties))
    uv = np.stack([cols, rows], axis=1).astype(np.float32)
    return uv, vals


def sort_strongest_first(uv: np.ndarray, values: np.ndarray, width: int) -> np.ndarray:
    """Order (indices) by descending value; ties put the later raster position first, as
    OpenCV's ``greaterThanPtr`` comparator does.

    Parameters
    ----------
    uv : (N, 2) ndarray
        Integer-valued pixel positions ``(u, v)`` = (column, row).
    values : (N,) ndarray
        Their scores (e.g. corner responses); higher is stronger.
    width : int
        Image width in pixels, used for the raster position ``v * width + u``.

    Returns
    -------
    (N,) int64
        Indices into ``uv`` / ``values``, strongest first.
    """
    flat = uv[:, 1].astype(np.int64) * int(width) + uv[:, 0].astype(np.int64)
    if len(flat) < 2 or bool(np.all(flat[1:] > flat[:-1])):
        rev = np.arange(len(flat) - 1, -1, -1)  # already in raster order (as NMS returns)
    else:
        rev = np.argsort(-flat, kind="stable")  # latest raster position first
    order = np.argsort(-values[rev].astype(np.float64), kind="stable")
    return rev[order]


def select_min_distance(uv, min_distance: float, max_corners: int | None, size) -> np.ndarray:
    """Greedy spacing of strongest-first points (``cv2.goodFeaturesToTrack``'s rule).

    Parameters
    ----------
    uv : (N, 2) float
        Points sorted strongest first.
    min_distance : float
        A point is dropped when a kept one lies at distance ``< min_distance`` (px); < 1 disables.
    max_corners : int or None
        Stop after this many (None or 0: no limit).
    size : (int, int)
        Image ``(width, height)`` in pixels; every point must lie inside it.

    Returns
    -------
    (M,) int64
        Indices into ``uv`` of the kept points, in the input (strongest-first) order.

    Raises
    ------
    InputError
        If ``uv`` is not ``(N, 2)`` or holds a point outside the image, ``min_distance`` is not
        a finite number >= 0 or ``max_corners`` is negative.
    """
    uv = np.asarray(uv, dtype=np.float64)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise InputError(f"uv must have shape (N, 2); got {uv.shape}")
    w, h = int(size[0]), int(size[1])
    # the kernel's spacing grid is indexed by the points: one outside would write out of bounds
    outside = ~((uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h))
    if outside.any():
        i = int(np.flatnonzero(outside)[0])
        raise InputError(f"uv must lie inside the {w}x{h} image; point {i} is {tuple(uv[i].tolist())}")
    if not np.isfinite(min_distance) or min_distance < 0:
        raise InputError(f"min_distance must be a finite number >= 0; got {min_distance}")
    mc = 0 if max_corners is None else int(max_corners)
    if mc < 0:
        raise InputError(f"max_corners must be >= 0 or None; got {max_corners}")
    return _kernels.select_min_distance(
        np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1]), w, h, float(min_distance), mc
    )


def refine_subpixel(response, uv) -> np.ndarray:
    """Subpixel corner positions by a per-axis parabola through the response.

    For each axis, ``delta = (R[-1] - R[+1]) / (2 (R[-1] - 2 R[0] + R[+1]))`` where the curvature
    is negative (a true maximum), clamped to ``[-0.5, 0.5]``; 0 elsewhere and on the image frame.

    Parameters
    ----------
    response : (H, W) float or integer array
        Corner response the maxima were found in.
    uv : (N, 2) float
        Integer-valued maxima ``(u, v)`` = (column, row) of ``response`` (rounded to the
        nearest pixel), inside the map.

    Returns
    -------
    (N, 2) float32
        Refined ``(u, v)``, each coordinate moved by at most 0.5 pixel.

    Raises
    ------
    InputError
        If ``response`` is not a non-empty numeric 2-D array, ``uv`` is not ``(N, 2)`` or a
        point lies outside the map.
    """
    r = _check_map(response).astype(np.float64)
    uv = np.asarray(uv, dtype=np.float32)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise InputError(f"uv must have shape (N, 2); got {uv.shape}")
    if len(uv) == 0:
        return uv.copy()
    h, w = r.shape
    u = np.rint(uv[:, 0]).astype(np.int64)
    v = np.rint(uv[:, 1]).astype(np.int64)
    if np.any((u < 0) | (u >= w) | (v < 0) | (v >= h)):
        raise InputError("uv must lie inside the response map")
    out = uv.astype(np.float64).copy()
    inner_u = (u > 0) & (u < w - 1)
    inner_v = (v > 0) & (v < h - 1)
    uc = np.clip(u, 1, w - 2)
    vc = np.clip(v, 1, h - 2)
    for axis, inner in ((0, inner_u), (1, inner_v)):
        if axis == 0:
            rm, r0, rp = r[v, uc - 1], r[v, uc], r[v, uc + 1]
        else:
            rm, r0, rp = r[vc - 1, u], r[vc, u], r[vc + 1, u]
        den = rm - 2.0 * r0 + rp
        ok = inner & (den < 0)
        delta = np.zeros(len(uv))
        delta[ok] = (rm[ok] - rp[ok]) / (2.0 * den[ok])
        out[:, axis] += np.clip(delta, -0.5, 0.5)
    return out.astype(np.float32)

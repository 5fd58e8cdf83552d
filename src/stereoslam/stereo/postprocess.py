"""Disparity post-processing: left-right check, uniqueness, subpixel, speckles, holes, median.

All functions take and return float32 ``(H, W)`` left-referenced disparity maps with NaN for
invalid pixels. The steps that need the matching costs (uniqueness ratio, subpixel refinement and
the left-right check from the cost volume) work on a cost volume ``(H, W, D)`` whose last axis
is ``d - min_disparity``; the matchers apply the same rules inside their kernels.
"""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError

__all__ = [
    "left_right_check",
    "right_disparity_from_cost",
    "left_right_check_from_cost",
    "wta_from_cost",
    "subpixel_offset",
    "remove_speckles",
    "fill_holes_background",
    "median_filter_disparity",
    "SUBPIXEL_MODES",
]

SUBPIXEL_MODES = ("none", "parabola", "equiangular")


def _check_disp(disp, name="disparity") -> np.ndarray:
    arr = np.asarray(disp)
    if arr.ndim != 2 or arr.size == 0:
        raise InputError(f"{name} must be a non-empty (H, W) array; got shape {arr.shape}")
    if arr.dtype.kind != "f":
        raise InputError(f"{name} must be float (NaN = invalid); got {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=np.float32)


def left_right_check(disp_left, disp_right, max_diff: float = 1.0) -> np.ndarray:
    """Left-right consistency check (second pass).

    Parameters
    ----------
    disp_left : (H, W) float
        Left-referenced disparity, ``x_right = x_left - d``.
    disp_right : (H, W) float
        Right-referenced disparity, ``x_left = x_right + d`` (e.g. from matching the mirrored
        pair, see :func:`stereoslam.stereo.compute_disparity` with ``lr_check="second-pass"``).
    max_diff : float
        Largest accepted ``|d_left(x) - d_right(round(x - d_left(x)))|``, pixels.

    Returns
    -------
    (H, W) float32
        ``disp_left`` with inconsistent and occluded pixels set to NaN.
    """
    dl = _check_disp(disp_left, "disp_left")
    dr = _check_disp(disp_right, "disp_right")
    if dl.shape != dr.shape:
        raise InputError(f"disp_left and disp_right must have the same shape; got {dl.shape} and {dr.shape}")
    if not max_diff >= 0:
        raise InputError(f"max_diff must be >= 0; got {max_diff}")
    from stereoslam.stereo._post_kernels import lr_check_kernel

    out = np.empty_like(dl)
    lr_check_kernel(dl, dr, np.float32(max_diff), out)
    return out


def _check_volume(cost) -> np.ndarray:
    cost = np.asarray(cost)
    if cost.ndim != 3 or cost.size == 0:
        raise InputError(f"cost volume must be a non-empty (H, W, D) array; got shape {cost.shape}")
    return cost


def _valid_mask(W: int, D: int, min_disparity: int) -> np.ndarray:
    x = np.arange(W)[:, None]
    d = min_disparity + np.arange(D)[None, :]
    return (x - d >= 0) & (x - d <= W - 1)


def wta_from_cost(cost, min_disparity: int = 0, uniqueness_ratio: int = 0, subpixel: str = "none"):
    """Winner-take-all disparity from a cost volume, with the uniqueness ratio and subpixel.

    Only disparities with ``0 <= x - d <= W - 1`` compete; ties go to the smallest ``d``. The
    uniqueness test (OpenCV's rule) rejects a pixel when some ``d`` with ``|d - d_best| > 1``
    has ``cost(d) * (100 - ratio) < cost(d_best) * 100``. Subpixel offsets use the costs at
    ``d_best +- 1`` (see :func:`subpixel_offset`) and are applied only away from the range ends.

    Parameters
    ----------
    cost : (H, W, D) integer or float array
        Cost of ``d = min_disparity + k`` at index ``k`` (lower is better), so the volume
        covers the half-open range ``[min_disparity, min_disparity + D)``.
    min_disparity : int
        Disparity of index 0, pixels (left-referenced, ``x_right = x_left - d``).
    uniqueness_ratio : int, 0..99
        Margin in percent by which the best cost must beat every non-adjacent cost; 0 turns
        the test off.
    subpixel : {"none", "parabola", "equiangular"}
        Subpixel fit of :func:`subpixel_offset`; "none" keeps integer disparities.

    Returns
    -------
    (H, W) float32
        Disparity, NaN where no disparity is possible or the uniqueness test fails.

    Raises
    ------
    InputError
        If ``cost`` is not a non-empty 3-D array, ``subpixel`` is not one of
        :data:`SUBPIXEL_MODES` or ``uniqueness_ratio`` is outside 0..99.
    """
    cost = _check_volume(cost)
    if subpixel not in SUBPIXEL_MODES:
        raise InputError(f"subpixel must be one of {SUBPIXEL_MODES}; got {subpixel!r}")
    if not 0 <= int(uniqueness_ratio) < 100:
        raise InputError(f"uniqueness_ratio must be in 0..99; got {uniqueness_ratio}")
    H, W, D = cost.shape
    valid = _valid_mask(W, D, min_disparity)[None]
    big = np.iinfo(np.int64).max // 4
    c = np.where(valid, cost.astype(np.int64) if cost.dtype.kind in "iu" else cost, big)
    best = np.argmin(c, axis=2)
    cbest = np.take_along_axis(c, best[..., None], 2)[..., 0]
    disp = (best + min_disparity).astype(np.float32)
    disp[~valid.any(axis=2).repeat(H, 0)] = np.nan
    if uniqueness_ratio > 0:
        k = np.arange(D)[None, None, :]
        far = np.abs(k - best[..., None]) > 1
        bad = (far & valid & (c * (100 - uniqueness_ratio) < cbest[..., None] * 100)).any(axis=2)
        disp[bad] = np.nan
    if subpixel != "none":
        inner = (best > 0) & (best < D - 1)
        bm = np.clip(best - 1, 0, D - 1)[..., None]
        bp = np.clip(best + 1, 0, D - 1)[..., None]
        cm = np.take_along_axis(c, bm, 2)[..., 0]
        cp = np.take_along_axis(c, bp, 2)[..., 0]
        vm = np.take_along_axis(np.broadcast_to(valid, c.shape), bm, 2)[..., 0]
        vp = np.take_along_axis(np.broadcast_to(valid, c.shape), bp, 2)[..., 0]
        ok = inner & vm & vp & np.isfinite(disp)
        off = subpixel_offset(cm[ok], cbest[ok], cp[ok], subpixel)
        disp[ok] += off.astype(np.float32)
    return disp


def subpixel_offset(c_minus, c0, c_plus, mode: str = "parabola") -> np.ndarray:
    """Subpixel offset in ``[-0.5, 0.5]`` from the costs at ``d - 1``, ``d`` and ``d + 1``.

    ``parabola``: vertex of the parabola through the three costs,
    ``(c- - c+) / (2 (c- - 2 c0 + c+))``. ``equiangular`` (symmetric V, Shimizu & Okutomi):
    ``(c- - c+) / (2 (max(c-, c+) - c0))``. A flat triple (zero denominator) gives 0.

    Parameters
    ----------
    c_minus, c0, c_plus : array_like of float or int, broadcastable
        Matching costs (lower is better) at disparities ``d - 1``, ``d`` and ``d + 1``, where
        ``d`` is the integer winner.
    mode : {"parabola", "equiangular"}
        Curve fitted through the three costs.

    Returns
    -------
    ndarray of float64, the broadcast shape (a numpy float64 for scalar inputs)
        Offset in pixels to add to ``d``, clipped to ``[-0.5, 0.5]``; positive towards
        ``d + 1``. 0 where the denominator is not positive (flat costs, or ``c0`` not below
        its neighbours).

    Raises
    ------
    InputError
        If ``mode`` is not "parabola" or "equiangular".

    Examples
    --------
    >>> float(subpixel_offset(3.0, 1.0, 2.0, "parabola"))
    0.16666666666666666
    """
    if mode not in ("parabola", "equiangular"):
        raise InputError(f"subpixel mode must be 'parabola' or 'equiangular'; got {mode!r}")
    cm = np.asarray(c_minus, np.float64)
    c0 = np.asarray(c0, np.float64)
    cp = np.asarray(c_plus, np.float64)
    if mode == "parabola":
        den = 2.0 * (cm - 2.0 * c0 + cp)
    else:
        den = 2.0 * (np.maximum(cm, cp) - c0)
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(den > 0, (cm - cp) / np.where(den > 0, den, 1.0), 0.0)
    return np.clip(off, -0.5, 0.5)


def right_disparity_from_cost(cost, min_disparity: int = 0) -> np.ndarray:
    """Right-referenced integer disparity from a left cost volume (no second matching pass).

    ``d_right(x_r) = argmin_d cost[y, x_r + d, d - min_disparity]`` over the ``d`` with
    ``0 <= x_r + d <= W - 1``; ties go to the smallest ``d``.

    Parameters
    ----------
    cost : (H, W, D) integer or float array
        Left-referenced cost volume: ``cost[y, x, k]`` is the cost (lower is better) of
        matching left pixel ``x`` with right pixel ``x - d``, ``d = min_disparity + k``.
    min_disparity : int
        Disparity of index 0, pixels.

    Returns
    -------
    (H, W) float32
        Right-referenced integer disparity (``x_left = x_right + d``), NaN where no ``d`` is
        possible.

    Raises
    ------
    InputError
        If ``cost`` is not a non-empty 3-D array.
    """
    cost = _check_volume(cost)
    H, W, D = cost.shape
    out = np.full((H, W), np.nan, np.float32)
    bestc = np.full((H, W), np.inf)
    for k in range(D):
        d = min_disparity + k
        xr0, xr1 = max(0, -d), min(W, W - d)
        if xr0 >= xr1:
            continue
        c = cost[:, xr0 + d : xr1 + d, k].astype(np.float64)
        better = c < bestc[:, xr0:xr1]
        bestc[:, xr0:xr1][better] = c[better]
        out[:, xr0:xr1][better] = d
    return out


def left_right_check_from_cost(cost, min_disparity: int = 0, max_diff: int = 1,
                               uniqueness_ratio: int = 0, subpixel: str = "none") -> np.ndarray:
    """Left-right check without a second matching pass (OpenCV's ``disp12MaxDiff`` way).

    The left winner ``d`` of :func:`wta_from_cost` is kept when the integer right winner of
    :func:`right_disparity_from_cost` at ``x_r = x - round_down(d)`` (before subpixel) differs
    from it by at most ``max_diff``. Same rule as ``lr_check="cost"`` of the matchers.

    Parameters
    ----------
    cost : (H, W, D) integer or float array
        Left-referenced cost volume, cost of ``d = min_disparity + k`` at index ``k`` (lower is
        better).
    min_disparity : int
        Disparity of index 0, pixels.
    max_diff : int
        Largest accepted ``|d_right(x_r) - d_left(x)|`` in pixels, an integer >= 0.
    uniqueness_ratio : int, 0..99
        Uniqueness margin in percent of :func:`wta_from_cost`; 0 turns it off.
    subpixel : {"none", "parabola", "equiangular"}
        Subpixel fit applied to the kept left disparities (the check itself uses integers).

    Returns
    -------
    (H, W) float32
        Left-referenced disparity, NaN where inconsistent, rejected or impossible.

    Raises
    ------
    InputError
        If ``cost`` is not a non-empty 3-D array, ``max_diff`` is not an integer >= 0, or
        ``uniqueness_ratio`` / ``subpixel`` are invalid (see :func:`wta_from_cost`).
    """
    cost = _check_volume(cost)
    if int(max_diff) != max_diff or max_diff < 0:
        raise InputError(f"max_diff must be an integer >= 0; got {max_diff!r}")
    d_int = wta_from_cost(cost, min_disparity, uniqueness_ratio, "none")
    disp = wta_from_cost(cost, min_disparity, uniqueness_ratio, subpixel)
    d_right = right_disparity_from_cost(cost, min_disparity)
    H, W = d_int.shape
    ys, xs = np.nonzero(np.isfinite(d_int))
    xr = xs - d_int[ys, xs].astype(np.int64)
    bad = np.abs(d_right[ys, xr] - d_int[ys, xs]) > max_diff
    out = disp.copy()
    out[ys[bad], xs[bad]] = np.nan
    return out


def remove_speckles(disp, max_size: int = 100, max_diff: float = 2.0) -> np.ndarray:
    """Invalidate small connected blobs ("speckles"), as OpenCV ``filterSpeckles`` does.

    Parameters
    ----------
    disp : (H, W) float, NaN invalid
    max_size : int
        Components of at most this many pixels are set to NaN.
    max_diff : float
        4-neighbours whose disparities differ by at most this much are connected, pixels.

    Returns
    -------
    (H, W) float32
        Copy of ``disp`` with the pixels of every 4-connected component of at most
        ``max_size`` valid pixels set to NaN (non-finite pixels count as invalid).

    Raises
    ------
    InputError
        If ``disp`` is not a non-empty 2-D float array, or ``max_size`` or ``max_diff`` is
        negative.
    """
    d = _check_disp(disp)
    if int(max_size) < 0 or not max_diff >= 0:
        raise InputError(f"max_size and max_diff must be >= 0; got {max_size} and {max_diff}")
    from stereoslam.stereo._post_kernels import speckle_kernel

    out = d.copy()
    speckle_kernel(d, int(max_size), np.float32(max_diff), out)
    return out


def fill_holes_background(disp) -> np.ndarray:
    """Fill invalid pixels favouring the background.

    Along each row, every run of NaN pixels takes the smaller (farther) of the two valid
    disparities at its ends, or the one that exists at the image border. Occlusions lie beside
    the background, so the smaller neighbour is the usual right answer. Rows without any valid
    pixel stay NaN.

    Parameters
    ----------
    disp : (H, W) float, NaN invalid
        Left-referenced disparity in pixels.

    Returns
    -------
    (H, W) float32
        ``disp`` with its NaN runs filled; rows without any valid pixel stay NaN.

    Raises
    ------
    InputError
        If ``disp`` is not a non-empty 2-D float array.
    """
    d = _check_disp(disp)
    from stereoslam.stereo._post_kernels import fill_background_kernel

    out = np.empty_like(d)
    fill_background_kernel(d, out)
    return out


def median_filter_disparity(disp, size: int = 3) -> np.ndarray:
    """NaN-aware median filter over a ``size x size`` window (clipped at the borders).

    Valid pixels take the median of the valid values of their window (the lower middle one for
    an even count); invalid pixels stay NaN.

    Parameters
    ----------
    disp : (H, W) float array
        Disparity in pixels, NaN invalid.
    size : int
        Window side in pixels, odd and >= 1; 1 returns a copy.

    Returns
    -------
    (H, W) float32
        Filtered disparity.

    Raises
    ------
    InputError
        If ``disp`` is not a non-empty 2-D float array or ``size`` is not odd and >= 1.
    """
    d = _check_disp(disp)
    if int(size) < 1 or int(size) % 2 == 0:
        raise InputError(f"median size must be odd and >= 1; got {size}")
    if size == 1:
        return d.copy()
    from stereoslam.stereo._median5_kernels import median5_kernel
    from stereoslam.stereo._post_kernels import median3_kernel, median_kernel

    out = np.empty_like(d)
    if size == 3:
        median3_kernel(d, out)
    elif size == 5:  # the same results by a sorting network (see _median5_kernels)
        median5_kernel(d, out)
    else:
        median_kernel(d, int(size) // 2, out)
    return out

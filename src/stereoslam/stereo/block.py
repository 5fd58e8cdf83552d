"""Block matching with winner-take-all: SAD and census-Hamming.

SAD is the dense matcher of Kalomiros and Lygouras's FPGA stereo sensor and of "Real-Time
3D Environment Perception"; census + Hamming that of "Stereo Calculation of Significant
Points Using a FPGA", after Zabih and Woodfill (1994). See :mod:`stereoslam.stereo` for the
papers' full references.

Also exposes the integer cost volumes from images: :func:`sad_cost_volume` and
:func:`census_cost_volume` (window-summed), and the pixel-wise :func:`census_pixel_cost`,
:func:`bt_pixel_cost`.

Cost volumes are ``(H, W, D)`` with ``D = max_disparity - min_disparity`` and index ``k`` for
``d = min_disparity + k``; window sums replicate the image border (see
:mod:`._block_kernels` for the exact definition).
"""

from __future__ import annotations

import numpy as np

from stereoslam.stereo._common import SUBPIX_CODE, check_pair_range, num_threads
from stereoslam.stereo.configs import CensusConfig, PostConfig, SADConfig

__all__ = [
    "sad_cost_volume",
    "census_cost_volume",
    "census_pixel_cost",
    "bt_pixel_cost",
    "xsobel_prefilter",
]


def xsobel_prefilter(img: np.ndarray, cap: int = 31) -> np.ndarray:
    """OpenCV StereoBM's XSOBEL pre-filter: horizontal 3x3 Sobel clipped to ``[-cap, cap]``
    and shifted by ``cap``.

    Parameters
    ----------
    img : (H, W) uint8
    cap : int

    Returns
    -------
    (H, W) uint8
        Values in ``0..2*cap``.
    """
    import cv2

    g = cv2.Sobel(img, cv2.CV_16S, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
    return (np.clip(g, -cap, cap) + cap).astype(np.uint8)


def _run_block(L, R, mode, dmin, D, window, post: PostConfig, store: bool, vol_dtype=np.int32):
    from stereoslam.stereo._block_kernels import block_match_kernel

    H, W = L.shape
    r = window // 2
    disp = np.empty((H, W), np.float32)
    vol = np.empty((H, W, D) if store else (1, 1, 1), vol_dtype)
    lr = int(np.floor(post.lr_max_diff)) if post.lr_check == "cost" else -1
    nchunks = min(H, num_threads())
    # window sums must fit the scratch type: uint16 keeps twice as many SIMD lanes
    max_pix = 255 if mode == 0 else 64
    acc = np.uint16 if window * window * max_pix <= np.iinfo(np.uint16).max else np.int32
    colsums = np.empty((nchunks, W, D), acc)
    aggs = np.empty((nchunks, W, D), acc)
    block_match_kernel(L, R, mode, dmin, D, r, r, int(post.uniqueness_ratio),
                       SUBPIX_CODE[post.subpixel], lr, colsums, aggs, disp, vol, store)
    return disp, (vol if store else None)


def _sad_dtype(window: int):
    return np.uint16 if window * window * 255 <= np.iinfo(np.uint16).max else np.uint32


def sad_cost_volume(left, right, min_disparity: int = 0, max_disparity: int = 64, window: int = 5,
                    *, scale=None) -> np.ndarray:
    """Integer SAD cost volume over a square window.

    Parameters
    ----------
    left, right : (H, W) uint8 (RGB is converted to grey)
    min_disparity, max_disparity : int
        Half-open range ``[min, max)``.
    window : int
        Odd window side.

    Returns
    -------
    (H, W, D) uint16 (uint32 when ``window**2 * 255`` exceeds 65535)
        ``C[y, x, k] = sum |L - R|`` at ``d = min_disparity + k``.
    """
    L, R, dmin, dmax = check_pair_range(left, right, min_disparity, max_disparity, scale)
    cfg = SADConfig(window=window)
    _, vol = _run_block(L, R, 0, dmin, dmax - dmin, cfg.window, cfg, True, _sad_dtype(cfg.window))
    return vol


def census_cost_volume(left, right, min_disparity: int = 0, max_disparity: int = 64,
                       census_window=(9, 7), window: int = 5, *, scale=None) -> np.ndarray:
    """Census-Hamming cost volume summed over a square window.

    Not to be confused with :func:`census_pixel_cost` (one code per pixel, no window sum).

    Parameters
    ----------
    left, right : (H, W) uint8 (RGB is converted to grey)
        Rectified pair, census-transformed with the image border replicated.
    min_disparity, max_disparity : int
        Half-open range ``[min, max)``.
    census_window : (int, int)
        ``(width, height)`` of the census transform.
    window : int
        Odd side of the box the Hamming distances are summed over.

    Returns
    -------
    (H, W, D) uint16
        ``C[y, x, k]`` at ``d = min_disparity + k``, ``D = max_disparity - min_disparity``.
    """
    from stereoslam.features.census import census_transform

    L, R, dmin, dmax = check_pair_range(left, right, min_disparity, max_disparity, scale)
    cfg = CensusConfig(census_window=census_window, window=window)
    CL, CR = census_transform(L, cfg.census_window), census_transform(R, cfg.census_window)
    _, vol = _run_block(CL, CR, 1, dmin, dmax - dmin, cfg.window, cfg, True, np.uint16)
    return vol


def census_pixel_cost(left, right, min_disparity: int = 0, max_disparity: int = 64,
                      census_window=(9, 7), *, scale=None) -> np.ndarray:
    """Pixel-wise census-Hamming cost volume (no window sum).

    Parameters
    ----------
    left, right : (H, W) uint8 (RGB is converted to grey)
    min_disparity, max_disparity : int
        Half-open range ``[min, max)``.
    census_window : (int, int)
        ``(width, height)`` of the census transform, odd; its ``w·h - 1`` bits bound the costs.

    Returns
    -------
    (H, W, D) uint8
        Hamming distances; impossible disparities (``x - d`` outside the image) get the number
        of census bits (the largest distance).
    """
    from stereoslam.features.census import census_bits, census_transform

    L, R, dmin, dmax = check_pair_range(left, right, min_disparity, max_disparity, scale)
    return _census_pixel_cost(L, R, dmin, dmax - dmin, census_window, census_bits(census_window),
                              census_transform)


def _census_pixel_cost(L, R, dmin, D, census_window, nbits, census_transform):
    from stereoslam.stereo._block_kernels import pixel_cost_volume_kernel

    CL, CR = census_transform(L, census_window), census_transform(R, census_window)
    vol = np.empty(L.shape + (D,), np.uint8)
    pixel_cost_volume_kernel(CL, CR, 1, dmin, D, np.uint8(nbits), vol)
    return vol


def bt_pixel_cost(left, right, min_disparity: int = 0, max_disparity: int = 64, *,
                  invalid_cost: int = 255, scale=None) -> np.ndarray:
    """Birchfield-Tomasi sampling-insensitive dissimilarity, (H, W, D) uint8.

    ``d(x, x_r) = min(dbar(x, x_r), dbar'(x_r, x))`` with ``dbar(x, x_r) = max(0, I_L(x) - I_max,
    I_min - I_L(x))``, ``I_min/max`` the extremes of ``I_R(x_r)`` and its half-pixel
    interpolants ``(I_R(x_r) + I_R(x_r +- 1)) / 2`` (the border pixel repeats), and ``dbar'``
    symmetric. Computed exactly on doubled intensities and halved with floor division.

    Parameters
    ----------
    left, right : (H, W) uint8 (RGB is converted to grey)
        Rectified pair; each is interpolated at half pixels for the other's ``dbar``.
    min_disparity, max_disparity : int
        Half-open range ``[min, max)``.
    invalid_cost : int
        Cost of impossible disparities (``x - d`` outside the image).

    Returns
    -------
    (H, W, D) uint8
    """
    L, R, dmin, dmax = check_pair_range(left, right, min_disparity, max_disparity, scale)
    return _bt_pixel_cost(L, R, dmin, dmax - dmin, invalid_cost)


def _bt_pixel_cost(L, R, dmin, D, invalid_cost=255):
    from stereoslam.stereo._block_kernels import bt_cost_volume_kernel

    vol = np.empty(L.shape + (D,), np.uint8)
    bt_cost_volume_kernel(L, R, dmin, D, np.uint8(invalid_cost), vol)
    return vol


def _match_sad(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: SADConfig) -> np.ndarray:
    """SAD block matching on validated uint8 images (see :func:`compute_disparity`)."""
    if cfg.prefilter == "xsobel":
        L, R = xsobel_prefilter(L, cfg.prefilter_cap), xsobel_prefilter(R, cfg.prefilter_cap)
    disp, _ = _run_block(L, R, 0, dmin, dmax - dmin, cfg.window, cfg, False)
    return disp


def _match_census(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: CensusConfig) -> np.ndarray:
    """Census block matching on validated uint8 images (see :func:`compute_disparity`)."""
    from stereoslam.features.census import census_transform

    CL, CR = census_transform(L, cfg.census_window), census_transform(R, cfg.census_window)
    disp, _ = _run_block(CL, CR, 1, dmin, dmax - dmin, cfg.window, cfg, False)
    return disp

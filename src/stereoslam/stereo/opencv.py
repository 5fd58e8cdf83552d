"""Adapters of OpenCV's StereoBM and StereoSGBM behind :func:`compute_disparity` (the peers).

OpenCV needs ``numDisparities`` to be a multiple of 16: the adapter asks for the next multiple
and invalidates disparities ``>= max_disparity``. Its fixed-point output (1/16 px, invalid
``< minDisparity``) becomes float32 pixels with NaN.

OpenCV's own preconditions are met before it is called, never left to it: ``StereoSGBM``'s 3-way
mode does not check that the image is wider than the searched range and crashes the process
(a 3x3 pair with ``[-2, 2)``), its other modes raise ``cv2.error``, and ``StereoBM`` raises for a
block not smaller than the image. Images narrower than the range are padded on the right
(:func:`_pad`); an image not larger than ``StereoBM``'s block is refused with ``InputError``.
"""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError
from stereoslam.stereo.configs import OpenCVBMConfig, OpenCVSGBMConfig

__all__ = ["SGBM_MODES"]

SGBM_MODES = {"sgbm": "STEREO_SGBM_MODE_SGBM", "hh": "STEREO_SGBM_MODE_HH",
              "3way": "STEREO_SGBM_MODE_SGBM_3WAY", "hh4": "STEREO_SGBM_MODE_HH4"}


def _num16(dmin, dmax):
    n = dmax - dmin
    return ((n + 15) // 16) * 16


def _to_float(raw: np.ndarray, dmin: int, dmax: int) -> np.ndarray:
    disp = raw.astype(np.float32) / 16.0
    disp[(raw < dmin * 16) | (disp >= dmax)] = np.nan
    return disp


def _pad(L, R, n16, dmin, block_size):
    """Pad on the right (edge values) to the width OpenCV needs for ``[dmin, dmin + n16)``.

    OpenCV matches the columns ``max(dmin + n16, 0) <= x < W + min(dmin, 0)`` (none when the image
    is narrower: ``StereoSGBM``'s 3-way mode then crashes), ``StereoSGBM`` raises unless more than
    half a block lies beyond ``dmin + n16``, and ``StereoBM`` returns out-of-range values unless a
    whole block does (found by a sweep of sizes, ranges, blocks and modes). Returns ``(L, R, W)``
    with ``W`` the original width.
    """
    W = L.shape[1]
    need = max(dmin + n16, 0) - min(dmin, 0) + block_size
    if W >= need:
        return L, R, W
    pad = need - W
    return (np.pad(L, ((0, 0), (0, pad)), mode="edge"), np.pad(R, ((0, 0), (0, pad)), mode="edge"), W)


def _match_opencv_bm(L, R, dmin: int, dmax: int, cfg: OpenCVBMConfig) -> np.ndarray:
    """``cv2.StereoBM`` through the common interface (grey uint8 input)."""
    import cv2

    H, W = L.shape
    if cfg.block_size >= min(H, W):
        raise InputError(f"method 'opencv-bm' needs images larger than block_size={cfg.block_size} in both "
                         f"directions; got {W}x{H} (use a smaller block_size or another method)")
    n16 = _num16(dmin, dmax)
    bm = cv2.StereoBM_create(numDisparities=n16, blockSize=cfg.block_size)
    bm.setMinDisparity(dmin)
    bm.setPreFilterCap(cfg.prefilter_cap)
    bm.setTextureThreshold(cfg.texture_threshold)
    bm.setUniquenessRatio(cfg.cv_uniqueness_ratio)
    bm.setSpeckleWindowSize(cfg.cv_speckle_window)
    bm.setSpeckleRange(cfg.cv_speckle_range)
    bm.setDisp12MaxDiff(cfg.disp12_max_diff)
    Lp, Rp, W = _pad(L, R, n16, dmin, cfg.block_size)
    return _to_float(bm.compute(Lp, Rp)[:, :W], dmin, dmax)


def _match_opencv_sgbm(L, R, dmin: int, dmax: int, cfg: OpenCVSGBMConfig) -> np.ndarray:
    """``cv2.StereoSGBM`` through the common interface (grey uint8 input)."""
    import cv2

    n16 = _num16(dmin, dmax)
    bs = cfg.block_size
    P1, P2 = cfg.penalties
    sg = cv2.StereoSGBM_create(
        minDisparity=dmin, numDisparities=n16, blockSize=bs, P1=P1, P2=P2,
        disp12MaxDiff=cfg.disp12_max_diff, preFilterCap=cfg.prefilter_cap,
        uniquenessRatio=cfg.cv_uniqueness_ratio, speckleWindowSize=cfg.cv_speckle_window,
        speckleRange=cfg.cv_speckle_range, mode=getattr(cv2, SGBM_MODES[cfg.mode]),
    )
    Lp, Rp, W = _pad(L, R, n16, dmin, bs)
    return _to_float(sg.compute(Lp, Rp)[:, :W], dmin, dmax)

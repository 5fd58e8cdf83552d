"""Adapters of OpenCV's StereoBM and StereoSGBM behind :func:`compute_disparity` (the peers).

OpenCV needs ``numDisparities`` to be a multiple of 16: the adapter asks for the next multiple
and invalidates disparities ``>= max_disparity``. Its fixed-point output (1/16 px, invalid
``< minDisparity``) becomes float32 pixels with NaN.
"""

from __future__ import annotations

import numpy as np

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


def _pad(L, R, n16, dmin):
    """OpenCV refuses images narrower than the search range: pad on the right if needed."""
    W = L.shape[1]
    need = dmin + n16 + 1
    if W >= need:
        return L, R, W
    pad = need - W
    return (np.pad(L, ((0, 0), (0, pad)), mode="edge"), np.pad(R, ((0, 0), (0, pad)), mode="edge"), W)


def _match_opencv_bm(L, R, dmin: int, dmax: int, cfg: OpenCVBMConfig) -> np.ndarray:
    """``cv2.StereoBM`` through the common interface (grey uint8 input)."""
    import cv2

    n16 = _num16(dmin, dmax)
    bm = cv2.StereoBM_create(numDisparities=n16, blockSize=cfg.block_size)
    bm.setMinDisparity(dmin)
    bm.setPreFilterCap(cfg.prefilter_cap)
    bm.setTextureThreshold(cfg.texture_threshold)
    bm.setUniquenessRatio(cfg.cv_uniqueness_ratio)
    bm.setSpeckleWindowSize(cfg.cv_speckle_window)
    bm.setSpeckleRange(cfg.cv_speckle_range)
    bm.setDisp12MaxDiff(cfg.disp12_max_diff)
    Lp, Rp, W = _pad(L, R, n16, dmin)
    return _to_float(bm.compute(Lp, Rp)[:, :W], dmin, dmax)


def _match_opencv_sgbm(L, R, dmin: int, dmax: int, cfg: OpenCVSGBMConfig) -> np.ndarray:
    """``cv2.StereoSGBM`` through the common interface (grey uint8 input)."""
    import cv2

    n16 = _num16(dmin, dmax)
    bs = cfg.block_size
    P1 = cfg.P1 if cfg.P1 is not None else 8 * bs * bs
    P2 = cfg.P2 if cfg.P2 is not None else 32 * bs * bs
    sg = cv2.StereoSGBM_create(
        minDisparity=dmin, numDisparities=n16, blockSize=bs, P1=P1, P2=P2,
        disp12MaxDiff=cfg.disp12_max_diff, preFilterCap=cfg.prefilter_cap,
        uniquenessRatio=cfg.cv_uniqueness_ratio, speckleWindowSize=cfg.cv_speckle_window,
        speckleRange=cfg.cv_speckle_range, mode=getattr(cv2, SGBM_MODES[cfg.mode]),
    )
    Lp, Rp, W = _pad(L, R, n16, dmin)
    return _to_float(sg.compute(Lp, Rp)[:, :W], dmin, dmax)

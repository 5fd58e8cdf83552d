"""Birchfield-Tomasi pixel-to-pixel stereo: DP with occlusion penalty and match reward, on the
sampling-insensitive dissimilarity, then the paper's propagation of reliable disparities.

See :mod:`._btdp_kernels` for the exact cost, transitions, tie rule and the postprocessing.
Defaults (kappa_occ = 25, kappa_r = 5, jumps only where the 3-pixel intensity variation is >= 5,
reliable vertical runs >= 15) are the paper's and OpenCV's legacy implementation's.

References
----------
.. [1] S. Birchfield and C. Tomasi, "Depth discontinuities by pixel-to-pixel stereo", ICCV 1998;
   International Journal of Computer Vision 35(3), 1999.
.. [2] S. Birchfield and C. Tomasi, "A pixel dissimilarity measure that is insensitive to image
   sampling", IEEE Trans. Pattern Analysis and Machine Intelligence 20(4), 1998.
.. [3] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots" (uses it
   as its depth method).
"""

from __future__ import annotations

import numpy as np

from stereoslam.stereo._common import check_method_inputs
from stereoslam.stereo.configs import BTConfig

__all__ = ["bt_scanline_dp", "bt_postprocess"]


def _crop(L, R, dmin):
    W = L.shape[1]
    if dmin >= 0:
        return L[:, dmin:], R[:, : W - dmin], dmin
    return L[:, : W + dmin], R[:, -dmin:], 0


def bt_scanline_dp(left, right, min_disparity: int = 0, max_disparity: int = 64, config=None, *,
                   scale=None, **params) -> np.ndarray:
    """The raw Birchfield-Tomasi DP disparity, before the propagation and post-processing.

    Parameters
    ----------
    left, right : (H, W) uint8 (RGB converted to grey; other dtypes need ``scale``)
        Rectified pair.
    min_disparity, max_disparity : int
        The DP's disparity states, ``min_disparity <= d < max_disparity``.
    config : BTConfig, optional
        Only ``occlusion_penalty``, ``match_reward`` and ``edge_threshold`` act here (neither
        propagation, see :func:`bt_postprocess`, nor post-processing runs); defaults
        :class:`~stereoslam.stereo.configs.BTConfig`, ``params`` override fields.

    Returns
    -------
    (H, W) float32
        Left-referenced disparity, NaN where unmatched (occluded or outside the range).
    """
    L, R, dmin, dmax, cfg = check_method_inputs("bt", left, right, min_disparity, max_disparity, config, scale,
                                                **params)
    return _bt_scanline_dp(L, R, dmin, dmax, cfg)


def _bt_scanline_dp(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: BTConfig) -> np.ndarray:
    """The raw DP disparity (H, W) float32 (NaN: unmatched) of validated uint8 images.

    Runs the lane-parallel int16 kernel (:func:`._btdp_kernels.bt_image_fast`, a block of
    scanlines per SIMD loop) where its states provably fit int16 (:func:`._btdp_kernels.fast_path_ok`: always
    for the defaults up to 6400 px wide), else the int64 row kernel; both give identical
    results.
    """
    from stereoslam.stereo._btdp_kernels import bt_image_fast, bt_image_ref, fast_path_ok, lanes_for

    H, W = L.shape
    Lc, Rc, x0 = _crop(L, R, dmin)
    Lc, Rc = np.ascontiguousarray(Lc), np.ascontiguousarray(Rc)
    D = dmax - dmin
    N = Lc.shape[1]
    # the kernels write every pixel of their output: with dmin = 0 they fill ``out`` directly
    out = np.empty((H, W), np.float32) if N == W else np.full((H, W), np.nan, np.float32)
    sub = out if N == W else np.empty(Lc.shape, np.float32)
    kocc, kr = int(cfg.occlusion_penalty), int(cfg.match_reward)
    # int16 lane kernel where its states provably cannot overflow, else the int64 row kernel
    args = (Lc, Rc, D, np.int64(kocc), np.int64(kr), np.int32(cfg.edge_threshold))
    if fast_path_ok(N, kocc, kr):
        bt_image_fast(*args, np.int64(lanes_for(N, D)), sub)
    else:
        bt_image_ref(*args, sub)
    if dmin != 0:
        sub += np.float32(dmin)
    if sub is not out:
        out[:, x0 : x0 + N] = sub
    return out


def bt_postprocess(disp: np.ndarray, image: np.ndarray, reliable_run: int = 15,
                   propagation_edge: int = 10) -> np.ndarray:
    """Propagate reliable disparities along columns, then rows (Birchfield-Tomasi Sec. 5).

    A pixel is reliable when its vertical run of equal disparity has at least
    ``reliable_run`` pixels. Every other pixel takes the disparity of the nearest reliable run
    of its column reachable without crossing an intensity step ``>= propagation_edge`` (ties:
    the smaller disparity); then pixels still invalid get the same treatment along their row.
    """
    from stereoslam.stereo._btdp_kernels import bt_propagate

    out = np.empty_like(disp)
    bt_propagate(np.ascontiguousarray(disp, np.float32), np.ascontiguousarray(image, np.uint8),
                 int(reliable_run), int(propagation_edge), out)
    return out


def _match_bt(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: BTConfig) -> np.ndarray:
    """Birchfield-Tomasi on validated uint8 images (see :func:`stereoslam.stereo.compute_disparity`)."""
    disp = _bt_scanline_dp(L, R, dmin, dmax, cfg)
    if cfg.propagate:
        disp = bt_postprocess(disp, L, cfg.reliable_run, cfg.propagation_edge)
    return disp

"""Variable-window correlation after Shirai: the window grows until the match is unambiguous, up
to the 20 px of "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots".

No text or code of Shirai's method is stored with this project; this is the principle that paper
states, with the exact rule in :func:`._shirai_kernels.shirai_kernel`: SAD over square windows
of sides ``min_window, min_window + step, ..., max_window`` (default 5, 9, 13, 17, 21, i.e. up to
radius 10 = 20 px across the centre), accepting the first window whose best disparity is
unambiguous and whose mean absolute difference is small enough.

References
----------
.. [1] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots" (compares
   Shirai's algorithm, SAD block matching and Birchfield-Tomasi; cites Shirai for the method).
"""

from __future__ import annotations

import numpy as np

from stereoslam.stereo._common import SUBPIX_CODE, check_method_inputs
from stereoslam.stereo.configs import ShiraiConfig

__all__ = ["shirai_with_windows"]


def shirai_with_windows(left, right, min_disparity: int = 0, max_disparity: int = 64, config=None, *,
                        scale=None, **params) -> tuple[np.ndarray, np.ndarray]:
    """Shirai matching that also returns the window each pixel settled on (no post-processing).

    Parameters
    ----------
    left, right : (H, W) uint8 (RGB converted to grey; other dtypes need ``scale``)
        Rectified pair.
    min_disparity, max_disparity : int
        Half-open range ``[min_disparity, max_disparity)``, searched in full by every window size.
    config : ShiraiConfig, optional
        Window sides ``min_window, min_window + window_step, ..., max_window`` and the acceptance
        tests (``ambiguity_ratio``, ``max_mean_cost``); defaults
        :class:`~stereoslam.stereo.configs.ShiraiConfig`, ``params`` override fields.

    Returns
    -------
    disparity : (H, W) float32
        As ``compute_disparity(..., method="shirai")`` without post-processing; NaN invalid.
    window : (H, W) int32
        Side of the window used per pixel, pixels (0: no unambiguous window).
    """
    L, R, dmin, dmax, cfg = check_method_inputs("shirai", left, right, min_disparity, max_disparity, config,
                                                scale, **params)
    return _shirai_with_windows(L, R, dmin, dmax, cfg)


def _shirai_with_windows(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: ShiraiConfig):
    """Disparity (H, W) float32 and the window side used per pixel (H, W) int32 (0: none) of
    validated uint8 images."""
    from stereoslam.stereo._shirai_kernels import integral_volume, shirai_kernel

    H, W = L.shape
    D = dmax - dmin
    # int32 holds every window sum while H * W * 255 < 2**31 (about 8 Mpixel)
    dtype = np.int32 if H * W * 255 < 2**31 else np.int64
    II = np.empty((H + 1, W + 1, D), dtype)
    integral_volume(L, R, dmin, D, II)
    radii = np.arange(cfg.min_window // 2, cfg.max_window // 2 + 1, cfg.window_step // 2, dtype=np.int64)
    disp = np.empty((H, W), np.float32)
    used = np.empty((H, W), np.int32)
    shirai_kernel(II, dmin, radii, float(cfg.ambiguity_ratio), float(cfg.max_mean_cost),
                  SUBPIX_CODE[cfg.subpixel], disp, used)
    return disp, np.where(used >= 0, 2 * used + 1, 0).astype(np.int32)


def _match_shirai(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: ShiraiConfig) -> np.ndarray:
    """Shirai matching on validated uint8 images (see :func:`stereoslam.stereo.compute_disparity`)."""
    return _shirai_with_windows(L, R, dmin, dmax, cfg)[0]

"""Shi-Tomasi "good features to track" (the point selection of "Stereo Calculation of Significant
Points Using a FPGA").

That paper (sec. 3): ``G = sum_W [[gx^2, gx gy], [gx gy, gy^2]]`` over a window ``W`` centred on
``p``; ``p`` is a good feature when ``min(lambda_1, lambda_2) > lambda``. Selection follows
``cv2.goodFeaturesToTrack`` so users can switch: threshold at ``quality_level * max(lambda_min)``
(or an absolute ``lambda``), keep 3x3 local maxima (``val == dilate(val)``, image frame of
1 pixel excluded), sort strongest first (ties: later raster position first), greedily drop points
closer than ``min_distance`` to a kept one, stop at ``max_corners``. With the defaults
(Sobel 3x3, 3x3 box, OpenCV scaling) the minimum-eigenvalue map equals
``cv2.cornerMinEigenVal(img, 3, 3)`` and the corner list equals ``cv2.goodFeaturesToTrack``'s.

References
----------
.. [1] J. Shi and C. Tomasi, "Good features to track", CVPR 1994.
.. [2] "Stereo Calculation of Significant Points Using a FPGA".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import KERNEL_INT_MAX, as_gray_u8, check_bool, check_float, check_int
from stereoslam.features import _kernels, _tensor
from stereoslam.features.nms import (
    nonmax_suppression_3x3,
    refine_subpixel,
    select_min_distance,
    sort_strongest_first,
)
from stereoslam.features.types import Features


@dataclass(frozen=True)
class ShiTomasiConfig:
    """Parameters of :func:`detect_shi_tomasi`.

    Attributes
    ----------
    quality_level : float
        In (0, 1): reject ``lambda_min < quality_level * max(lambda_min)``.
    min_distance : float
        Minimum Euclidean spacing of returned corners, pixels (< 1: no spacing).
    max_corners : int or None
        Default cap on the number of corners (None: no limit).
    threshold : float or None
        The significant-points paper's absolute ``lambda``; overrides ``quality_level`` when set.
    window : {"box", "gaussian"}
        Summation window of ``G``; "box" is Shi-Tomasi's and OpenCV's.
    window_size : int or None
        Odd side of the window (OpenCV's blockSize); None: 3 (box) or ``2 ceil(3 sigma)+1``.
    sigma : float
        Gaussian window sigma (used only with ``window="gaussian"``).
    derivative : {"sobel", "prewitt"}
        3x3 derivative masks (OpenCV's gradientSize 3 is Sobel).
    normalize : bool
        OpenCV's derivative scaling, so that values equal ``cv2.cornerMinEigenVal``.
    border : int
        Corners must lie at least this far inside (OpenCV: 1).
    subpixel : bool
        Refine with a per-axis parabola through ``lambda_min``.
    """

    quality_level: float = 0.01
    min_distance: float = 10.0
    max_corners: int | None = None
    threshold: float | None = None
    window: str = "box"
    window_size: int | None = 3
    sigma: float = 1.0
    derivative: str = "sobel"
    normalize: bool = True
    border: int = 1
    subpixel: bool = False

    def __post_init__(self):
        check_float("quality_level", self.quality_level, 0, 1, lo_open=True, hi_open=True)
        check_float("min_distance", self.min_distance, 0)
        if self.max_corners is not None:
            check_int("max_corners", self.max_corners, 0, KERNEL_INT_MAX)
        if self.threshold is not None:
            check_float("threshold", self.threshold, 0)
        _tensor.check_tensor_fields(self)
        check_int("border", self.border, 1, KERNEL_INT_MAX)
        check_bool("normalize", self.normalize)
        check_bool("subpixel", self.subpixel)


def min_eigenvalue_map(image, config: ShiTomasiConfig | None = None) -> np.ndarray:
    """Smaller eigenvalue of the structure tensor ``G`` at every pixel.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8
        Grey, or RGB as scikit-image (converted to grey with ITU-R 601 weights, as at every image
        door); convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``.
    config : ShiTomasiConfig, optional

    Returns
    -------
    (H, W) float32
        ``lambda_min = (A + B)/2 - sqrt(((A - B)/2)^2 + C^2)`` (>= 0 up to rounding).
    """
    cfg = config or ShiTomasiConfig()
    img = as_gray_u8(image, "image")
    return _tensor.response(img, cfg, _kernels.RESPONSE_MIN_EIG)


def detect_shi_tomasi(image, config: ShiTomasiConfig | None = None, max_corners: int | None = None) -> Features:
    """Shi-Tomasi corners, selected exactly as ``cv2.goodFeaturesToTrack`` does.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8
        Grey, or RGB as scikit-image (converted to grey with ITU-R 601 weights, as at every image
        door); convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``.
    config : ShiTomasiConfig, optional
    max_corners : int or None
        Overrides ``config.max_corners`` when given (0 or None: no limit).

    Returns
    -------
    Features
        Strongest first; ``score`` = ``lambda_min``.
    """
    cfg = config or ShiTomasiConfig()
    if max_corners is not None:
        max_corners = check_int("max_corners", max_corners, 0, KERNEL_INT_MAX)
    mc = cfg.max_corners if max_corners is None else max_corners
    eig = min_eigenvalue_map(image, cfg)
    h, w = eig.shape
    if 2 * cfg.border >= min(h, w):
        return Features.empty("shi-tomasi")
    if cfg.threshold is not None:
        thr = float(cfg.threshold)
    else:
        peak = float(eig.max())
        if not peak > 0:
            return Features.empty("shi-tomasi")
        thr = float(np.float32(cfg.quality_level * peak))
    uv, vals = nonmax_suppression_3x3(eig, thr, border=cfg.border, strict_ties=False)
    order = sort_strongest_first(uv, vals, w)
    uv, vals = uv[order], vals[order]
    keep = select_min_distance(uv, cfg.min_distance, mc, (w, h))
    uv, vals = uv[keep], vals[keep]
    if cfg.subpixel:
        uv = refine_subpixel(eig, uv)
    return Features(uv=uv, score=vals, detector="shi-tomasi")

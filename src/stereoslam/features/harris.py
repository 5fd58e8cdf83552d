"""Harris-Stephens corners as "ChipVision2" implements them.

Steps ("ChipVision2", sec. 3.8): derivatives ``X = I * [-1 0 1; -1 0 1; -1 0 1]`` and
``Y = I * [-1 -1 -1; 0 0 0; 1 1 1]`` (eqs. 6-7, integer), products ``A = X^2 (x) w``,
``B = Y^2 (x) w``, ``C = XY (x) w`` with the circular Gaussian window
``w(u, v) = exp(-(u^2 + v^2) / 2 sigma^2)`` (eq. 8, here normalised to sum 1), corner strength
``R = A B - C^2 - k (A + B)^2`` (Harris and Stephens 1988), an "experimental threshold" and a
3x3 non-maximum filter that keeps the strongest corner of each 3x3 neighbourhood.

The paper gives no sigma, k or threshold; the defaults (sigma 1, 7x7 window, k = 0.04, threshold
1 % of the image's maximum response) are the common Harris-Stephens values. With
``derivative="sobel", window="box", normalize=True`` the response map equals
``cv2.cornerHarris(img, window_size, 3, k)``.

References
----------
.. [1] C. Harris and M. Stephens, "A combined corner and edge detector", Alvey Vision
   Conference 1988.
.. [2] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware",
   section 3.8: the integer derivatives, Gaussian window and 3x3 non-maximum filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stereoslam._validate import KERNEL_INT_MAX, as_gray_u8, check_bool, check_float, check_int
from stereoslam.features import _kernels, _tensor
from stereoslam.features.nms import nonmax_suppression_3x3, refine_subpixel, select_min_distance
from stereoslam.features.types import Features


@dataclass(frozen=True)
class HarrisConfig:
    """Parameters of :func:`detect_harris` (defaults: ChipVision2's method, common Harris values).

    Attributes
    ----------
    k : float
        Harris' trace weight, in (0, 0.25).
    sigma : float
        Gaussian window standard deviation, pixels.
    window : {"gaussian", "box"}
        ChipVision2 uses the Gaussian; "box" sums a ``window_size`` square as OpenCV does.
    window_size : int or None
        Odd window side; None: ``2 ceil(3 sigma) + 1`` (Gaussian) or 3 (box).
    derivative : {"prewitt", "sobel"}
        3x3 derivative masks; "prewitt" is ChipVision2's eq. 6-7.
    normalize : bool
        Scale derivatives as OpenCV does (``1 / (side * 255 * box size)``); False keeps raw
        integer gradients (the hardware path).
    threshold : float or None
        Absolute response threshold; None: ``quality_level * max(R)``.
    quality_level : float
        Relative threshold in (0, 1) used when ``threshold`` is None.
    min_distance : float
        Extra greedy spacing in pixels after the 3x3 filter (0: off, the paper's behaviour).
    border : int or None
        Corners must lie this far inside the image; None: 1 + window radius.
    subpixel : bool
        Refine positions with a per-axis parabola through ``R``.
    """

    k: float = 0.04
    sigma: float = 1.0
    window: str = "gaussian"
    window_size: int | None = None
    derivative: str = "prewitt"
    normalize: bool = False
    threshold: float | None = None
    quality_level: float = 0.01
    min_distance: float = 0.0
    border: int | None = None
    subpixel: bool = False

    def __post_init__(self):
        check_float("k", self.k, 0, 0.25, lo_open=True, hi_open=True)
        _tensor.check_tensor_fields(self)
        if self.threshold is not None:
            check_float("threshold", self.threshold)
        check_float("quality_level", self.quality_level, 0, 1, lo_open=True, hi_open=True)
        check_float("min_distance", self.min_distance, 0)
        if self.border is not None:
            check_int("border", self.border, 1, KERNEL_INT_MAX)
        check_bool("normalize", self.normalize)
        check_bool("subpixel", self.subpixel)


def harris_response(image, config: HarrisConfig | None = None) -> np.ndarray:
    """Harris-Stephens corner strength map.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8
        Grey, or RGB as scikit-image (converted to grey with ITU-R 601 weights, as at every image
        door); convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``.
    config : HarrisConfig, optional

    Returns
    -------
    (H, W) float32
        ``R = A B - C^2 - k (A + B)^2``; with the raw-integer default the unit is
        (grey levels x Prewitt gain)^4.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.zeros((32, 32), np.uint8); img[10:, 10:] = 200
    >>> R = harris_response(img)
    >>> np.unravel_index(np.argmax(R), R.shape)[0] in (9, 10)
    True
    """
    cfg = config or HarrisConfig()
    img = as_gray_u8(image, "image")
    return _tensor.response(img, cfg, _kernels.RESPONSE_HARRIS, cfg.k)


def _threshold_of(resp: np.ndarray, threshold, quality_level) -> float:
    if threshold is not None:
        return float(threshold)
    peak = float(resp.max())
    return quality_level * peak if peak > 0 else math.inf


def detect_harris(image, config: HarrisConfig | None = None, max_corners: int | None = None) -> Features:
    """Harris-Stephens corners with threshold and 3x3 non-maximum filter (ChipVision2).

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8
        Grey, or RGB as scikit-image (converted to grey with ITU-R 601 weights, as at every image
        door); convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``.
    config : HarrisConfig, optional
    max_corners : int or None
        Keep at most this many (strongest); None: all.

    Returns
    -------
    Features
        Sorted by descending response (``score`` = R at the integer maximum).
    """
    cfg = config or HarrisConfig()
    if max_corners is not None:
        max_corners = check_int("max_corners", max_corners, 0, KERNEL_INT_MAX)
    resp = harris_response(image, cfg)
    h, w = resp.shape
    border = cfg.border if cfg.border is not None else 1 + _tensor.window_radius(cfg)
    thr = _threshold_of(resp, cfg.threshold, cfg.quality_level)
    if not math.isfinite(thr) or 2 * border >= min(h, w):
        return Features.empty("harris")
    uv, vals = nonmax_suppression_3x3(resp, thr, border=border, strict_ties=True)
    order = np.lexsort((np.arange(len(vals)), -vals.astype(np.float64)))
    uv, vals = uv[order], vals[order]
    keep = select_min_distance(uv, cfg.min_distance, max_corners, (w, h))
    uv, vals = uv[keep], vals[keep]
    if cfg.subpixel:
        uv = refine_subpixel(resp, uv)
    return Features(uv=uv, score=vals, detector="harris")

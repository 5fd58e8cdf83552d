"""Laplacian of Gaussian edges, the setting of "Real-Time 3D Environment Perception" (sigma = 0.7,
3x3 window).

The kernel is the sampled continuous LoG
``LoG(x, y) = -(1 / (pi sigma^4)) (1 - r^2 / (2 sigma^2)) exp(-r^2 / (2 sigma^2))`` on the
``size x size`` grid, with its mean subtracted so that it sums to exactly zero (a flat image gives
no response; with 3x3 and sigma 0.7 the raw samples would not sum to zero). Edges are the
zero crossings of the response (Marr-Hildreth): a pixel is an edge when its response and that of
its right or lower neighbour have opposite signs and differ by more than ``threshold``.

References
----------
.. [1] D. Marr and E. Hildreth, "Theory of edge detection", Proc. R. Soc. Lond. B 207, 1980.
.. [2] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots".
"""

from __future__ import annotations

import math

import numpy as np

from stereoslam._validate import as_gray_u8
from stereoslam.errors import InputError
from stereoslam.imgproc import _kernels
from stereoslam.imgproc._common import border_code


def log_kernel(sigma: float = 0.7, size: int = 3) -> np.ndarray:
    """Zero-sum sampled Laplacian-of-Gaussian kernel.

    Parameters
    ----------
    sigma : float
        Gaussian standard deviation in pixels (> 0). "Real-Time 3D Environment Perception" uses 0.7.
    size : int
        Odd window size (that paper: 3).

    Returns
    -------
    (size, size) float64
        Sums to 0; the centre is negative (the response is negative on the bright side of an edge).
    """
    if not (isinstance(sigma, int | float) and math.isfinite(sigma) and sigma > 0):
        raise InputError(f"sigma must be a finite number > 0; got {sigma!r}")
    if not isinstance(size, int | np.integer) or size < 3 or size % 2 == 0:
        raise InputError(f"size must be an odd integer >= 3; got {size!r}")
    r = size // 2
    y, x = np.mgrid[-r : r + 1, -r : r + 1].astype(np.float64)
    q = (x * x + y * y) / (2.0 * sigma * sigma)
    k = -(1.0 / (math.pi * sigma**4)) * (1.0 - q) * np.exp(-q)
    return k - k.mean()


def laplacian_of_gaussian(image, sigma: float = 0.7, size: int = 3, *, border: str = "reflect101") -> np.ndarray:
    """LoG response of a grey image.

    Parameters
    ----------
    image : (H, W) uint8
    sigma, size : see :func:`log_kernel`
    border : {"reflect101", "zero"}

    Returns
    -------
    (H, W) float32
    """
    img = as_gray_u8(image, "image", allow_color=False)
    k = log_kernel(sigma, size)
    code = border_code(border)
    if size == 3:
        return _kernels.correlate3x3_f32(img, k.astype(np.float32), code)
    import cv2

    cv_border = cv2.BORDER_REFLECT_101 if code == 1 else cv2.BORDER_CONSTANT
    return cv2.filter2D(img.astype(np.float32), cv2.CV_32F, k.astype(np.float32), borderType=cv_border)


def log_edges(image, sigma: float = 0.7, size: int = 3, threshold: float = 8.0) -> np.ndarray:
    """Zero crossings of the LoG response.

    Parameters
    ----------
    image : (H, W) uint8
    sigma, size : see :func:`log_kernel`
    threshold : float
        Minimum ``|r(p) - r(q)|`` across a sign change between ``p`` and its right or lower
        neighbour ``q`` (response units: grey levels per pixel^2).

    Returns
    -------
    (H, W) bool
        True at ``p`` for each crossing found between ``p`` and ``q``.
    """
    if not (math.isfinite(threshold) and threshold >= 0):
        raise InputError(f"threshold must be a finite number >= 0; got {threshold}")
    r = laplacian_of_gaussian(image, sigma, size)
    out = np.zeros(r.shape, dtype=bool)
    a, b = r[:, :-1], r[:, 1:]
    out[:, :-1] |= (np.sign(a) * np.sign(b) < 0) & (np.abs(a - b) > threshold)
    a, b = r[:-1, :], r[1:, :]
    out[:-1, :] |= (np.sign(a) * np.sign(b) < 0) & (np.abs(a - b) > threshold)
    return out

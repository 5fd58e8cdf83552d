"""Gaussian smoothing (the "image enhancement" of "Real-Time 3D Environment Perception") and the
sampled Gaussian kernel.

References
----------
.. [1] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots".
.. [2] "ChipVision2 - A Stereo Vision System for Robots Based on Reconfigurable Hardware"
   (eq. 8, the Gaussian window of its Harris detector).
"""

from __future__ import annotations

import math

import numpy as np

from stereoslam.errors import InputError
from stereoslam.imgproc import _kernels


def _check_sigma_size(sigma: float, size: int | None) -> int:
    if not (isinstance(sigma, int | float) and math.isfinite(sigma) and sigma > 0):
        raise InputError(f"sigma must be a finite number > 0; got {sigma!r}")
    if size is None:
        size = 2 * math.ceil(3.0 * sigma) + 1
    if not isinstance(size, int | np.integer) or size < 1 or size % 2 == 0:
        raise InputError(f"kernel size must be a positive odd integer; got {size!r}")
    return int(size)


def gaussian_kernel1d(sigma: float, size: int | None = None) -> np.ndarray:
    """Normalised sampled 1-D Gaussian ``exp(-x^2 / (2 sigma^2))``, ``x = -r..r``.

    Parameters
    ----------
    sigma : float
        Standard deviation in pixels, > 0.
    size : int, optional
        Odd length ``2 r + 1``; default ``2 ceil(3 sigma) + 1``.

    Returns
    -------
    (size,) float64
        Sums to 1; equals ``cv2.getGaussianKernel(size, sigma)`` for ``size > 7`` (OpenCV uses
        fixed tables for sizes <= 7 when sigma <= 0 only).
    """
    size = _check_sigma_size(sigma, size)
    r = size // 2
    x = np.arange(-r, r + 1, dtype=np.float64)
    k = np.exp(-(x * x) / (2.0 * sigma * sigma))
    return k / k.sum()


def gaussian_kernel2d(sigma: float, size: int | None = None) -> np.ndarray:
    """Outer product of :func:`gaussian_kernel1d` with itself: the circular Gaussian window
    ``w(u, v) = exp(-(u^2 + v^2) / (2 sigma^2))`` of ChipVision2's eq. 8, normalised to sum 1.

    Parameters
    ----------
    sigma : float
        Standard deviation in pixels, finite and > 0 (a Python ``int`` or ``float``).
    size : int, optional
        Odd side length ``2 r + 1`` >= 1; default ``2 ceil(3 sigma) + 1``.

    Returns
    -------
    (size, size) float64
        ``k[v + r, u + r] = w(u, v)`` for ``u, v = -r..r``; symmetric, sums to 1 (to float64
        rounding).

    Raises
    ------
    InputError
        If ``sigma`` is not a finite number > 0 or ``size`` is not a positive odd integer.
    """
    k = gaussian_kernel1d(sigma, size)
    return np.outer(k, k)


def gaussian_blur(image, sigma: float, size: int | None = None) -> np.ndarray:
    """Separable Gaussian smoothing with OpenCV's BORDER_REFLECT_101.

    Parameters
    ----------
    image : (H, W) uint8 or float array
        Grey image.
    sigma : float
        Standard deviation in pixels.
    size : int, optional
        Odd kernel length; default ``2 ceil(3 sigma) + 1``.

    Returns
    -------
    (H, W) float32
        Equals ``cv2.GaussianBlur(image.astype(np.float32), (size, size), sigma)`` to float32
        rounding.
    """
    img = np.asarray(image)
    if img.ndim != 2 or img.size == 0:
        raise InputError(f"image must be a non-empty (H, W) grey array; got shape {img.shape}")
    if img.dtype.kind not in "uif":
        raise InputError(f"image must be numeric; got {img.dtype}")
    k = gaussian_kernel1d(sigma, size).astype(np.float32)
    return _kernels.separable_f32(np.ascontiguousarray(img, dtype=np.float32), k, k)

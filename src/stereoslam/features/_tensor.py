"""Shared structure-tensor plumbing of the Harris and Shi-Tomasi detectors."""

from __future__ import annotations

import numpy as np

from stereoslam._validate import check_choice, check_float, check_odd
from stereoslam.features import _kernels
from stereoslam.imgproc.gaussian import gaussian_kernel1d

DERIVATIVES = {"prewitt": 1, "sobel": 2}
WINDOWS = ("gaussian", "box")
#: largest summation window side, pixels
MAX_WINDOW = 255


def check_tensor_fields(cfg) -> None:
    """Validate ``derivative``, ``window``, ``sigma``, ``window_size`` of a config."""
    check_choice("derivative", cfg.derivative, tuple(DERIVATIVES))
    check_choice("window", cfg.window, WINDOWS)
    # the default Gaussian side 2 ceil(3 sigma) + 1 stays within the largest window
    check_float("sigma", cfg.sigma, 0, MAX_WINDOW / 6, lo_open=True)
    if cfg.window_size is not None:
        check_odd("window_size", cfg.window_size, 1, MAX_WINDOW)


def window_1d(cfg) -> np.ndarray:
    """The separable window: normalised Gaussian (``sigma``; default size ``2 ceil(3 sigma)+1``)
    or an unnormalised box of ``window_size`` ones (OpenCV's blockSize sum)."""
    if cfg.window == "box":
        size = 3 if cfg.window_size is None else cfg.window_size
        return np.ones(size, np.float32)
    return gaussian_kernel1d(cfg.sigma, cfg.window_size).astype(np.float32)


def derivative_scale(cfg) -> float:
    """1.0, or OpenCV's ``1 / (2^(ksize-1) * blockSize * 255)`` generalised: the sum of one side
    of the mask (3 Prewitt, 4 Sobel) times 255 times the box size (1 for a normalised Gaussian)."""
    if not cfg.normalize:
        return 1.0
    side = 3.0 if cfg.derivative == "prewitt" else 4.0
    n = float(len(window_1d(cfg))) if cfg.window == "box" else 1.0
    return 1.0 / (side * n * 255.0)


def response(img: np.ndarray, cfg, mode: int, k: float = 0.0) -> np.ndarray:
    import numba

    return _kernels.structure_response(
        img, DERIVATIVES[cfg.derivative], np.float32(derivative_scale(cfg)), window_1d(cfg), mode,
        float(k), numba.get_num_threads(),
    )


def window_radius(cfg) -> int:
    return len(window_1d(cfg)) // 2

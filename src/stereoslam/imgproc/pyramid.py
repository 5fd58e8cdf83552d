"""Image pyramids by 2x2 block averaging, as LSD-SLAM builds them, with their intrinsics.

Level 0 is the input; level ``l + 1`` is the mean of non-overlapping 2x2 blocks of level ``l``
(an odd last row/column is dropped), so a pixel centre ``u_{l+1}`` sits at
``u_l = 2 u_{l+1} + 0.5``. The matching pinhole intrinsics are
``f_{l+1} = f_l / 2`` and ``c_{l+1} = (c_l + 0.5) / 2 - 0.5`` (LSD-SLAM, ``Frame::initialize``).

Also here: the central-difference gradients and the 3x3 maximum of the gradient magnitude that
LSD-SLAM computes per level (``Frame::buildGradients``, ``Frame::buildMaxGradients``) and uses to
select semi-dense pixels (``max 3x3 |grad| >= minUseGrad``, default 5).
"""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError

__all__ = [
    "downsample_mean2",
    "build_pyramid",
    "pyramid_intrinsics",
    "central_gradients",
    "max_gradient_3x3",
]


def _as_image(img, name: str = "image") -> np.ndarray:
    a = np.asarray(img)
    if a.ndim != 2:
        raise InputError(f"{name} must be a (H, W) grey image; got shape {a.shape}")
    if a.dtype != np.uint8 and a.dtype.kind != "f":
        raise InputError(f"{name} must be uint8 or float; got {a.dtype}")
    if a.shape[0] < 2 or a.shape[1] < 2:
        raise InputError(f"{name} must be at least 2x2; got {a.shape}")
    return a


def downsample_mean2(img) -> np.ndarray:
    """Halve an image by averaging 2x2 blocks.

    Parameters
    ----------
    img : (H, W) uint8 or float
        Grey image, H and W >= 2.

    Returns
    -------
    (H // 2, W // 2) float32
        ``out[y, x] = mean(img[2y:2y+2, 2x:2x+2])``.
    """
    a = _as_image(img).astype(np.float32, copy=False)
    h, w = a.shape[0] // 2 * 2, a.shape[1] // 2 * 2
    a = a[:h, :w]
    out = (a[0::2, 0::2] + a[1::2, 0::2]) + (a[0::2, 1::2] + a[1::2, 1::2])
    return np.ascontiguousarray(out * np.float32(0.25))


def build_pyramid(img, levels: int = 5) -> list[np.ndarray]:
    """Image pyramid of ``levels`` float32 images, level 0 = the input.

    Parameters
    ----------
    img : (H, W) uint8 or float
        Grey image.
    levels : int
        Number of levels (LSD-SLAM uses 5). The coarsest level must be at least 2x2.

    Returns
    -------
    list of (H_l, W_l) float32
        ``H_l = H // 2**l`` and ``W_l = W // 2**l``.
    """
    a = _as_image(img)
    if not isinstance(levels, int | np.integer) or levels < 1:
        raise InputError(f"levels must be an integer >= 1; got {levels!r}")
    if (a.shape[0] >> (levels - 1)) < 2 or (a.shape[1] >> (levels - 1)) < 2:
        raise InputError(
            f"image {a.shape} is too small for {levels} pyramid levels; the coarsest must be >= 2x2"
        )
    pyr = [np.ascontiguousarray(a, dtype=np.float32)]
    for _ in range(1, levels):
        pyr.append(downsample_mean2(pyr[-1]))
    return pyr


def pyramid_intrinsics(fx: float, fy: float, cx: float, cy: float, level: int):
    """Intrinsics ``(fx, fy, cx, cy)`` of pyramid level ``level`` (pixels of that level).

    ``f_l = f / 2**l`` and ``c_l = (c + 0.5) / 2**l - 0.5``, the intrinsics that match
    :func:`build_pyramid`'s 2x2 block averaging (pixel centres at integers on every level).

    Parameters
    ----------
    fx, fy : float
        Focal lengths of level 0 in pixels, > 0.
    cx, cy : float
        Principal point ``(u, v)`` of level 0 in pixels (0-based, pixel centres at integers).
    level : int
        Pyramid level, >= 0; level 0 returns the inputs unchanged (as floats).

    Returns
    -------
    (fx_l, fy_l, cx_l, cy_l) : tuple of 4 float
        Focal lengths and principal point of level ``level``, in pixels of that level.

    Raises
    ------
    InputError
        If ``level`` is not an integer >= 0 or ``fx`` or ``fy`` is not positive.

    Examples
    --------
    >>> pyramid_intrinsics(500.0, 500.0, 319.5, 239.5, 1)
    (250.0, 250.0, 159.5, 119.5)
    """
    if not isinstance(level, int | np.integer) or level < 0:
        raise InputError(f"level must be an integer >= 0; got {level!r}")
    if fx <= 0 or fy <= 0:
        raise InputError(f"focal lengths must be positive; got fx={fx}, fy={fy}")
    s = float(2**level)
    return fx / s, fy / s, (cx + 0.5) / s - 0.5, (cy + 0.5) / s - 0.5


def central_gradients(img) -> np.ndarray:
    """Central-difference gradients ``(dx, dy)``, zero on the one-pixel border.

    Parameters
    ----------
    img : (H, W) uint8 or float

    Returns
    -------
    (H, W, 2) float32
        ``dx = (I[y, x+1] - I[y, x-1]) / 2`` and ``dy = (I[y+1, x] - I[y-1, x]) / 2``.
    """
    a = _as_image(img).astype(np.float32, copy=False)
    g = np.zeros(a.shape + (2,), np.float32)
    g[1:-1, 1:-1, 0] = 0.5 * (a[1:-1, 2:] - a[1:-1, :-2])
    g[1:-1, 1:-1, 1] = 0.5 * (a[2:, 1:-1] - a[:-2, 1:-1])
    return g


def max_gradient_3x3(img) -> np.ndarray:
    """3x3 maximum of the central-difference gradient magnitude (LSD-SLAM's ``maxGradients``).

    Parameters
    ----------
    img : (H, W) uint8 or float

    Returns
    -------
    (H, W) float32
        ``max over the 3x3 neighbourhood of sqrt(dx^2 + dy^2)``; zero on the one-pixel border.
        Pixels with a value ``>= minUseGrad`` (5 in LSD-SLAM) are the semi-dense candidates.
    """
    g = central_gradients(img)
    mag = np.sqrt(g[..., 0] ** 2 + g[..., 1] ** 2)
    out = np.zeros_like(mag)
    if mag.shape[0] < 3 or mag.shape[1] < 3:
        return out
    m = mag
    rows = np.maximum(np.maximum(m[:-2], m[1:-1]), m[2:])
    cols = np.maximum(np.maximum(rows[:, :-2], rows[:, 1:-1]), rows[:, 2:])
    out[1:-1, 1:-1] = cols
    out[0, :] = 0
    out[-1, :] = 0
    out[:, 0] = 0
    out[:, -1] = 0
    return out

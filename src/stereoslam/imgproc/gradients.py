"""3x3 integer image gradients (Prewitt, Sobel) and the edge maps built from them.

Masks, written as correlation kernels (``out[y, x] = sum k[i, j] I[y+i-1, x+j-1]``)::

    Prewitt x = [[-1, 0, 1],      Prewitt y = [[-1, -1, -1],
                 [-1, 0, 1],                   [ 0,  0,  0],
                 [-1, 0, 1]]                   [ 1,  1,  1]]

    Sobel   x = [[-1, 0, 1],      Sobel   y = [[-1, -2, -1],
                 [-2, 0, 2],                   [ 0,  0,  0],
                 [-1, 0, 1]]                   [ 1,  2,  1]]

These are ChipVision2's derivative masks (eqs. 6-7) and Kalomiros and Lygouras's Prewitt masks; they equal
OpenCV's ``cv2.Sobel(img, cv2.CV_16S, 1, 0, ksize=3)`` sign convention (x grows to the right,
y grows downwards). All arithmetic is integer: uint8 in, int16 out, bit-exact for a hardware
model. See :mod:`stereoslam.imgproc` for both papers.
"""

from __future__ import annotations

import numpy as np

from stereoslam._validate import as_gray_u8
from stereoslam.errors import InputError
from stereoslam.imgproc import _kernels
from stereoslam.imgproc._common import border_code

PREWITT_X = np.array([[-1, 0, 1], [-1, 0, 1], [-1, 0, 1]], dtype=np.int16)
PREWITT_Y = PREWITT_X.T.copy()
SOBEL_X = np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]], dtype=np.int16)
SOBEL_Y = SOBEL_X.T.copy()


def _gradient(image, center_weight: int, border: str, name: str, allow_color: bool):
    img = as_gray_u8(image, name, allow_color=allow_color)
    return _kernels.gradient3x3_u8(img, center_weight, border_code(border))


def prewitt(image, *, border: str = "zero", allow_color: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Prewitt 3x3 gradients in integer arithmetic.

    Parameters
    ----------
    image : (H, W) uint8
        Grey image. A colour image is rejected unless ``allow_color`` (then ITU-R 601 grey).
    border : {"zero", "reflect101"}
        ``"zero"``: the 1-pixel frame the 3x3 window cannot cover is 0, as a streaming
        line-buffer design gives. ``"reflect101"``: OpenCV's default border.
    allow_color : bool
        Convert an ``(H, W, 3)`` RGB image to grey instead of raising.

    Returns
    -------
    gx, gy : (H, W) int16
        ``gx`` = right column minus left column, ``gy`` = bottom row minus top row; each in
        ``[-765, 765]``.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.zeros((5, 5), np.uint8); img[:, 3:] = 10
    >>> gx, gy = prewitt(img)
    >>> int(gx[2, 2]), int(gy[2, 2])
    (30, 0)
    """
    return _gradient(image, 1, border, "image", allow_color)


def sobel(image, *, border: str = "reflect101", allow_color: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Sobel 3x3 gradients in integer arithmetic (``cv2.Sobel(..., CV_16S, ksize=3)``).

    Parameters
    ----------
    image : (H, W) uint8
        Grey image (see :func:`prewitt` for ``allow_color``).
    border : {"reflect101", "zero"}
        Border rule; the default equals OpenCV's.

    Returns
    -------
    gx, gy : (H, W) int16
        In ``[-1020, 1020]``.
    """
    return _gradient(image, 2, border, "image", allow_color)


def gradient_magnitude(gx: np.ndarray, gy: np.ndarray, norm: str = "l2") -> np.ndarray:
    """Gradient magnitude of two gradient maps.

    Parameters
    ----------
    gx, gy : (H, W) integer or float arrays
    norm : {"l2", "l1"}
        ``"l2"``: ``sqrt(gx^2 + gy^2)`` float32; ``"l1"``: ``|gx| + |gy|`` int32 (exact).

    Returns
    -------
    (H, W) float32 (l2) or int32 (l1)
    """
    gx = np.asarray(gx)
    gy = np.asarray(gy)
    if gx.shape != gy.shape or gx.ndim != 2:
        raise InputError(f"gx and gy must be 2-D maps of the same shape; got {gx.shape} and {gy.shape}")
    if norm == "l1":
        return np.abs(gx.astype(np.int32)) + np.abs(gy.astype(np.int32))
    if norm == "l2":
        fx = gx.astype(np.float32)
        fy = gy.astype(np.float32)
        return np.sqrt(fx * fx + fy * fy)
    raise InputError(f"norm must be 'l2' or 'l1'; got {norm!r}")


def _edges(gx, gy, threshold, norm):
    if not np.isfinite(threshold) or threshold < 0:
        raise InputError(f"threshold must be a finite number >= 0; got {threshold}")
    return gradient_magnitude(gx, gy, norm) > threshold


def prewitt_edges(image, threshold: float = 96.0, *, norm: str = "l2", border: str = "zero") -> np.ndarray:
    """Binary Prewitt edge map: ``|grad| > threshold``.

    Parameters
    ----------
    image : (H, W) uint8
        Grey image.
    threshold : float
        On the Prewitt magnitude (a step of height ``h`` grey levels gives ``3 h``; the default
        96 marks steps above 32 levels).
    norm : {"l2", "l1"}
        Magnitude of :func:`gradient_magnitude`.
    border : {"zero", "reflect101"}
        As :func:`prewitt`; with ``"zero"`` the 1-pixel frame is never an edge.

    Returns
    -------
    (H, W) bool
        True where the magnitude exceeds ``threshold``.
    """
    gx, gy = prewitt(image, border=border)
    return _edges(gx, gy, threshold, norm)


def sobel_edges(image, threshold: float = 128.0, *, norm: str = "l2", border: str = "reflect101") -> np.ndarray:
    """Binary Sobel edge map: ``|grad| > threshold`` (a step of ``h`` grey levels gives ``4 h``).

    Parameters
    ----------
    image : (H, W) uint8
    threshold : float
        On the Sobel magnitude; the default 128 marks steps above 32 grey levels, as
        :func:`prewitt_edges` does.
    norm : {"l2", "l1"}
    border : {"reflect101", "zero"}
        As :func:`sobel` (OpenCV's border by default).

    Returns
    -------
    (H, W) bool, True above ``threshold``
    """
    gx, gy = sobel(image, border=border)
    return _edges(gx, gy, threshold, norm)

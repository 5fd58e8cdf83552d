"""Census transform (Zabih & Woodfill 1994) packed in uint64, and Hamming distance by popcount.

The census transform replaces every pixel by a bit string that records, for each neighbour in a
``width x height`` window, whether the neighbour is darker than the centre. Two pixels are then
compared by the Hamming distance of their strings, which is robust to gain and offset changes
between the cameras. "Stereo Calculation of Significant Points Using a FPGA" matches
significant points by census + Hamming along the scanline; the 9x7 window (62 bits) is the
largest of the classic shapes that fits one uint64 and is what libSGM uses.

Bit order (fixed, relied on by the hardware model): the window is scanned row by row from the
top, left to right in each row, skipping the centre, and each comparison is shifted in at the
bottom: ``code = (code << 1) | (I(neighbour) < I(centre))``. For a ``w x h`` window the code uses
the low ``w*h - 1`` bits; the top-left neighbour is bit ``w*h - 2`` and the bottom-right one bit 0.
Border handling: neighbours outside the image take the value of the nearest image pixel
(replicate border), so every pixel gets a code.

References
----------
.. [1] R. Zabih and J. Woodfill, "Non-parametric local transforms for computing visual
   correspondence", ECCV 1994.
.. [2] "Stereo Calculation of Significant Points Using a FPGA".
"""

from __future__ import annotations

import numpy as np

from stereoslam._validate import as_gray_u8, check_int_tuple
from stereoslam.errors import ConfigError, InputError

__all__ = ["census_transform", "hamming_distance", "census_bits", "check_census_window"]


def check_census_window(window, name: str | None = None) -> tuple[int, int]:
    """Validate a census window ``(width, height)``: odd sizes >= 1 with ``w*h - 1 <= 64``.

    Parameters
    ----------
    window : (int, int)
        ``(width, height)``.
    name : str, optional
        The config field holding it: errors are then :class:`~stereoslam.errors.ConfigError`
        naming it, else :class:`~stereoslam.errors.InputError` (a function argument).

    Returns
    -------
    (int, int)
    """
    err = InputError if name is None else ConfigError
    what = "census window" if name is None else f"{name} (census window)"
    try:  # integers only: int() would turn 9.5 into 9 and True into 1
        w, h = check_int_tuple(what, window, 2, odd=True, items=("width", "height"))
    except ConfigError as exc:
        raise err(str(exc)) from None
    if w * h - 1 > 64:
        raise err(f"{what} {w}x{h} needs {w * h - 1} bits; at most 64 fit a uint64 (e.g. 9x7)")
    if w * h == 1:
        raise err(f"{what} 1x1 has no neighbours; use at least 3x1")
    return w, h


def census_bits(window=(9, 7)) -> int:
    """Number of bits a census code of ``window`` uses (``w*h - 1``).

    Parameters
    ----------
    window : (int, int)
        ``(width, height)`` of the census window in pixels: odd sizes >= 1, not 1x1, with
        ``width * height - 1 <= 64``; default (9, 7).

    Returns
    -------
    int
        ``width * height - 1``, in 2..64: the low bits of the uint64 code that
        :func:`census_transform` fills (62 for the default 9x7 window).

    Raises
    ------
    InputError
        If ``window`` is not a pair of integers or breaks the rules above
        (see :func:`check_census_window`).

    Examples
    --------
    >>> census_bits((9, 7))
    62
    """
    w, h = check_census_window(window)
    return w * h - 1


def census_transform(image, window=(9, 7), *, comparison: str = "less") -> np.ndarray:
    """Census transform of a grey image.

    Parameters
    ----------
    image : ndarray, (H, W) uint8 (or (H, W, 3) uint8 RGB, converted to grey)
        Input image.
    window : (int, int)
        ``(width, height)`` of the window, odd, with ``width * height - 1 <= 64``; e.g. (9, 7),
        (7, 7), (5, 5), (3, 3).
    comparison : {"less", "greater"}
        ``"less"`` (Zabih & Woodfill): a bit is 1 when the neighbour is darker than the centre.
        ``"greater"``: 1 when the neighbour is brighter, as the significant-points paper words it. The two differ
        only where a neighbour equals the centre (then both give 0), so their Hamming distances
        agree except for ties.

    Returns
    -------
    ndarray, (H, W) uint64
        Census codes; bit order and border handling as in the module docstring.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.array([[1, 2, 3], [4, 5, 6], [7, 8, 9]], np.uint8)
    >>> int(census_transform(img, (3, 3))[1, 1])  # neighbours 1 2 3 4 < 5, 6 7 8 9 not
    240
    """
    w, h = check_census_window(window)
    if comparison not in ("less", "greater"):
        raise InputError(f"comparison must be 'less' or 'greater'; got {comparison!r}")
    img = as_gray_u8(image, "image")
    from stereoslam.features._census_kernels import census_transform_kernel

    out = np.empty(img.shape, np.uint64)
    census_transform_kernel(img, w, h, comparison == "greater", out)
    return out


def hamming_distance(a, b) -> np.ndarray:
    """Element-wise Hamming distance (popcount of XOR) of two uint64 census arrays.

    Parameters
    ----------
    a, b : ndarray of uint64, same shape (or broadcastable)

    Returns
    -------
    ndarray of uint8, the broadcast shape
        Number of differing bits, 0..64.
    """
    a = np.asarray(a)
    b = np.asarray(b)
    for name, arr in (("a", a), ("b", b)):
        if arr.dtype != np.uint64:
            raise InputError(f"hamming_distance: {name} must be uint64 census codes; got {arr.dtype}")
    try:
        a, b = np.broadcast_arrays(a, b)
    except ValueError:
        raise InputError(
            f"hamming_distance: shapes {a.shape} and {b.shape} do not broadcast"
        ) from None
    from stereoslam.features._census_kernels import hamming_kernel

    shape = a.shape
    a = np.ascontiguousarray(a).ravel()
    b = np.ascontiguousarray(b).ravel()
    out = np.empty(a.size, np.uint8)
    hamming_kernel(a, b, out)
    return out.reshape(shape)

"""Shared input handling of the dense matchers."""

from __future__ import annotations

import threading

import numpy as np

from stereoslam._validate import as_array, as_gray_u8, check_float, check_int, check_same_shape
from stereoslam.errors import InputError

SUBPIX_CODE = {"none": 0, "parabola": 1, "equiangular": 2}


_WORKSPACE = threading.local()
#: scratch arrays up to this size are kept between calls of the same shape (per thread)
WORKSPACE_MAX_BYTES = 128 * 2**20


def aligned_empty(shape, dtype, alignment: int = 64) -> np.ndarray:
    """An uninitialised C-contiguous array whose data starts on an ``alignment``-byte boundary
    (numpy guarantees only 16: vector stores that bypass the caches need 32)."""
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dtype.itemsize
    buf = np.empty(nbytes + alignment, np.uint8)
    start = (-buf.ctypes.data) % alignment
    return buf[start : start + nbytes].view(dtype).reshape(shape)


def workspace(name: str, shape, dtype) -> np.ndarray:
    """An uninitialised scratch array (64-byte aligned, :func:`aligned_empty`), reused between
    calls with the same name in the same thread: a view of the largest buffer asked for under
    that name so far (first-touch page faults of fresh 50 MB buffers cost more than the kernels
    filling them, and a run over scenes of different sizes would otherwise pay them on every
    new size). Arrays larger than :data:`WORKSPACE_MAX_BYTES` are not kept."""
    shape = tuple(int(v) for v in shape)
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dtype.itemsize
    cache = getattr(_WORKSPACE, "arrays", None)
    if cache is None:
        cache = _WORKSPACE.arrays = {}
    buf = cache.get(name)
    if buf is None or buf.size < nbytes:
        cache.pop(name, None)
        buf = aligned_empty((max(nbytes, 1),), np.uint8)
        if nbytes > WORKSPACE_MAX_BYTES:
            return buf[:nbytes].view(dtype).reshape(shape)
        cache[name] = buf
    return buf[:nbytes].view(dtype).reshape(shape)


def num_threads() -> int:
    import numba

    return max(1, int(numba.get_num_threads()))


def to_gray_u8(image, name: str, scale=None) -> np.ndarray:
    """uint8 grey image from uint8 grey/RGB, or from another dtype with an explicit ``scale``
    (``u8 = clip(round(image * scale), 0, 255)``).

    Colour is RGB, as scikit-image, and goes to grey through
    :func:`stereoslam._validate.as_gray_u8` (ITU-R 601 weights), the one conversion of every image
    door of the package; OpenCV's BGR is converted by the caller with
    ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)`` (the data cannot tell BGR from RGB)."""
    arr = as_array(image, name)
    if arr.size == 0:
        raise InputError(f"{name} is empty; expected a (H, W) or (H, W, 3) uint8 image")
    if arr.dtype != np.uint8:
        if arr.dtype.kind not in "fiu" or arr.dtype == np.bool_:
            raise InputError(f"{name} must be a numeric image; got dtype {arr.dtype}")
        if scale is None:
            raise InputError(
                f"{name} must be uint8; got {arr.dtype}. Pass scale= (e.g. scale=255 for floats in "
                f"[0, 1], scale=1/256 for 16-bit) to convert it explicitly"
            )
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            n = int(np.count_nonzero(~np.isfinite(arr)))
            raise InputError(f"{name} holds {n} NaN or inf values; expected finite intensities")
        scale = check_float("scale", scale, 0, lo_open=True)
        arr = np.clip(np.rint(arr.astype(np.float64) * scale), 0, 255).astype(np.uint8)
    return as_gray_u8(arr, name)


def check_pair(left, right, scale=None) -> tuple[np.ndarray, np.ndarray]:
    """Validate and convert a stereo pair to C-contiguous uint8 grey images (a grey and a colour
    image of the same size may be mixed)."""
    la, ra = as_array(left, "left image"), as_array(right, "right image")
    if la.shape[:2] != ra.shape[:2] or (la.ndim != ra.ndim and min(la.ndim, ra.ndim) != 2):
        check_same_shape(la, ra)
    L, R = to_gray_u8(la, "left image", scale), to_gray_u8(ra, "right image", scale)
    check_same_shape(L, R)
    return L, R


def check_range(min_disparity, max_disparity, width: int) -> tuple[int, int]:
    """Validate the half-open disparity range ``[min_disparity, max_disparity)``."""
    dmin, dmax = check_int("min_disparity", min_disparity), check_int("max_disparity", max_disparity)
    if dmax <= dmin:
        raise InputError(f"max_disparity must be greater than min_disparity; got {dmax} <= {dmin}")
    if dmax >= width:
        raise InputError(
            f"max_disparity must be smaller than the image width {width}; got {dmax}"
        )
    if -dmin >= width:
        raise InputError(f"min_disparity must be greater than -width ({-width}); got {dmin}")
    return dmin, dmax


def check_pair_range(left, right, min_disparity, max_disparity, scale=None):
    """:func:`check_pair`, then :func:`check_range` against the pair's width.

    Returns
    -------
    L, R : (H, W) uint8
        C-contiguous grey images.
    dmin, dmax : int
        The validated half-open range ``[dmin, dmax)``.
    """
    L, R = check_pair(left, right, scale)
    dmin, dmax = check_range(min_disparity, max_disparity, L.shape[1])
    return L, R, dmin, dmax


def check_method_inputs(method: str, left, right, min_disparity, max_disparity, config=None, scale=None,
                        **params):
    """The door of a per-method public function (:func:`~stereoslam.stereo.btdp.bt_scanline_dp`,
    :func:`~stereoslam.stereo.shirai.shirai_with_windows`, :func:`~stereoslam.stereo.mldp.mldp_tags`):
    the method's config first (:func:`~stereoslam.stereo.dense.make_config`), then the pair and the range.

    Returns
    -------
    tuple
        ``(L, R, dmin, dmax)`` as :func:`check_pair_range` returns them, then ``cfg``, the method's
        frozen config with ``params`` applied.
    """
    from stereoslam.stereo.dense import make_config

    cfg = make_config(method, config, **params)
    return (*check_pair_range(left, right, min_disparity, max_disparity, scale), cfg)

"""Checks done at every public boundary, with messages that name what came."""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError


def as_gray_u8(image, name: str = "image", *, allow_color: bool = True) -> np.ndarray:
    """Return a C-contiguous ``(H, W)`` uint8 grey view/copy of ``image``.

    Parameters
    ----------
    image : array_like
        ``(H, W)`` or ``(H, W, 3)`` uint8. RGB is converted with ITU-R 601 weights when
        ``allow_color`` is true, else rejected.
    name : str
        Name used in error messages.
    """
    arr = np.asarray(image)
    if arr.size == 0:
        raise InputError(f"{name} is empty; expected a (H, W) or (H, W, 3) uint8 image")
    if arr.dtype != np.uint8:
        raise InputError(
            f"{name} must be uint8; got {arr.dtype}. Convert floats explicitly, e.g. "
            f"(img * 255).round().astype(np.uint8), or pass a scale where the function has one"
        )
    if arr.ndim == 3 and arr.shape[2] == 3:
        if not allow_color:
            raise InputError(f"{name} must be grey (H, W); got colour {arr.shape}")
        import cv2

        arr = cv2.cvtColor(np.ascontiguousarray(arr), cv2.COLOR_RGB2GRAY)
    elif arr.ndim != 2:
        raise InputError(f"{name} must have shape (H, W) or (H, W, 3); got {arr.shape}")
    return np.ascontiguousarray(arr)


def check_same_shape(a: np.ndarray, b: np.ndarray, what: str = "left and right images") -> None:
    """Raise :class:`InputError` unless ``a`` and ``b`` have the same shape."""
    if np.shape(a) != np.shape(b):
        raise InputError(f"{what} must have the same shape; got {np.shape(a)} and {np.shape(b)}")


def check_finite(arr: np.ndarray, name: str) -> None:
    """Raise :class:`InputError` if a float array holds NaN or inf."""
    arr = np.asarray(arr)
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        n = int(np.count_nonzero(~np.isfinite(arr)))
        raise InputError(f"{name} holds {n} non-finite values (NaN or inf); expected finite numbers")


def check_transform(T: np.ndarray, name: str) -> np.ndarray:
    """Validate a 4x4 rigid transform ``T_a_b`` and return it as float64."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4):
        raise InputError(f"{name} must be a 4x4 transform; got shape {T.shape}")
    check_finite(T, name)
    R = T[:3, :3]
    det = np.linalg.det(R)
    if abs(det - 1.0) > 1e-6 or not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
        raise InputError(f"{name} rotation must be orthonormal with determinant 1 but det is {det:.6g}")
    if not np.allclose(T[3], [0, 0, 0, 1]):
        raise InputError(f"{name} last row must be [0, 0, 0, 1]; got {T[3].tolist()}")
    return T

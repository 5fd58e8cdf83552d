"""Image files through OpenCV: PNG, PGM/PPM, JPEG, TIFF. In memory colour is RGB, not BGR."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.errors import DatasetError, InputError

_MODES = ("any", "gray", "rgb")


def read_image(path, mode: str = "any") -> np.ndarray:
    """Read an 8-bit image.

    Parameters
    ----------
    path : str or Path
    mode : {"any", "gray", "rgb"}
        ``"any"`` keeps grey files grey and returns colour files as RGB.

    Returns
    -------
    (H, W) or (H, W, 3) uint8, C-contiguous.

    Raises
    ------
    DatasetError
        The file is missing or not a readable image.
    """
    import cv2

    if mode not in _MODES:
        raise InputError(f"mode must be one of {_MODES}; got {mode!r}")
    p = Path(path)
    if not p.is_file():
        raise DatasetError(f"image file not found: {p}")
    flag = {"any": cv2.IMREAD_UNCHANGED, "gray": cv2.IMREAD_GRAYSCALE, "rgb": cv2.IMREAD_COLOR}[mode]
    img = cv2.imread(str(p), flag)
    if img is None:
        raise DatasetError(f"cannot read image {p}: not a supported image file or truncated")
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    if img.dtype != np.uint8:
        raise DatasetError(f"image {p} has dtype {img.dtype}; expected 8 or 16 bit")
    if img.ndim == 3:
        if img.shape[2] == 4:
            img = img[:, :, :3]
        if mode == "gray":  # pragma: no cover - IMREAD_GRAYSCALE already folds colour
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        else:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(img)


def write_image(path, image: np.ndarray) -> Path:
    """Write a ``(H, W)`` or ``(H, W, 3)`` RGB uint8 image; the format follows the suffix.

    Parameters
    ----------
    path : str or Path
        Output file; its suffix (``.png``, ``.jpg``, ``.pgm``, ...) picks the OpenCV encoder;
        missing parent folders are created.
    image : (H, W) or (H, W, 3) uint8
        Grey or RGB (channel order R, G, B; converted to OpenCV's BGR here).

    Returns
    -------
    Path
        The image file written, encoded by OpenCV in the format of its suffix (8 bit, grey or BGR).

    Raises
    ------
    InputError
        Not uint8 ``(H, W)``/``(H, W, 3)``, or a suffix OpenCV cannot write.
    """
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
        raise InputError(f"write_image expects (H, W) or (H, W, 3) uint8; got {img.shape} {img.dtype}")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if img.ndim == 3:
        img = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2BGR)
    if not cv2.imwrite(str(p), img):
        raise InputError(f"cannot write image {p}: unsupported suffix {p.suffix!r}")
    return p

"""Image files through OpenCV: PNG, PGM/PPM, JPEG, TIFF. In memory colour is RGB, not BGR."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam._validate import as_gray_u8, check_output_file, writing
from stereoslam.errors import DatasetError, InputError

_MODES = ("any", "gray", "rgb")

#: Suffixes :func:`write_image` writes (8-bit grey and RGB, in every OpenCV wheel); ``.pgm`` holds
#: grey images only. ``cv2.imwrite`` raises ``cv2.error`` on any other, so they are refused first.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm")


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
    # "gray" decodes as colour and converts with the package's one RGB->grey rule (as_gray_u8), so
    # read_image(f, "gray") equals what every API function makes of read_image(f); OpenCV's own
    # IMREAD_GRAYSCALE decode differs by +-1 on some pixels.
    flag = {"any": cv2.IMREAD_UNCHANGED, "gray": cv2.IMREAD_UNCHANGED, "rgb": cv2.IMREAD_COLOR}[mode]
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
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
        if mode == "gray":
            img = as_gray_u8(img, str(p))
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
        Not uint8 ``(H, W)``/``(H, W, 3)``, a suffix not in :data:`IMAGE_SUFFIXES`, RGB to a
        ``.pgm``, or a path that cannot be written (a folder, under a file, no permission).
    """
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
        raise InputError(f"write_image expects (H, W) or (H, W, 3) uint8; got {img.shape} {img.dtype}")
    p = check_output_file(path, "image file", IMAGE_SUFFIXES)
    suffix = p.suffix.lower()
    if img.ndim == 3 and suffix == ".pgm":
        raise InputError(f"image file {p}: a .pgm holds grey images; got RGB {img.shape} (write .ppm or .png)")
    if img.ndim == 3:
        img = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2BGR)
    elif suffix == ".ppm":  # a PPM holds three channels
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    with writing(p):
        p.parent.mkdir(parents=True, exist_ok=True)
        if not cv2.imwrite(str(p), img):
            raise OSError(None, "OpenCV could not write it")
    return p

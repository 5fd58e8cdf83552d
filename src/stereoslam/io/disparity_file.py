"""Disparity files of the formats people have, chosen by the file's suffix.

=========  ==============================================================================
suffix     format
=========  ==============================================================================
``.pfm``   float32 PFM, ``inf`` = invalid (Middlebury 2014 / MiddEval3 ``disp0GT.pfm``)
``.png``   KITTI 16-bit grey PNG: value = round(256 d), 0 = invalid (KITTI 2012/2015
           ``disp_occ_0``, ``disp_noc_0``); holds 0 < d < 256 in steps of 1/256 px
``.npy``   float32 NumPy array, NaN = invalid
=========  ==============================================================================

In memory a disparity is ``(H, W)`` float32 with NaN where invalid, whatever the file stores.
A KITTI PNG stores ``d`` to 1/256 px and cannot hold ``d = 0`` (value 0 is "no disparity"): an
estimate ``0 <= d < 1/256`` (the matchers return ``d = 0`` where the range starts at 0) is
written as the smallest value, 1/256 px, so that it stays valid; a negative ``d`` cannot be
stored and is written as invalid, with a warning; ``d >= 256`` is refused.

An 8-bit PNG is not a disparity file of these formats: it is either a colour-mapped picture
(``stereoslam disparity --png``) or an older Middlebury ground truth stored as ``d * scale``
(2001: tsukuba 16, venus 8; 2003: 4; 2005/2006 third size: 3; 0 = unknown). The latter is read
with ``read_disparity_file(path, scale=S)`` (``eval-disparity --gt-scale S``).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from stereoslam._validate import writing
from stereoslam.errors import DatasetError, InputError

#: Suffixes :func:`read_disparity_file` and :func:`write_disparity_file` understand.
DISPARITY_SUFFIXES = (".pfm", ".png", ".npy")

#: KITTI stores ``round(KITTI_SCALE * d)`` in a uint16 PNG.
KITTI_SCALE = 256.0


def disparity_format(path) -> str:
    """The disparity format a file name asks for, from its suffix (any case).

    Parameters
    ----------
    path : str or Path
        A disparity file name (it need not exist).

    Returns
    -------
    str
        ``".pfm"``, ``".png"`` or ``".npy"``.

    Raises
    ------
    InputError
        Any other suffix; the message lists the known ones.
    """
    p = Path(path)
    s = p.suffix.lower()
    if s not in DISPARITY_SUFFIXES:
        raise InputError(f"{p}: unknown disparity file suffix {p.suffix!r}; expected one of "
                         f"{', '.join(DISPARITY_SUFFIXES)} (PFM, KITTI 16-bit PNG, NumPy float32)")
    return s


def write_disparity_file(path, disparity) -> Path:
    """Write a disparity map in the format its suffix names (see the module table).

    Parameters
    ----------
    path : str or Path
        ``.pfm``, ``.png`` (KITTI 16-bit) or ``.npy``; missing parent folders are created.
    disparity : (H, W) array_like
        Left-referenced disparity in pixels, NaN where invalid.

    Returns
    -------
    Path
        The file written: PFM with ``inf`` for NaN, a uint16 PNG holding ``max(1, round(256 d))``
        with 0 for NaN and ``d < 0``, or a float32 ``.npy`` with NaN kept.

    Raises
    ------
    InputError
        Unknown suffix, ``disparity`` not 2-D, (``.png``) a disparity of 256 px or more, or a
        path that cannot be written (a folder, under a file, no permission).
    """
    import cv2

    p = Path(path)
    kind = disparity_format(p)
    d = np.asarray(disparity, dtype=np.float32)
    if d.ndim != 2:
        raise InputError(f"disparity must be (H, W); got {d.shape}")
    if kind == ".pfm":
        from stereoslam.io.pfm import write_disparity

        return write_disparity(p, d)
    if kind == ".npy":
        with writing(p):
            p.parent.mkdir(parents=True, exist_ok=True)
            with open(p, "wb") as fh:  # a file, not a name: np.save would add .npy to "x.NPY"
                np.save(fh, np.where(np.isfinite(d), d, np.nan).astype(np.float32))
        return p
    valid = np.isfinite(d) & (d >= 0)
    if np.any(d[valid] * KITTI_SCALE > 65535.0):
        raise InputError(f"{p}: a KITTI 16-bit PNG holds disparities up to 65535/256 = 255.996 px; this map reaches "
                         f"{float(d[valid].max()):.2f} px (write .pfm or .npy instead)")
    n_neg = int(np.count_nonzero(np.isfinite(d) & (d < 0)))
    if n_neg:
        warnings.warn(f"{p}: {n_neg} negative disparities written as invalid (a KITTI PNG holds d > 0 only; "
                      f"write .pfm or .npy to keep them)", stacklevel=2)
    v = np.zeros(d.shape, np.uint16)
    v[valid] = np.clip(np.rint(d[valid] * KITTI_SCALE), 1, 65535)  # d = 0 stays valid, as 1/256 px
    with writing(p):
        p.parent.mkdir(parents=True, exist_ok=True)
        if not cv2.imwrite(str(p), v):
            raise OSError(None, "OpenCV could not write it")
    return p


def read_disparity_file(path, scale: float | None = None) -> np.ndarray:
    """Read a disparity map in the format its suffix names (see the module table).

    Parameters
    ----------
    path : str or Path
        ``.pfm``, ``.png`` or ``.npy``.
    scale : float, optional
        PNG only: the file holds ``d * scale`` with 0 = unknown. Needed for an 8-bit PNG ground
        truth (older Middlebury: 16, 8, 4 or 3); a 16-bit PNG defaults to KITTI's 256.

    Returns
    -------
    (H, W) float32
        Left-referenced disparity in pixels, NaN where the file marks none (``inf`` in PFM, 0 in
        PNG, NaN in ``.npy``).

    Raises
    ------
    InputError
        Unknown suffix, or ``scale`` not positive.
    DatasetError
        Missing or unreadable file, a colour or 8-bit PNG without ``scale``, or an ``.npy``
        that is not a 2-D numeric array (the message says what came and what to do).
    """
    import cv2

    p = Path(path)
    kind = disparity_format(p)
    if scale is not None and not (scale > 0):
        raise InputError(f"scale must be > 0; got {scale}")
    if kind == ".pfm":
        from stereoslam.io.pfm import read_disparity

        return read_disparity(p)
    if not p.is_file():
        raise DatasetError(f"disparity file not found: {p}")
    if kind == ".npy":
        try:
            d = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise DatasetError(f"cannot read {p} as a NumPy array: {exc}") from exc
        if d.ndim != 2 or d.dtype.kind not in "fiu":
            raise DatasetError(f"{p}: a disparity .npy must hold a 2-D numeric array; got {d.shape} {d.dtype}")
        d = d.astype(np.float32)
        d[~np.isfinite(d)] = np.nan
        return d
    v = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if v is None:
        raise DatasetError(f"cannot read {p}: not a PNG file or truncated")
    if v.ndim != 2:
        raise DatasetError(f"{p} is a colour picture (e.g. from `stereoslam disparity --png`), not a disparity "
                           "file; disparity PNGs are 16-bit grey (KITTI: d * 256)")
    if v.dtype == np.uint8 and scale is None:
        raise DatasetError(f"{p} is an 8-bit PNG: not a KITTI 16-bit disparity. If it is an older Middlebury ground "
                           "truth stored as d * scale (2001: tsukuba 16, venus 8; 2003: 4; 2005/2006: 3), pass "
                           "the scale (eval-disparity --gt-scale S); a colour-mapped picture cannot be evaluated")
    if v.dtype not in (np.uint8, np.uint16):
        raise DatasetError(f"{p}: a disparity PNG must be 8 or 16 bit; got {v.dtype}")
    d = v.astype(np.float32) / np.float32(KITTI_SCALE if scale is None else scale)
    d[v == 0] = np.nan
    return d

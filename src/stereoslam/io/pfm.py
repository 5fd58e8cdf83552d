"""Portable Float Map files as Middlebury uses them.

Header ``PF`` (colour) or ``Pf`` (grey), then ``width height``, then a scale whose sign gives the
byte order (negative = little-endian). Rows are stored bottom to top. Disparity files use ``inf``
for "no value"; in memory stereoslam uses NaN (the package's one invalid value), so the readers
turn every non-finite value into NaN (``read_pfm(path, raw=True)`` keeps the stored values) and
:func:`write_disparity` stores NaN as ``inf``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam._validate import writing
from stereoslam.errors import DatasetError, InputError

#: A PFM header line ("Pf", "W H", the scale) is a few bytes; a longer one is not a header.
_MAX_HEADER_LINE = 80


def _read_token_line(fh, path) -> bytes:
    line = fh.readline(_MAX_HEADER_LINE)
    if not line:
        raise DatasetError(f"PFM file {path} ends inside its header")
    return line.strip()


def read_pfm(path, raw: bool = False) -> np.ndarray:
    """Read a PFM file into a top-to-bottom float32 array, ``(H, W)`` or ``(H, W, 3)``.

    Parameters
    ----------
    path : str or Path
        A ``Pf`` (grey) or ``PF`` (colour) file, either byte order.
    raw : bool
        Return the values as stored (Middlebury's ``inf`` stays ``inf``) instead of NaN for
        every non-finite value.

    Returns
    -------
    (H, W) or (H, W, 3) float32
        C-contiguous, row 0 at the top; NaN where the file holds ``inf``, ``-inf`` or NaN
        (unless ``raw``).

    Raises
    ------
    DatasetError
        Missing file, bad header (the size must be two positive integers, the scale a finite
        non-zero number) or less data than the header claims, checked against the file's size
        before anything is allocated; the message names the file and the field.
    """
    p = Path(path)
    if not p.is_file():
        raise DatasetError(f"PFM file not found: {p}")
    with open(p, "rb") as fh:
        magic = _read_token_line(fh, p)
        if magic not in (b"PF", b"Pf"):
            raise DatasetError(f"{p} is not a PFM file: header starts with {magic[:8]!r}, expected 'PF' or 'Pf'")
        channels = 3 if magic == b"PF" else 1
        dims = _read_token_line(fh, p).split()
        while len(dims) < 2:  # width and height may sit on separate lines
            dims += _read_token_line(fh, p).split()
        scale_line = _read_token_line(fh, p)
        try:
            if len(dims) != 2:
                raise ValueError
            w, h = int(dims[0]), int(dims[1])
        except ValueError:
            raise DatasetError(f"{p}: malformed PFM header: the size must be 'width height' (two positive "
                               f"integers); got {b' '.join(dims)[:40]!r}") from None
        try:
            scale = float(scale_line)
        except ValueError:
            scale = 0.0
        if w <= 0 or h <= 0 or scale == 0 or not np.isfinite(scale):
            raise DatasetError(f"{p}: malformed PFM header: size {w}x{h} (must be positive), scale "
                               f"{scale_line[:20]!r} (must be a finite non-zero number)")
        dtype = "<f4" if scale < 0 else ">f4"
        n = w * h * channels
        left = p.stat().st_size - fh.tell()
        if left < 4 * n:  # before reading: a lying header must not allocate its claimed size
            raise DatasetError(f"{p} is truncated: the header says {w}x{h}x{channels} ({n} floats, {4 * n} bytes) "
                               f"but {left} bytes follow it")
        data = np.frombuffer(fh.read(4 * n), dtype=dtype)
    if data.size != n:
        raise DatasetError(f"{p} is truncated: expected {n} floats for {w}x{h}x{channels}, found {data.size}")
    shape = (h, w, 3) if channels == 3 else (h, w)
    out = np.ascontiguousarray(np.flipud(data.reshape(shape)).astype(np.float32))
    if not raw:
        out[~np.isfinite(out)] = np.nan
    return out


def write_pfm(path, array: np.ndarray, little_endian: bool = True) -> Path:
    """Write a float array ``(H, W)`` or ``(H, W, 3)`` as PFM (bottom-to-top rows).

    Parameters
    ----------
    path : str or Path
        Output file; missing parent folders are created.
    array : (H, W) or (H, W, 3) array_like
        Numeric (float, int or uint), row 0 at the top; stored as float32 (``Pf`` for grey,
        ``PF`` for three channels). NaN and inf are written as they are.
    little_endian : bool
        Byte order of the data (scale ``-1.0`` for little-endian, ``1.0`` for big-endian).

    Returns
    -------
    Path
        The PFM file written: a three-line text header (magic, ``W H``, scale) then float32 rows,
        bottom row first.

    Raises
    ------
    InputError
        ``array`` is empty, not ``(H, W)``/``(H, W, 3)`` or not numeric, or ``path`` cannot be
        written (a folder, under a file, no permission).
    """
    arr = np.asarray(array)
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] != 3) or arr.size == 0:
        raise InputError(f"write_pfm expects (H, W) or (H, W, 3); got {arr.shape}")
    if arr.dtype.kind not in "fiu":
        raise InputError(f"write_pfm expects a numeric array; got {arr.dtype}")
    p = Path(path)
    h, w = arr.shape[:2]
    magic = b"PF" if arr.ndim == 3 else b"Pf"
    dtype = "<f4" if little_endian else ">f4"
    scale = b"-1.0" if little_endian else b"1.0"
    with writing(p):
        p.parent.mkdir(parents=True, exist_ok=True)
        with open(p, "wb") as fh:
            fh.write(magic + b"\n" + f"{w} {h}".encode() + b"\n" + scale + b"\n")
            fh.write(np.ascontiguousarray(np.flipud(arr)).astype(dtype).tobytes())
    return p


def read_disparity(path) -> np.ndarray:
    """Read a Middlebury disparity PFM: ``(H, W)`` float32, NaN where the file has inf.

    Parameters
    ----------
    path : str or Path
        A grey (``Pf``) PFM file, e.g. Middlebury's ``disp0.pfm``.

    Returns
    -------
    (H, W) float32
        Left-referenced disparity in pixels; NaN where the file holds a non-finite value.

    Raises
    ------
    DatasetError
        Missing or malformed file, or a colour (``PF``) file.
    """
    d = read_pfm(path)
    if d.ndim != 2:
        raise DatasetError(f"{path}: a disparity PFM must be grey ('Pf'); got {d.shape[2]} channels")
    return d


def write_disparity(path, disparity: np.ndarray) -> Path:
    """Write ``(H, W)`` disparity as PFM, NaN stored as inf (Middlebury convention).

    Parameters
    ----------
    path : str or Path
        Output file; missing parent folders are created.
    disparity : (H, W) array_like
        Disparity in pixels (converted to float32), NaN where invalid.

    Returns
    -------
    Path
        The grey (``Pf``) little-endian PFM written by :func:`write_pfm`; read it back with
        :func:`read_disparity`.

    Raises
    ------
    InputError
        ``disparity`` is not 2-D.
    """
    d = np.asarray(disparity, dtype=np.float32)
    if d.ndim != 2:
        raise InputError(f"disparity must be (H, W); got {d.shape}")
    return write_pfm(path, np.where(np.isnan(d), np.inf, d))

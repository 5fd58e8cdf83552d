"""Checks done at every public boundary, with messages that name what came.

Two families, in the manner of kornia's ``KORNIA_CHECK_*`` and pytransform3d's ``check_matrix``:

* **Config values** (``check_int``, ``check_odd``, ``check_float``, ``check_bool``,
  ``check_choice``): a field of a frozen config dataclass, a TOML value or a CLI option. Each takes
  the field's name and value, returns the value normalised to its Python type, and raises
  :class:`~stereoslam.errors.ConfigError` naming the field, what came and what was expected. A bool
  is never accepted as a number, and strings, NaN, inf, None or arrays never reach ``int()``.
* **Arrays** (``as_gray_u8``, ``check_same_shape``, ``check_finite``, ``check_transform``): raise
  :class:`~stereoslam.errors.InputError`.
* **Output paths** (``check_output_file``, ``check_output_dir``): called once at the door of every
  command and run that writes, before any work; ``writing`` wraps each writer so that an
  ``OSError`` becomes the same one line naming the path.

Files that lie are a third kind, :class:`~stereoslam.errors.DatasetError`, raised by the readers.
"""

from __future__ import annotations

import errno
import math
import numbers
import os
from collections.abc import Iterable
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from stereoslam.errors import ConfigError, InputError, StereoSLAMError


def _brief(value, limit: int = 60) -> str:
    """``repr(value)`` on one line and at most ``limit`` characters (an array's repr spans lines)."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _range_text(lo, hi) -> str:
    if lo is not None and hi is not None:
        return f" in {lo}..{hi}"
    if lo is not None:
        return f" >= {lo}"
    if hi is not None:
        return f" <= {hi}"
    return ""


def check_int(name: str, value, lo: int | None = None, hi: int | None = None) -> int:
    """An integer config value in ``lo..hi`` (inclusive, either bound optional).

    Integral floats (``5.0``) and numpy integers are accepted; bools, strings, NaN and
    fractional numbers are not.

    Returns
    -------
    int
    """
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)
    if not ok and isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_):
        ok = math.isfinite(float(value)) and float(value).is_integer()
    if not ok:
        raise ConfigError(f"{name} must be an integer{_range_text(lo, hi)}; got {_brief(value)}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ConfigError(f"{name} must be an integer{_range_text(lo, hi)}; got {_brief(v)}")
    return v


def check_odd(name: str, value, lo: int = 1, hi: int | None = None) -> int:
    """An odd integer config value in ``lo..hi`` (a window size)."""
    try:
        v = check_int(name, value, lo, hi)
    except ConfigError:
        v = None  # one message for every failure: the caller asked for an odd integer
    if v is None or v % 2 == 0:
        raise ConfigError(f"{name} must be an odd integer{_range_text(lo, hi)}; got {_brief(value)}")
    return v


def check_float(name: str, value, lo: float | None = None, hi: float | None = None, *,
                lo_open: bool = False, hi_open: bool = False, finite: bool = True) -> float:
    """A real config value in the interval ``[lo, hi]`` (``lo_open``/``hi_open`` exclude a bound).

    Ints are accepted and returned as float; bools, strings and None are not; NaN never passes;
    inf passes only with ``finite=False``.
    """
    if not isinstance(value, numbers.Real) or isinstance(value, bool | np.bool_):
        raise ConfigError(f"{name} must be a number{_interval_text(lo, hi, lo_open, hi_open)}; "
                          f"got {_brief(value)}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range
        v = math.inf if value > 0 else -math.inf
    bad = math.isnan(v) or (finite and math.isinf(v))
    bad = bad or (lo is not None and (v < lo or (lo_open and v == lo)))
    bad = bad or (hi is not None and (v > hi or (hi_open and v == hi)))
    if bad:
        kind = "a finite number" if finite else "a number"
        raise ConfigError(f"{name} must be {kind}{_interval_text(lo, hi, lo_open, hi_open)}; "
                          f"got {_brief(value)}")
    return v


def _interval_text(lo, hi, lo_open, hi_open) -> str:
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f" {'>' if lo_open else '>='} {lo}"
    if lo is None:
        return f" {'<' if hi_open else '<='} {hi}"
    return f" in {'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"


def check_bool(name: str, value) -> bool:
    """A true/false config value: ``bool`` or ``numpy.bool_`` only (not 0/1 or ``"yes"``)."""
    if not isinstance(value, bool | np.bool_):
        raise ConfigError(f"{name} must be true or false; got {_brief(value)}")
    return bool(value)


def check_choice(name: str, value, choices: Iterable):
    """One of ``choices`` (compared with ``==``; arrays and values that cannot be compared are
    refused, not raised)."""
    options = tuple(choices)
    try:
        ok = not isinstance(value, np.ndarray) and value in options
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ConfigError(f"{name} must be one of {', '.join(map(repr, options))}; got {_brief(value)}")
    return value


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
    arr = as_array(image, name)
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


def config_for(family: str, name, classes, config=None, params=None):
    """The config of ``name`` in a family table: ``config`` (or the defaults) with ``params``
    overriding fields; the one ``make_config`` of :mod:`stereoslam.stereo` and
    :mod:`stereoslam.features`.

    Parameters
    ----------
    family : str
        What ``name`` names, for messages (``"method"``, ``"detector"``).
    name : str
        Key of ``classes``.
    classes : mapping of str to type
        Name to frozen config dataclass.
    config : dataclass, optional
        An instance of ``classes[name]``; None: its defaults.
    params : mapping, optional
        Fields to override by name.

    Returns
    -------
    dataclass
        A new (validated) config; ``config`` itself when nothing is overridden.

    Raises
    ------
    ConfigError
        Unknown ``name`` or unknown field names (the messages list the known ones), or an
        impossible value (raised by the config's own checks).
    InputError
        ``config`` is not an instance of ``classes[name]``.
    """
    import dataclasses

    names = tuple(classes)
    if not isinstance(name, str) or name not in classes:
        raise ConfigError(f"unknown {family} {name!r}; known {family}s: {', '.join(names)}")
    cls = classes[name]
    if config is None:
        config = cls()
    elif not isinstance(config, cls):
        raise InputError(f"{family} {name!r} needs a {cls.__name__}; got {type(config).__name__}")
    if params:
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(params) - fields)
        if unknown:
            raise ConfigError(f"unknown {cls.__name__} field(s) {', '.join(unknown)} for {family} {name!r}; "
                              f"known: {', '.join(sorted(fields))}")
        config = dataclasses.replace(config, **params)
    return config


# --- output paths -------------------------------------------------------------------------------
# Checked once at the door of a command or run (``check_output_file``, ``check_output_dir``), so a
# long run never fails at its end because of where it writes; the writers themselves turn an
# ``OSError`` into the same one line (``writing``).

_BAD_PATH_ERRNOS = frozenset({errno.EACCES, errno.EPERM, errno.EROFS, errno.EISDIR, errno.ENOTDIR,
                              errno.EEXIST, errno.ENOENT, errno.ENAMETOOLONG, errno.ELOOP})


def _shown(path) -> str:
    """``path`` as text for a one-line message: quoted when it holds a newline or another
    unprintable character, its middle elided when it is longer than a line."""
    text = str(path)
    text = text if text.isprintable() else repr(text)
    return text if len(text) <= 160 else f"{text[:70]}...{text[-70:]}"


def _nearest_existing(p: Path) -> Path | None:
    # os.path.exists is False on any OSError: missing, unreadable, under a file, name too long
    return next((q for q in (p, *p.parents) if os.path.exists(q)), None)


def _limit(where: Path, key: str, fallback: int) -> int:
    try:
        return os.pathconf(where, key)
    except (OSError, ValueError):  # not a POSIX system, or no limit
        return fallback


def _output_problem(p: Path, folder: bool) -> str | None:
    """What stops ``p`` from being written as a file (``folder=False``) or filled as a folder;
    None when nothing does."""
    if "\0" in str(p):
        return "holds a NUL character"
    anchor = _nearest_existing(p)
    if anchor is None:
        return None
    if anchor == p and os.path.isdir(p) != folder:
        return "is a file; expected a folder" if folder else "is a folder; expected a file name"
    if anchor != p and not os.path.isdir(anchor):
        return f"is under {_shown(anchor)}, which is a file, not a folder"
    name_max = _limit(anchor, "PC_NAME_MAX", 255)
    longest = max((len(os.fsencode(part)) for part in p.parts), default=0)
    if longest > name_max:
        return f"a name in it is {longest} bytes long; this file system allows {name_max}"
    path_max = _limit(anchor, "PC_PATH_MAX", 4096)  # counts the terminating NUL
    if len(os.fsencode(str(p))) >= path_max:
        return f"is {len(os.fsencode(str(p)))} bytes long; this system allows {path_max - 1}"
    if anchor == p and not folder:
        return None if os.access(p, os.W_OK) else "is read-only"
    if not os.access(anchor, os.W_OK | os.X_OK):
        return f"no write permission in {_shown(anchor)}"
    return None


def check_output_file(path, name: str, suffixes: Iterable[str] | None = None) -> Path:
    """Refuse a file name that cannot be written, before any work is done.

    Parameters
    ----------
    path : str or Path
        The file to write (it need not exist; an existing file is overwritten, missing folders
        are created).
    name : str
        The option or argument it came from, named in the error (``"--out"``).
    suffixes : iterable of str, optional
        Lower-case suffixes with the dot (``(".pfm", ".png")``) for a writer that picks the format
        by suffix; compared case-insensitively.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        One line naming ``name``, the path and what is wrong: an existing folder, a path under a
        file, no write permission in the nearest existing folder, a name longer than the file
        system's ``NAME_MAX`` or a path longer than ``PATH_MAX``, or a suffix not in ``suffixes``.
    """
    p = Path(path)
    problem = _output_problem(p, folder=False)
    if problem is None and suffixes is not None:
        known = tuple(suffixes)
        if p.suffix.lower() not in known:
            problem = f"unknown suffix {p.suffix!r}; expected one of {', '.join(known)}"
    if problem is not None:
        raise InputError(f"{name} {_shown(p)}: {problem}")
    return p


def check_output_dir(path, name: str) -> Path:
    """Refuse a folder that cannot be created or written into, before any work is done.

    Parameters
    ----------
    path : str or Path
        The output folder (it need not exist; missing folders are created).
    name : str
        The option or argument it came from, named in the error (``"--out"``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        One line naming ``name``, the path and what is wrong: an existing file, a path under a
        file, no write permission, or a name or path too long for the file system.
    """
    p = Path(path)
    problem = _output_problem(p, folder=True)
    if problem is not None:
        raise InputError(f"{name} {_shown(p)}: {problem}")
    return p


@contextmanager
def writing(path, *, folder: bool = False):
    """Context of a writer: an ``OSError`` inside becomes one line naming ``path``.

    Parameters
    ----------
    path : str or Path
        The file (or, with ``folder=True``, the folder) being written.
    folder : bool
        Whether ``path`` is a folder.

    Yields
    ------
    Path
        ``path``.

    Raises
    ------
    InputError
        The path cannot be written (as :func:`check_output_file` words it, or the system's reason
        for a permission, missing-folder or name error).
    StereoSLAMError
        Any other failure of the system (a full disk, an I/O error): a run-time error, exit 1.
    """
    p = Path(path)
    try:
        yield p
    except OSError as exc:
        problem = _output_problem(p, folder)
        if problem is not None:
            raise InputError(f"cannot write {_shown(p)}: {problem}") from None
        where = f"{_shown(exc.filename)}: " if exc.filename and str(exc.filename) != str(p) else ""
        cls = InputError if exc.errno in _BAD_PATH_ERRNOS else StereoSLAMError
        raise cls(f"cannot write {_shown(p)}: {where}{exc.strerror or exc}") from None


# --- sizes and tuples of config values ----------------------------------------------------------
# Counts and thresholds without a natural upper limit still end in a kernel's machine integer: a
# larger value must be refused here, not overflow in numba or OpenCV.

#: The largest count, size or integer threshold a config field may hold (int32, OpenCV's ``int``).
KERNEL_INT_MAX = 2**31 - 1


def check_int_tuple(name: str, value, length: int, lo: int | None = None, hi: int | None = None,
                    *, odd: bool = False, items: tuple[str, ...] | None = None) -> tuple[int, ...]:
    """A fixed-length tuple of integer config values, each in ``lo..hi`` (and odd with ``odd``).

    Parameters
    ----------
    name : str
        The field's name, for messages (``"size"``); items are named ``name[i]``.
    value : sequence
        A tuple or list (not a string, an array of another length or a scalar).
    length : int
        The number of items expected.
    lo, hi : int, optional
        Inclusive bounds of every item.
    odd : bool
        Every item must be odd (window sides).
    items : tuple of str, optional
        What each item is, for messages (``("width", "height")`` names them ``"size width"``, ...).

    Returns
    -------
    tuple of int

    Raises
    ------
    ConfigError
        ``value`` is not a sequence of ``length`` items, or an item fails :func:`check_int` /
        :func:`check_odd`.
    """
    if isinstance(value, str | bytes) or not isinstance(value, tuple | list | np.ndarray) or len(value) != length:
        what = f" ({', '.join(items)})" if items else ""
        count = "a pair of" if length == 2 else length
        raise ConfigError(f"{name} must be {count} integers{what}{_range_text(lo, hi)}; got {_brief(value)}")
    check = check_odd if odd else check_int
    names = [f"{name} {items[i]}" if items else f"{name}[{i}]" for i in range(length)]
    return tuple(check(names[i], v, 1 if odd and lo is None else lo, hi) for i, v in enumerate(value))


def as_array(value, name: str) -> np.ndarray:
    """``np.asarray(value)``, with :class:`~stereoslam.errors.InputError` naming ``name`` for what
    numpy cannot make an array of (ragged nested lists, objects that fail in ``__array__``).

    Returns
    -------
    numpy.ndarray
    """
    try:
        return np.asarray(value)
    except (TypeError, ValueError) as exc:
        reason = " ".join(str(exc).split())[:100]
        raise InputError(f"{name} must be an array; got {type(value).__name__} ({reason})") from None

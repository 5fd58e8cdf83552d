"""Checks done at every public boundary, with messages that name what came.

Two families, in the manner of kornia's ``KORNIA_CHECK_*`` and pytransform3d's ``check_matrix``:

* **Config values** (``check_int``, ``check_odd``, ``check_float``, ``check_bool``,
  ``check_choice``): a field of a frozen config dataclass, a TOML value or a CLI option. Each takes
  the field's name and value, returns the value normalised to its Python type, and raises
  :class:`~stereoslam.errors.ConfigError` naming the field, what came and what was expected. A bool
  is never accepted as a number, and strings, NaN, inf, None or arrays never reach ``int()``.
* **Arrays** (``as_gray_u8``, ``check_same_shape``, ``check_finite``, ``check_transform``): raise
  :class:`~stereoslam.errors.InputError`.

Files that lie are a third kind, :class:`~stereoslam.errors.DatasetError`, raised by the readers.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable

import numpy as np

from stereoslam.errors import ConfigError, InputError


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
        raise ConfigError(f"{name} must be an integer{_range_text(lo, hi)}; got {value!r}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ConfigError(f"{name} must be an integer{_range_text(lo, hi)}; got {v}")
    return v


def check_odd(name: str, value, lo: int = 1, hi: int | None = None) -> int:
    """An odd integer config value in ``lo..hi`` (a window size)."""
    try:
        v = check_int(name, value, lo, hi)
    except ConfigError:
        v = None  # one message for every failure: the caller asked for an odd integer
    if v is None or v % 2 == 0:
        raise ConfigError(f"{name} must be an odd integer{_range_text(lo, hi)}; got {value!r}")
    return v


def check_float(name: str, value, lo: float | None = None, hi: float | None = None, *,
                lo_open: bool = False, hi_open: bool = False, finite: bool = True) -> float:
    """A real config value in the interval ``[lo, hi]`` (``lo_open``/``hi_open`` exclude a bound).

    Ints are accepted and returned as float; bools, strings and None are not; NaN never passes;
    inf passes only with ``finite=False``.
    """
    if not isinstance(value, numbers.Real) or isinstance(value, bool | np.bool_):
        raise ConfigError(f"{name} must be a number{_interval_text(lo, hi, lo_open, hi_open)}; got {value!r}")
    v = float(value)
    bad = math.isnan(v) or (finite and math.isinf(v))
    bad = bad or (lo is not None and (v < lo or (lo_open and v == lo)))
    bad = bad or (hi is not None and (v > hi or (hi_open and v == hi)))
    if bad:
        kind = "a finite number" if finite else "a number"
        raise ConfigError(f"{name} must be {kind}{_interval_text(lo, hi, lo_open, hi_open)}; got {value!r}")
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
        raise ConfigError(f"{name} must be true or false; got {value!r}")
    return bool(value)


def check_choice(name: str, value, choices: Iterable):
    """One of ``choices`` (compared with ``==``; unhashable values are refused, not raised)."""
    options = tuple(choices)
    try:
        ok = value in options
    except TypeError:
        ok = False
    if not ok:
        raise ConfigError(f"{name} must be one of {', '.join(map(repr, options))}; got {value!r}")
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

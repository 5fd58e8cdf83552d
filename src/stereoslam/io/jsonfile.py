"""Strict JSON: what every JSON file and ``--json`` output of the package is written with.

JSON has no NaN or infinity. Python's ``json`` writes them as bare ``NaN``/``Infinity`` tokens that
``jq``, JavaScript and most parsers reject, so the package writes ``null`` for them instead
(RFC 8259). numpy scalars and arrays become plain numbers and lists.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, is_dataclass
from pathlib import Path

import numpy as np

from stereoslam._validate import writing


def to_jsonable(obj):
    """A copy of ``obj`` that strict JSON can hold.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, dataclasses, numpy scalars and arrays, paths, numbers, strings.

    Returns
    -------
    object
        The same structure with NaN and infinities as ``None``, numpy values as Python values,
        dataclasses as dicts, paths and other objects as ``str``.

    Examples
    --------
    >>> to_jsonable({"ate": float("nan"), "n": np.int64(3), "xy": np.array([1.5, np.inf])})
    {'ate': None, 'n': 3, 'xy': [1.5, None]}
    """
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, (bool, int, str)):
        return obj
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(asdict(obj))
    return str(obj)


def dumps_json(obj, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj`` (``null`` for NaN and infinities).

    Parameters
    ----------
    obj : object
        Anything :func:`to_jsonable` takes.
    indent : int or None
        Indentation, as for :func:`json.dumps`.

    Returns
    -------
    str

    Examples
    --------
    >>> dumps_json({"bad2": float("nan")}, indent=None)
    '{"bad2": null}'
    """
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False)


def write_json(path, obj, indent: int | None = 2) -> Path:
    """Write ``obj`` to ``path`` as strict JSON with a trailing newline.

    Parameters
    ----------
    path : str or Path
        The file to write; missing parent folders are created.
    obj : object
        Anything :func:`to_jsonable` takes.
    indent : int or None
        Indentation.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        ``path`` cannot be written (a folder, under a file, no permission).
    """
    path = Path(path)
    text = dumps_json(obj, indent) + "\n"
    with writing(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return path

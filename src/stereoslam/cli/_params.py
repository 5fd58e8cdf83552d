"""``KEY=VALUE`` items of the command line: one syntax, one error, typed values.

Every repeatable ``KEY=VALUE`` option goes through :func:`split_item`: ``--param`` of
``stereoslam disparity``, ``features``, ``sparse`` and ``hw vectors`` (typed by
:func:`param_value`), and ``--set stage.param=value`` of ``stereoslam run`` (typed as TOML by
:func:`toml_value`). A malformed item raises one :class:`~stereoslam.errors.ConfigError` naming
the option and the item.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable

from stereoslam.errors import ConfigError

TRUE_WORDS = ("true", "yes", "on")
FALSE_WORDS = ("false", "no", "off")
NONE_WORDS = ("none", "null")


def split_item(text: str, option: str = "--param", form: str = "KEY=VALUE") -> tuple[str, str]:
    """Split one ``KEY=VALUE`` item at its first ``=``.

    Parameters
    ----------
    text : str
        The item as typed, e.g. ``"window=9"``.
    option : str
        The option it came from, named in the error (``"--param"``, ``"--set"``).
    form : str
        The expected form, named in the error (``"KEY=VALUE"``, ``"stage.param=value"``).

    Returns
    -------
    key : str
        The text before the first ``=``, stripped; never empty.
    raw : str
        The text after it, unchanged.

    Raises
    ------
    ConfigError
        ``text`` has no ``=`` or an empty key.
    """
    key, sep, raw = str(text).partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"{option} expects {form}; got {text!r}")
    return key.strip(), raw


def param_value(raw: str, *, none: bool = False) -> object:
    """Type one ``--param`` value.

    Parameters
    ----------
    raw : str
        The value as typed.
    none : bool
        Whether ``none`` / ``null`` mean ``None`` (block configs of ``stereoslam hw``, whose
        optional fields default to ``None``). Off elsewhere, where ``"none"`` is a mode name
        (``lr_check=none``).

    Returns
    -------
    object
        ``True`` for true/yes/on and ``False`` for false/no/off (any case), ``None`` as above, an
        ``int``, a ``float``, a ``(w, h)`` tuple of ints for ``9x7``, or else the stripped string.
    """
    text = raw.strip()
    low = text.lower()
    if low in TRUE_WORDS:
        return True
    if low in FALSE_WORDS:
        return False
    if none and low in NONE_WORDS:
        return None
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    parts = low.split("x")
    if len(parts) == 2 and all(p.isdigit() for p in parts):
        return int(parts[0]), int(parts[1])
    return text


def toml_value(raw: str) -> object:
    """Type one ``--set`` value as a TOML value; text that is not TOML stays a string.

    Parameters
    ----------
    raw : str
        The value as typed, e.g. ``32``, ``"sad"``, ``sad``, ``[9, 7]``.

    Returns
    -------
    object
        The TOML value (``int``, ``float``, ``bool``, ``str``, ``list``, ``dict``, ...), or ``raw``
        itself when it does not parse (so ``method=sad`` needs no quotes).
    """
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):  # deep nesting is not a value
        return raw


def parse_param(text: str, option: str = "--param", *, none: bool = False) -> tuple[str, object]:
    """One ``KEY=VALUE`` item -> ``(key, value)``.

    Parameters
    ----------
    text : str
        The item, e.g. ``"census-window=9x7"``.
    option : str
        The option the item came from (``--param``), named in the error.
    none : bool
        Whether a ``none`` / ``null`` value means ``None`` (see :func:`param_value`).

    Returns
    -------
    key : str
        The key with ``-`` turned into ``_`` (``census_window``), so it names a config field.
    value : object
        Typed by :func:`param_value`.

    Raises
    ------
    ConfigError
        The item is not ``KEY=VALUE``.
    """
    key, raw = split_item(text, option)
    return key.replace("-", "_"), param_value(raw, none=none)


def parse_params(items: Iterable[str] | None, option: str = "--param", *, none: bool = False) -> dict:
    """Repeated ``KEY=VALUE`` items -> a dict of config fields (a later key wins).

    Parameters
    ----------
    items : iterable of str or None
        The items as typer hands them (``None`` when the option was not given).
    option, none
        Passed to :func:`parse_param` for every item.

    Returns
    -------
    dict
        Field name -> typed value, as :func:`parse_param` makes them.

    Raises
    ------
    ConfigError
        An item is not ``KEY=VALUE``.
    """
    return dict(parse_param(text, option, none=none) for text in items or ())

"""The first checks of every text parser: files that lie get one line naming the file.

Calibrations, CSV logs, TOML and YAML configs all start here, so that a missing file, a folder,
an unreadable, binary or non-UTF-8 file, a file too large for its kind, invalid YAML or TOML, a
YAML tag and nesting deeper than the parser can recurse give one line naming the file (and the
line where there is one), in the class the caller names: :class:`~stereoslam.errors.DatasetError`
for data files, :class:`~stereoslam.errors.ConfigError` for configs. Messages never hold a
newline: text quoted from a file is ``repr``-ed, parser messages are folded onto one line.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from stereoslam.errors import DatasetError

#: Calibration and config files are small; a larger one is not what it claims (and a YAML or TOML
#: parser would take minutes on it).
MAX_CONFIG_BYTES = 16 << 20

#: No quantity in the files read here comes near this (pixels, metres, seconds since 1970 are at
#: most 1e10); arithmetic on larger values (the squares of a rotation check, f * B) overflows.
MAX_MAGNITUDE = 1e12

# Tags of YAML's core schema; anything else (``!!python/object/apply``, ``!!binary``, local ``!x``)
# builds objects no reader expects.
_CORE_TAGS = {f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "seq", "map")}


def yaml_loader():
    """libyaml's safe loader where PyYAML has it: it refuses nesting deeper than 1000 levels in
    milliseconds, where the pure-Python scanner takes minutes on 10^5 open brackets."""
    import yaml

    return getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def one_line(text, limit: int = 160) -> str:
    """``text`` with every run of whitespace (newlines included) as one space, cut to ``limit``."""
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 3] + "..."


def read_text(path, what: str, *, error=DatasetError, max_bytes: int | None = None) -> str:
    """The text of a UTF-8 file (a BOM is dropped), or one line saying why there is none.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file should be, for messages (``"KITTI calibration"``).
    error : type
        The exception class raised.
    max_bytes : int, optional
        Refuse larger files (before reading them).

    Returns
    -------
    str

    Raises
    ------
    error
        ``"{what} not found: {path}"``, a folder, an unreadable file, a file over ``max_bytes``, a
        byte sequence that is not UTF-8 or a NUL byte (a binary file); the message names the file
        and, where it applies, the line.
    """
    p = Path(path)
    if not p.is_file():
        if p.is_dir():
            raise error(f"{p} is a folder; expected a file ({what})")
        raise error(f"{what} not found: {p}")
    try:
        size = p.stat().st_size
        if max_bytes is not None and size > max_bytes:
            raise error(f"{p}: {size} bytes is too large for a {what} (at most {max_bytes})")
        raw = p.read_bytes()
    except OSError as exc:
        raise error(f"{p}: cannot read the {what} ({exc.strerror or exc})") from None
    nul = raw.find(b"\0")
    if nul >= 0:
        line = raw.count(b"\n", 0, nul) + 1
        raise error(f"{p} is a binary file (a NUL byte on line {line}); expected a {what}")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise error(f"{p}:{line}: not UTF-8 text (byte {raw[exc.start:exc.start + 1]!r} at offset {exc.start}); "
                    f"expected a {what}") from None


def number(text: str, where: str, field: str, *, integer: bool = False, lo=None, hi=None,
           error=DatasetError):
    """A finite number (or integer) written in a file, in ``[lo, hi]``.

    Parameters
    ----------
    text : str
        The token as written (``"1.5e3"``; integers also as ``"12.0"``).
    where : str
        ``"file:line"`` for messages.
    field : str
        The field's name for messages.
    integer : bool
        Require an integral value; returns ``int``.
    lo, hi : number, optional
        Inclusive bounds; a bound not given is ``-MAX_MAGNITUDE`` or ``MAX_MAGNITUDE``.
    error : type
        The exception class raised.

    Returns
    -------
    float or int

    Raises
    ------
    error
        Not a number, NaN or infinite, not integral (``integer``) or out of bounds; the message
        names ``where``, ``field``, what came and what was expected.
    """
    lo = -MAX_MAGNITUDE if lo is None else lo
    hi = MAX_MAGNITUDE if hi is None else hi
    try:
        v = int(text) if integer else float(text)
    except (TypeError, ValueError, OverflowError):
        try:  # "12.0" is an integer too, where a float holds it exactly
            v = float(text)
            v = int(v) if integer and v.is_integer() and abs(v) < 2**53 else v
        except (TypeError, ValueError, OverflowError):
            v = math.nan
    if (isinstance(v, float) and (integer or math.isnan(v))) or not lo <= v <= hi:
        kind = "an integer" if integer else "a finite number"
        lo, hi = (f"{b:g}" if isinstance(b, float) else b for b in (lo, hi))
        raise error(f"{where}: {field} must be {kind} in [{lo}, {hi}]; got {one_line(repr(text), 60)}")
    return v


def describe(value) -> str:
    """A short one-line account of a parsed value for messages: the ``repr`` of a scalar, the
    type and length of a container (whose ``repr`` could be huge, e.g. a YAML alias bomb)."""
    if isinstance(value, dict | list | tuple):
        return f"a {type(value).__name__} of {len(value)} items"
    return one_line(repr(value), 60)


def integer_value(value, where, field: str, *, lo=None, hi=None, error=DatasetError) -> int:
    """An integer field of a parsed document (YAML, JSON): an ``int`` or an integral float, never a
    bool or a string, in ``[lo, hi]`` where given.

    Parameters
    ----------
    value : object
        The parsed value.
    where : str or Path
        The file, for messages.
    field : str
        The field's name, for messages.
    lo, hi : int, optional
        Inclusive bounds.
    error : type
        The exception class raised.

    Returns
    -------
    int

    Raises
    ------
    error
        Anything else; the message names the file, the field, what came and what was expected.
    """
    ok = isinstance(value, int) and not isinstance(value, bool)
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        value, ok = int(value), True
    if not ok or (lo is not None and value < lo) or (hi is not None and value > hi):
        bounds = f" in [{lo}, {hi}]" if lo is not None and hi is not None else f" >= {lo}" if lo is not None else ""
        raise error(f"{where}: {field} must be an integer{bounds}; got {describe(value)}")
    return value


def _mark(exc) -> str:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    return f":{mark.line + 1}" if mark is not None else ""


def check_yaml_tags(text: str, where, *, allowed=(), error=DatasetError) -> None:
    """Refuse YAML tags outside the core schema (and ``allowed``) with one line naming the tag.

    The YAML scanner reads tokens without building anything, so this is safe on any text;
    text it cannot scan is left to the parser, which reports it.

    Parameters
    ----------
    text : str
        YAML (an OpenCV ``%YAML:1.0`` first line is skipped).
    where : str or Path
        The file, for messages.
    allowed : iterable of str
        Further tags accepted as written (``"!!opencv-matrix"``).
    error : type
        The exception class raised.

    Raises
    ------
    error
        ``"{where}:{line}: YAML tag '!!python/object/apply:os.system' is not allowed ..."``.
    """
    import yaml

    if text.startswith("%YAML:"):  # OpenCV's header is no YAML directive; keep the line count
        text = "\n" + text.partition("\n")[2]
    allowed = set(allowed)
    try:
        for tok in yaml.scan(text, Loader=yaml_loader()):
            if not isinstance(tok, yaml.TagToken):
                continue
            handle, suffix = tok.value
            tag = f"{handle or ''}{suffix}" if handle else f"!<{suffix}>"
            full = f"tag:yaml.org,2002:{suffix}" if handle == "!!" else suffix
            if tag not in allowed and full not in _CORE_TAGS:
                raise error(f"{where}:{tok.start_mark.line + 1}: YAML tag {one_line(tag, 60)!r} is not allowed; "
                            "expected plain YAML (maps, lists, numbers, strings)")
    except yaml.YAMLError:
        return


def load_yaml(text: str, where, *, allowed_tags=(), error=DatasetError):
    """Parse YAML safely: tags outside the core schema, syntax errors and deep nesting give one line.

    Parameters
    ----------
    text : str
        The YAML text (an OpenCV ``%YAML:1.0`` first line is tolerated).
    where : str or Path
        The file, for messages.
    allowed_tags : iterable of str
        Tags accepted besides the core schema (see :func:`check_yaml_tags`).
    error : type
        The exception class raised.

    Returns
    -------
    object
        What ``yaml.safe_load`` gives: dicts, lists, numbers, strings, None.

    Raises
    ------
    error
        A forbidden tag (named), invalid YAML (line and the parser's reason) or nesting too deep.
    """
    import yaml

    check_yaml_tags(text, where, allowed=allowed_tags, error=error)
    if text.startswith("%YAML:"):
        text = "\n" + text.partition("\n")[2]
    try:
        return yaml.load(text, Loader=yaml_loader())  # noqa: S506 - a safe loader
    except yaml.YAMLError as exc:
        reason = getattr(exc, "problem", None) or exc
        raise error(f"{where}{_mark(exc)}: not valid YAML ({one_line(reason, 100)})") from None
    except RecursionError:
        raise error(f"{where}: YAML nested too deeply to be read") from None


def load_toml(path, what: str, *, error) -> dict:
    """Read a TOML file: missing, binary, non-UTF-8, invalid or too deeply nested give one line.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What it should be, for messages (``"pipeline file"``).
    error : type
        The exception class raised (:class:`~stereoslam.errors.ConfigError` for configs).

    Returns
    -------
    dict
        The document.

    Raises
    ------
    error
        As :func:`read_text`, or ``"{path}: not valid TOML (...)"``.
    """
    import tomllib

    text = read_text(path, what, error=error, max_bytes=MAX_CONFIG_BYTES)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        where = re.search(r"\(at line (\d+)", str(exc))
        raise error(f"{path}{':' + where.group(1) if where else ''}: not valid TOML ({one_line(exc, 100)})") from None
    except RecursionError:
        raise error(f"{path}: TOML nested too deeply to be a {what}") from None

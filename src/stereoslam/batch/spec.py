"""The grid spec of ``stereoslam batch``: a TOML file, read into one :class:`BatchTask` per cell.

Example::

    sources = ["../shared/data/real/middlebury2003/*", "sim:room?frames=100&seed={0..3}"]
    task = "stereo-eval"          # or a program: "vo", "slam", "fastslam", "disparity", ...
    [grid]
    method = ["sgm", "census"]
    max_disparity = [80]

Keys (no others are allowed):

``sources``
    A list of strings. Brace forms expand first: ``{0..3}`` is 0, 1, 2, 3 (``{00..15}`` keeps the
    zero padding), ``{a,b}`` is a and b; several braces give every combination. A string that
    starts with a scheme (``sim:``, ``landmarks:``, ``middlebury:``, ``rosbag:``, ...) is a source
    spec used as it stands. Any other string is a path, relative to the spec file's folder, and
    a glob (``*``, ``?``, ``[...]``; ``DIR#NN`` names a KITTI sequence); one that matches nothing
    is an error. For ``stereo-eval`` each matched folder is walked for scenes
    (:func:`~stereoslam.stereo.dataset_eval.find_scenes`): one task per scene, and a spec is one
    task over all its frames; for the other tasks each path or spec is one task.
``task``
    One of :func:`~stereoslam.batch.tasks.task_names`.
``[grid]``
    Parameter -> list of values (always a list, so that ``census_window = [[9, 7], [5, 5]]``
    sweeps two windows). The tasks are every source times every combination of the values, in
    the order written.
"""

from __future__ import annotations

import glob
import hashlib
import itertools
import os
import re
from dataclasses import dataclass
from pathlib import Path

from stereoslam.batch.tasks import BatchTask, TaskKind, task_kind
from stereoslam.errors import ConfigError, DatasetError
from stereoslam.io.jsonfile import dumps_json

#: the keys a spec may have
SPEC_KEYS = ("sources", "task", "grid")
#: columns of the results table that a grid key may not take
RESERVED = ("source", "status", "error", "task_id", "seconds", "worker", "finished")

_BRACE = re.compile(r"\{([^{}]*)\}")
_RANGE = re.compile(r"(-?\d+)\.\.(-?\d+)")
_SCHEME = re.compile(r"^[a-z][a-z0-9_-]+:")


@dataclass(frozen=True)
class BatchSpec:
    """A read and checked spec.

    Attributes
    ----------
    path : Path
        The TOML file.
    kind : TaskKind
        What each task runs.
    sources : tuple of str
        The ``sources`` strings as written.
    grid : dict
        Grid key -> tuple of values, in the file's order.
    tasks : tuple of BatchTask
        Every cell, each once, sources first (in expansion order), then grid combinations.
    """

    path: Path
    kind: TaskKind
    sources: tuple
    grid: dict
    tasks: tuple

    @property
    def grid_keys(self) -> list[str]:
        return list(self.grid)


def expand_braces(text: str) -> list[str]:
    """Expand ``{A..B}`` integer ranges and ``{a,b,c}`` lists, every combination in order.

    Parameters
    ----------
    text : str
        E.g. ``"sim:room?seed={0..3}"``.

    Returns
    -------
    list of str
        ``["sim:room?seed=0", ..., "sim:room?seed=3"]``; ``[text]`` without braces. A range
        written with a leading zero (``{00..15}``) pads to its width; ``{3..0}`` counts down.

    Raises
    ------
    ConfigError
        A brace that is neither a range nor a list.
    """
    m = _BRACE.search(text)
    if m is None:
        return [text]
    body = m.group(1)
    r = _RANGE.fullmatch(body)
    if r is not None:
        a, b = int(r.group(1)), int(r.group(2))
        width = len(r.group(1)) if len(r.group(1)) > 1 and r.group(1).startswith("0") else 0
        items = [f"{i:0{width}d}" for i in range(a, b + (1 if b >= a else -1), 1 if b >= a else -1)]
    elif "," in body:
        items = body.split(",")
    else:
        raise ConfigError(f"source {text!r}: {{{body}}} is neither a range {{A..B}} nor a list {{a,b}}")
    return [x for item in items for x in expand_braces(text[:m.start()] + item + text[m.end():])]


def _paths(pattern: str, base: Path) -> list[str]:
    """Absolute paths a source pattern matches (``DIR#NN``: the glob is on ``DIR``)."""
    path, hash_, seq = pattern.partition("#")
    full = os.path.normpath(os.path.join(base, os.path.expanduser(path)))
    hits = sorted(glob.glob(full)) if glob.has_magic(full) else [full] if os.path.exists(full) else []
    return [h + hash_ + seq for h in hits]


def _task_id(task: str, source: str, params: dict) -> str:
    text = dumps_json({"task": task, "source": source, "params": {k: params[k] for k in sorted(params)}}, indent=None)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _sources(kind: TaskKind, patterns: list[str], base: Path) -> list[tuple[str, str | None, str | None]]:
    """``(source, root, scene)`` of every source, each once, in order."""
    out: dict[str, tuple] = {}
    for pattern in patterns:
        for text in expand_braces(pattern):
            if _SCHEME.match(text):
                if text.startswith("sim:"):  # checked here: a typo fails before anything runs
                    from stereoslam.sim.source import parse_sim_spec

                    parse_sim_spec(text)
                out.setdefault(text, (text, None, None))
                continue
            hits = _paths(text, base)
            if not hits:
                raise DatasetError(f"source {text!r} matches nothing (looked for {os.path.join(base, text)})")
            for hit in hits:
                if not kind.per_scene:
                    out.setdefault(hit, (hit, None, None))
                    continue
                from stereoslam.stereo.dataset_eval import find_scenes

                for ref in find_scenes(hit):
                    # a scene folder walked on its own is named after itself
                    src = hit if ref.name == Path(hit).name else os.path.join(hit, ref.name)
                    out.setdefault(src, (src, hit, ref.name))
    return list(out.values())


def _grid(doc, where: str) -> dict:
    grid = doc.get("grid")
    if grid is None or grid == {}:
        raise ConfigError(f"{where}: the [grid] is empty; give at least one key with a list of values, "
                          "e.g. method = [\"sgm\"]")
    if not isinstance(grid, dict):
        raise ConfigError(f"{where}: grid must be a table [grid] of key = [values]; got {grid!r}")
    for k, v in grid.items():
        if not isinstance(v, list):
            raise ConfigError(f"{where}: grid.{k} must be a list of values, e.g. {k} = "
                              f"[{dumps_json(v, indent=None)}]; got {v!r}")
        if not v:
            raise ConfigError(f"{where}: grid.{k} is an empty list; give at least one value")
        if k in RESERVED:
            raise ConfigError(f"{where}: grid key {k!r} is a column of the results table; reserved: "
                              f"{', '.join(RESERVED)}")
    return {k: tuple(v) for k, v in grid.items()}


def load_spec(path) -> BatchSpec:
    """Read and check a batch spec (see the module docstring).

    Every cell's parameters are checked with the task's own configuration (an unknown field, an
    impossible value) before anything runs.

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    BatchSpec

    Raises
    ------
    ConfigError
        Not TOML, an unknown key, a missing or unknown ``task``, no sources, an empty grid or
        grid list, a bad brace, a bad cell; each message names the key.
    DatasetError
        The file is missing, or a source path matches nothing.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"batch spec not found: {path}")
    from stereoslam.io._text import load_toml

    doc = load_toml(path, "batch spec", error=ConfigError)  # binary, deep nesting, bad TOML: one line
    unknown = [k for k in doc if k not in SPEC_KEYS]
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {', '.join(map(repr, unknown))}; a spec has {', '.join(SPEC_KEYS)}")
    if "task" not in doc:
        raise ConfigError(f"{path}: no task; set task = \"stereo-eval\" (or a program, e.g. \"vo\")")
    kind = task_kind(doc["task"])
    sources = doc.get("sources")
    if not isinstance(sources, list) or not sources or not all(isinstance(s, str) and s for s in sources):
        raise ConfigError(f"{path}: sources must be a non-empty list of strings (paths, globs or specs); "
                          f"got {sources!r}")
    grid = _grid(doc, str(path))
    clash = sorted(set(grid) & set(kind.metric_names))
    if clash:
        raise ConfigError(f"{path}: grid key(s) {', '.join(clash)} are metrics of task {kind.name!r}")
    cells = [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]
    for cell in cells:
        try:
            kind.check(cell)
        except ConfigError as exc:
            raise ConfigError(f"{path}: grid cell {dumps_json(cell, indent=None)}: {exc}") from exc
    tasks = [BatchTask(_task_id(kind.name, src, cell), kind.name, src, cell, root, scene)
             for src, root, scene in _sources(kind, sources, path.resolve().parent) for cell in cells]
    return BatchSpec(path, kind, tuple(sources), grid, tuple(tasks))

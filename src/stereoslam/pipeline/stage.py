"""The stage interface, the stage registry, and stage parameter validation.

A stage is a class with a ``name``, the record fields it ``requires`` and ``provides``, a frozen
``Params`` dataclass (defaults from the papers), and ``process(record) -> record``. Stages are
registered by name with :func:`register_stage` and built from configuration dicts with
:func:`make_stage`, which rejects unknown stages and parameters by name.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from stereoslam.errors import ConfigError
from stereoslam.io.commit import track
from stereoslam.pipeline.record import FrameRecord


@dataclass
class RunContext:
    """What a stage may know about the run: where outputs go, and the source (for what it carries
    beside the frames, e.g. the simulator's wheel odometry and camera mount)."""

    out_dir: Path | None = None
    source: object = None
    frame_count: int | None = None


class Stage:
    """Base class of every pipeline stage."""

    name: ClassVar[str] = ""
    requires: ClassVar[tuple[str, ...]] = ()
    provides: ClassVar[tuple[str, ...]] = ()
    #: True for stages that only write files (they add nothing to the record).
    sink: ClassVar[bool] = False
    #: True for stages whose output depends on earlier frames (a filter, a map): a resumed run
    #: (``stereoslam run --resume``) feeds them the committed frames again before it goes on.
    stateful: ClassVar[bool] = False

    @dataclass(frozen=True)
    class Params:
        pass

    def __init__(self, params=None):
        self.params = params if params is not None else self.Params()
        self.ctx: RunContext | None = None

    def start(self, ctx: RunContext) -> None:
        """Called once before the first frame this stage sees.

        Parameters
        ----------
        ctx : RunContext
            The run's output folder and source.
        """
        self.ctx = ctx

    def process(self, rec: FrameRecord) -> FrameRecord:  # pragma: no cover - abstract
        """Process one frame: read the fields of :attr:`requires`, set those of :attr:`provides`.

        Parameters
        ----------
        rec : FrameRecord

        Returns
        -------
        FrameRecord
            ``rec`` itself, updated.
        """
        raise NotImplementedError

    def finish(self) -> dict:
        """Called once at the end of the run (also after an interruption).

        Returns
        -------
        dict
            A JSON-serialisable summary for ``summary.json`` (empty by default).
        """
        return {}

    def writes(self, rec: FrameRecord, every: int = 1) -> bool:
        """Whether this stage writes files for frame ``rec``.

        Parameters
        ----------
        rec : FrameRecord
        every : int
            Write one frame in every ``every``.

        Returns
        -------
        bool
            True when the run has an output folder and ``rec.index`` is a multiple of ``every``.
        """
        return self.ctx is not None and self.ctx.out_dir is not None and rec.index % every == 0

    def out_path(self, *parts: str) -> Path | None:
        """A path inside the run's output folder (its parent folders created).

        Parameters
        ----------
        *parts : str
            Path components below the output folder.

        Returns
        -------
        Path or None
            ``None`` when the run has no output folder.
        """
        if self.ctx is None or self.ctx.out_dir is None:
            return None
        p = Path(self.ctx.out_dir).joinpath(*parts)
        p.parent.mkdir(parents=True, exist_ok=True)
        return p


class LineFile:
    """A sink's text file: opened at its first write, flushed after every write and closed by
    :meth:`close`, so that an interrupted run leaves every line up to the last finished frame.
    The run folder's commit record tracks it (:func:`stereoslam.io.commit.track`): a resumed run
    appends to its committed part.

    Parameters
    ----------
    mode : {"w", "a"}
        ``open`` mode at the first write: ``"a"`` where several stages append to one file.
    header : str
        Written once, right after opening (a CSV header line with its newline).
    """

    def __init__(self, mode: str = "w", header: str = ""):
        self._mode, self._header, self._fh = mode, header, None

    def write(self, path: Path, text: str) -> None:
        """Append ``text`` (whole lines, newlines included) to ``path`` and flush.

        Parameters
        ----------
        path : Path
            The file; used only by the first call, which opens it.
        text : str
            One frame's lines.
        """
        if self._fh is None:
            resumed = track(path)
            self._fh = open(path, "a" if resumed else self._mode)
            if not resumed:
                self._fh.write(self._header)
        self._fh.write(text)
        self._fh.flush()

    def close(self) -> None:
        """Close the file if it was ever opened."""
        if self._fh is not None:
            self._fh.close()


_REGISTRY: dict[str, type[Stage]] = {}


def register_stage(cls: type[Stage]) -> type[Stage]:
    """Class decorator adding a stage to the registry under ``cls.name``.

    Parameters
    ----------
    cls : type of Stage

    Returns
    -------
    type of Stage
        ``cls`` itself.
    """
    if not cls.name:
        raise TypeError(f"{cls.__name__} has no name")
    _REGISTRY[cls.name] = cls
    return cls


def _load_builtin_stages() -> None:
    # Importing the stage modules registers them; the algorithms they wrap load lazily.
    from stereoslam.pipeline import sinks, stages_slam, stages_vision  # noqa: F401

    try:
        from stereoslam.pipeline import stages_robot  # noqa: F401
    except ImportError:  # pragma: no cover - robocup/landmarks missing from a trimmed build
        pass


def known_stages() -> dict[str, type[Stage]]:
    """Every registered stage (the built-in ones loaded first).

    Returns
    -------
    dict of str to type of Stage
        Name -> stage class, sorted by name.
    """
    _load_builtin_stages()
    return dict(sorted(_REGISTRY.items()))


def make_stage(name: str, options: dict | None = None, where: str = "") -> Stage:
    """Build a stage from its name and a dict of parameters.

    Parameters
    ----------
    name : str
        A registered stage name (see :func:`known_stages`).
    options : dict, optional
        Fields of the stage's ``Params``.
    where : str
        Where the options came from, for the error message (e.g. ``"program 'sad'"``).

    Returns
    -------
    Stage

    Raises
    ------
    ConfigError
        Unknown stage (lists the known ones), unknown parameter (lists the allowed ones), or a
        value the stage's ``Params`` rejects.
    """
    stages = known_stages()
    at = f" in {where}" if where else ""
    if name not in stages:
        raise ConfigError(f"unknown stage {name!r}{at}; known stages: {', '.join(stages)}")
    cls = stages[name]
    options = dict(options or {})
    allowed = [f.name for f in dataclasses.fields(cls.Params)]
    bad = [k for k in options if k not in allowed]
    if bad:
        raise ConfigError(
            f"stage {name!r}{at} has no parameter {bad[0]!r}; allowed: {', '.join(allowed) or 'none'}"
        )
    try:
        params = cls.Params(**options)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"stage {name!r}{at}: {exc}") from exc
    return cls(params)


def check_order(stages: list[Stage], available: set[str], source_name: str = "the source") -> None:
    """Check that every stage's inputs come from the source or from earlier stages.

    Parameters
    ----------
    stages : list of Stage
        In run order.
    available : set of str
        Record fields the source provides (:func:`stereoslam.pipeline.runner.source_fields`).
    source_name : str
        How the error names the source.

    Raises
    ------
    ConfigError
        A stage needs a field nothing before it provides; the message names both.
    """
    have = set(available)
    for i, st in enumerate(stages):
        missing = [r for r in st.requires if r not in have]
        if missing:
            producers = sorted({s.name for s in known_stages().values() if missing[0] in s.provides})
            hint = f"; put one of [{', '.join(producers)}] before it" if producers else ""
            if missing[0] == "rig":
                hint = f"; {source_name} has no calibration: pass a rig file (--rig rig.yaml)"
            raise ConfigError(
                f"stage {st.name!r} (position {i + 1}) needs {missing[0]!r}, which neither "
                f"{source_name} nor an earlier stage provides{hint}"
            )
        have.update(st.provides)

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

    @dataclass(frozen=True)
    class Params:
        pass

    def __init__(self, params=None):
        self.params = params if params is not None else self.Params()
        self.ctx: RunContext | None = None

    def start(self, ctx: RunContext) -> None:
        """Called once before the first frame this stage sees."""
        self.ctx = ctx

    def process(self, rec: FrameRecord) -> FrameRecord:  # pragma: no cover - abstract
        raise NotImplementedError

    def finish(self) -> dict:
        """Called once at the end of the run (also after an interruption); returns a summary."""
        return {}

    def writes(self, rec: FrameRecord, every: int = 1) -> bool:
        """True when the run has an output folder and frame ``rec`` is one of every ``every``."""
        return self.ctx is not None and self.ctx.out_dir is not None and rec.index % every == 0

    def out_path(self, *parts: str) -> Path | None:
        if self.ctx is None or self.ctx.out_dir is None:
            return None
        p = Path(self.ctx.out_dir).joinpath(*parts)
        p.parent.mkdir(parents=True, exist_ok=True)
        return p


_REGISTRY: dict[str, type[Stage]] = {}


def register_stage(cls: type[Stage]) -> type[Stage]:
    """Class decorator adding a stage to the registry under ``cls.name``."""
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
    """Name -> stage class of every registered stage."""
    _load_builtin_stages()
    return dict(sorted(_REGISTRY.items()))


def make_stage(name: str, options: dict | None = None, where: str = "") -> Stage:
    """Build a stage from its name and a dict of parameters.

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
    """Raise :class:`ConfigError` unless every stage's inputs come from the source or earlier stages."""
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

"""Pipelines described in TOML, with CLI overrides.

::

    source = "sim:room?frames=200&size=320x240"
    program = "features"            # a built-in program ...
    # stages = ["rectify", "disparity", "write_disparity"]   # ... or an explicit stage list
    programs = ["features", "vo"]   # programs the run may switch to
    max_frames = 200

    [disparity]                     # parameters of a stage, by stage name
    method = "sad"
    max_disparity = 48

Overrides: ``--set disparity.method=sad`` (values parsed as TOML, else taken as strings).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from stereoslam.cli._params import split_item, toml_value
from stereoslam.errors import ConfigError
from stereoslam.pipeline.programs import PROGRAMS, Program, get_program

TOP_KEYS = ("source", "program", "stages", "programs", "max_frames", "rig", "control_file", "resolved")


@dataclass(frozen=True)
class PipelineConfig:
    """A whole run: source, the programs it may run, and per-stage parameter overrides."""

    source: str | None = None
    program: str = "disparity"
    programs: dict = field(default_factory=dict)  # name -> Program
    max_frames: int | None = None
    rig: str | None = None
    control_file: str | None = None
    stage_options: dict = field(default_factory=dict)  # stage name -> {param: value}

    def to_toml(self) -> str:
        """The exact configuration, as TOML, for the run's output folder.

        It loads back with :func:`load_config`; the ``[resolved.<program>]`` tables record every
        stage of every program with the parameters it actually ran with.

        Returns
        -------
        str
            The TOML text.
        """
        lines = []
        for k in ("source", "program", "max_frames", "rig", "control_file"):
            v = getattr(self, k)
            if v is not None:
                lines.append(f"{k} = {_toml_value(v)}")
        if self.program == "custom" and "custom" in self.programs:
            lines.append(f"stages = {_toml_value([s for s, _ in self.programs['custom'].stages])}")
        lines.append(f"programs = {_toml_value([n for n in self.programs if n != 'custom'])}")
        for name, opts in self.stage_options.items():
            lines += ["", f"[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in opts.items()]
        for name, prog in self.programs.items():
            lines += ["", f"[resolved.{name}]", f"description = {_toml_value(prog.description)}", "stages = ["]
            for st, opts in prog.stages:
                merged = {**opts, **self.stage_options.get(st, {})}
                lines.append(f"  {{ name = {_toml_value(st)}, options = {_toml_value(merged)} }},")
            lines.append("]")
        return "\n".join(lines) + "\n"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if v is None:
        return '""'
    return _toml_value(str(v))


def parse_override(text: str) -> tuple[str, str, object]:
    """One ``--set`` override ``"stage.param=value"`` -> ``(stage, param, value)``.

    Parameters
    ----------
    text : str
        The override as typed, e.g. ``"disparity.max_disparity=32"``.

    Returns
    -------
    stage, param : str
        The stage name and its option.
    value : object
        The value parsed as TOML; text that is not TOML (``sad``) stays a string.

    Raises
    ------
    ConfigError
        ``text`` is not ``stage.param=value``.
    """
    key, raw = split_item(text, "--set", "stage.param=value")
    stage, dot, param = key.partition(".")
    if not dot or not stage or not param:
        raise ConfigError(f"--set expects stage.param=value; got {text!r}")
    return stage, param, toml_value(raw)


def load_config(path: str | Path | None = None, *, overrides=(), program: str | None = None,
                stages: list[str] | None = None, source: str | None = None,
                max_frames: int | None = None) -> PipelineConfig:
    """Read a TOML pipeline file (optional) and apply CLI values on top.

    Parameters
    ----------
    path : str or Path, optional
        The pipeline file (see the module docstring); ``None`` starts from the defaults.
    overrides : iterable of str
        ``--set`` items ``"stage.param=value"`` (see :func:`parse_override`), applied after the
        file's ``[stage]`` tables.
    program : str, optional
        Program to run, overriding the file's ``program``.
    stages : list of str, optional
        An explicit stage list (the program ``custom``), overriding the file's ``stages``.
    source : str, optional
        Source spec for :func:`stereoslam.io.sources.open_source`, overriding the file's.
    max_frames : int, optional
        Stop after this many frames, overriding the file's.

    Returns
    -------
    PipelineConfig
        The run's source, programs and per-stage options.

    Raises
    ------
    ConfigError
        Unknown top-level keys, unknown programs, malformed stage lists or overrides; the message
        names the key and the allowed values.
    """
    doc: dict = {}
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"pipeline file not found: {p}")
        try:
            doc = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{p}: not valid TOML ({exc})") from exc
    from stereoslam.pipeline.stage import known_stages

    stage_names = set(known_stages())
    for k, v in doc.items():
        if k in TOP_KEYS:
            continue
        if k in stage_names and isinstance(v, dict):
            continue
        raise ConfigError(
            f"unknown key {k!r} in the pipeline file; allowed: {', '.join(TOP_KEYS)} or a [stage] table "
            f"named after a stage ({', '.join(sorted(stage_names))})"
        )
    stage_options = {k: dict(v) for k, v in doc.items() if k in stage_names}
    for text in overrides:
        st, param, value = parse_override(text)
        if st not in stage_names:
            known = ", ".join(sorted(stage_names))
            raise ConfigError(f"override {text!r}: unknown stage {st!r}; known stages: {known}")
        stage_options.setdefault(st, {})[param] = value

    stages = stages if stages is not None else doc.get("stages")
    chosen = program or doc.get("program")
    programs: dict[str, Program] = {}
    if stages is not None:
        if not isinstance(stages, list) or not all(isinstance(s, str) for s in stages) or not stages:
            raise ConfigError(f"stages must be a non-empty list of stage names; got {stages!r}")
        programs["custom"] = Program("custom", "stages given in the configuration", tuple((s, {}) for s in stages))
        chosen = chosen if chosen and chosen != "custom" and chosen in PROGRAMS else "custom"
    chosen = chosen or "disparity"
    extra = [n for n in doc.get("programs", []) if n != "custom"] if isinstance(doc.get("programs", []), list) \
        else doc.get("programs")
    if not isinstance(extra, list):
        raise ConfigError(f"programs must be a list of program names; got {extra!r}")
    for name in [chosen, *extra]:
        if name not in programs:
            programs[name] = get_program(name)
    mf = max_frames if max_frames is not None else doc.get("max_frames")
    if mf is not None and (not isinstance(mf, int) or mf < 1):
        raise ConfigError(f"max_frames must be a positive integer; got {mf!r}")
    return PipelineConfig(
        source=source or doc.get("source"), program=chosen, programs=programs, max_frames=mf,
        rig=doc.get("rig"), control_file=doc.get("control_file"), stage_options=stage_options,
    )

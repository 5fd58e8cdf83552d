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

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from stereoslam._validate import check_bool, check_float, check_int
from stereoslam.cli._params import split_item, toml_value
from stereoslam.errors import ConfigError
from stereoslam.io._text import describe, load_toml
from stereoslam.pipeline.programs import PROGRAMS, Program, get_program

TOP_KEYS = ("source", "program", "stages", "programs", "max_frames", "rig", "control_file", "resolved")
_TEXT_KEYS = ("source", "program", "rig", "control_file")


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
        A missing, binary, non-UTF-8 or invalid TOML file, unknown top-level keys, unknown
        programs, malformed stage lists or overrides, or a value of the wrong type (a stage
        option is typed by its stage's ``Params`` field: int, float, bool, str or table); the
        message names the file, the key, what came and what was expected.
    """
    doc: dict = {}
    at = ""
    if path is not None:
        doc = load_toml(path, "pipeline file", error=ConfigError)
        at = f"{path}: "
    from stereoslam.pipeline.stage import known_stages

    stages_known = known_stages()
    for k, v in doc.items():
        if k in stages_known and not isinstance(v, dict):
            raise ConfigError(f"{at}[{k}] must be a table of the {k} stage's parameters; got {describe(v)}")
        if k not in TOP_KEYS and k not in stages_known:
            raise ConfigError(
                f"{at}unknown key {k!r} in the pipeline file; allowed: {', '.join(TOP_KEYS)} or a [stage] table "
                f"named after a stage ({', '.join(sorted(stages_known))})"
            )
    for k in _TEXT_KEYS:
        if k in doc and (not isinstance(doc[k], str) or not doc[k]):
            raise ConfigError(f"{at}{k} must be a non-empty string; got {describe(doc[k])}")
    stage_options = {k: _typed_options(stages_known[k], v, at) for k, v in doc.items() if k in stages_known}
    for text in overrides:
        st, param, value = parse_override(text)
        if st not in stages_known:
            known = ", ".join(sorted(stages_known))
            raise ConfigError(f"override {text!r}: unknown stage {st!r}; known stages: {known}")
        stage_options.setdefault(st, {}).update(_typed_options(stages_known[st], {param: value}, "--set "))

    stages = stages if stages is not None else doc.get("stages")
    chosen = program or doc.get("program")
    programs: dict[str, Program] = {}
    if stages is not None:
        if not isinstance(stages, list) or not stages or not all(isinstance(s, str) for s in stages):
            raise ConfigError(f"{at}stages must be a non-empty list of stage names; got {_first_bad(stages)}")
        programs["custom"] = Program("custom", "stages given in the configuration", tuple((s, {}) for s in stages))
        chosen = chosen if chosen and chosen != "custom" and chosen in PROGRAMS else "custom"
    chosen = chosen or "disparity"
    extra = doc.get("programs", [])
    if not isinstance(extra, list) or not all(isinstance(n, str) for n in extra):
        raise ConfigError(f"{at}programs must be a list of program names; got {_first_bad(extra)}")
    for name in [chosen, *(n for n in extra if n != "custom")]:
        if name not in programs:
            try:
                programs[name] = get_program(name)
            except ConfigError as exc:
                raise ConfigError(f"{at if name != program else ''}{exc}") from None
    mf = max_frames if max_frames is not None else doc.get("max_frames")
    if mf is not None:
        mf = check_int(f"{at if max_frames is None else ''}max_frames", mf, lo=1)
    return PipelineConfig(
        source=source or doc.get("source"), program=chosen, programs=programs, max_frames=mf,
        rig=doc.get("rig"), control_file=doc.get("control_file"), stage_options=stage_options,
    )


def _first_bad(names) -> str:
    """What is wrong with a list that should hold names: the list itself, or its first non-name."""
    bad = [n for n in names if not isinstance(n, str)] if isinstance(names, list) else []
    return f"{describe(bad[0])} in it" if bad else describe(names)


def _typed_options(stage_cls, options: dict, where: str) -> dict:
    """``options`` of a stage, each checked against its ``Params`` field's type (int, float, bool,
    str, table; ``X | None`` the same), so that ``step = "x"`` or ``params = 5`` is one line naming
    the key, the value and the type, not an error deep inside the stage; unknown names pass through
    for :func:`~stereoslam.pipeline.stage.make_stage`, which lists the allowed ones."""
    types = {f.name: f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
             for f in dataclasses.fields(stage_cls.Params)}
    out = {}
    for key, value in options.items():
        name = f"{where}{stage_cls.name}.{key}"
        kind = types.get(key, "").removesuffix(" | None")
        if kind == "int":
            value = check_int(name, value)
        elif kind == "float":
            value = check_float(name, value)
        elif kind == "bool":
            value = check_bool(name, value)
        elif kind in ("str", "dict") and not isinstance(value, str if kind == "str" else dict):
            raise ConfigError(f"{name} must be {'a string' if kind == 'str' else 'a table'}; got {describe(value)}")
        out[key] = value
    return out

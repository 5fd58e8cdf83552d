"""The one call behind ``stereoslam run``: build the configuration, open the source, run."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from stereoslam.errors import ConfigError
from stereoslam.pipeline.config import load_config
from stereoslam.pipeline.runner import Pipeline, RunSummary


class _RigOverride:
    """Wraps a source to attach a rig read from a file to every pair."""

    def __init__(self, source, rig):
        self._source, self.rig, self.name = source, rig, getattr(source, "name", "source")

    def __len__(self):
        return len(self._source)

    def __iter__(self):
        for pair in self._source:
            pair.rig = self.rig
            yield pair

    def close(self):
        if hasattr(self._source, "close"):
            self._source.close()


def run_pipeline(*, source=None, program=None, config_path=None, stages=None, overrides=(), also=(),
                 rig=None, out_dir=None, max_frames=None, control_file=None, progress=False,
                 on_frame=None, view=False) -> RunSummary:
    """Run a pipeline end to end.

    Parameters
    ----------
    source : str, Path or FrameSource, optional
        A source spec for :func:`~stereoslam.io.sources.open_source` or an opened source; by
        default the pipeline file's ``source``.
    program : str, optional
        Program to start with (see :data:`~stereoslam.pipeline.programs.PROGRAMS`).
    config_path : str or Path, optional
        A TOML pipeline file (:func:`~stereoslam.pipeline.config.load_config`).
    stages : list of str, optional
        An explicit stage list instead of a program.
    overrides : iterable of str
        ``--set stage.param=value`` items.
    also : iterable of str
        More programs the run may switch to.
    rig : str or Path, optional
        A rig file replacing the source's calibration.
    out_dir : str or Path, optional
        Where the sinks write; ``None`` writes nothing.
    max_frames : int, optional
    control_file : str or Path, optional
        File polled for a program name (default ``<out_dir>/control``).
    progress : bool
        Show a progress bar.
    on_frame : callable, optional
        Called with each finished :class:`~stereoslam.pipeline.record.FrameRecord`.
    view : bool
        Open the live viewer, whose number keys switch programs.

    Returns
    -------
    RunSummary

    Raises
    ------
    ConfigError
        No source, or a bad configuration (see :func:`~stereoslam.pipeline.config.load_config`).
    """
    cfg = load_config(config_path, overrides=overrides, program=program, stages=stages,
                      source=source if isinstance(source, str | Path) or source is None else None,
                      max_frames=max_frames)
    if also:
        from stereoslam.pipeline.programs import get_program

        progs = dict(cfg.programs)
        for name in also:
            progs[name] = get_program(name)
        cfg = replace(cfg, programs=progs)
    if control_file is not None:
        cfg = replace(cfg, control_file=str(control_file))
    if source is None and cfg.source is None:
        raise ConfigError("no source: pass --source SPEC or set source = \"...\" in the pipeline file")
    from stereoslam.io.sources import open_source

    src = open_source(str(source if source is not None else cfg.source)) if isinstance(
        source, str | Path) or source is None else source
    rig_path = rig or cfg.rig
    if rig_path is not None:
        from stereoslam.io.rig_yaml import read_rig

        src = _RigOverride(src, read_rig(rig_path))
    pipeline = Pipeline(cfg)
    switcher = None
    if view:
        from stereoslam.pipeline.programs import ProgramSwitcher
        from stereoslam.pipeline.viewer import LiveViewer

        control = cfg.control_file or (None if out_dir is None else Path(out_dir) / "control")
        switcher = ProgramSwitcher(cfg.program, pipeline.programs, control)
        viewer = LiveViewer(switcher)
        user_cb = on_frame

        def on_frame(rec):
            viewer.show(rec)
            if user_cb is not None:
                user_cb(rec)

    return pipeline.run(src, out_dir, progress=progress, on_frame=on_frame, switcher=switcher)

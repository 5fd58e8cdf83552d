"""The one call behind ``stereoslam run``: build the configuration, open the source, run."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from stereoslam._validate import check_output_dir
from stereoslam.errors import ConfigError
from stereoslam.pipeline.config import load_config
from stereoslam.pipeline.runner import Pipeline, RunSummary


def run_pipeline(*, source=None, program=None, config_path=None, stages=None, overrides=(), also=(),
                 rig=None, out_dir=None, max_frames=None, control_file=None, progress=None,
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
        A rig file replacing the source's calibration
        (:func:`~stereoslam.pipeline.runs._sources.open_with_rig`).
    out_dir : str or Path, optional
        Where the sinks write; ``None`` writes nothing.
    max_frames : int, optional
    control_file : str or Path, optional
        File polled for a program name (default ``<out_dir>/control``).
    progress : callable, optional
        ``progress(frames_done, frames_total)`` after each frame (:meth:`Pipeline.run`).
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
    InputError
        ``out_dir`` cannot be written (a file, under a file, no permission), checked first.
    """
    if out_dir is not None:
        check_output_dir(out_dir, "out_dir")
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
    if isinstance(rig, str | Path):  # config.toml records it: `stereoslam run --resume` reopens the same source
        cfg = replace(cfg, rig=str(rig))
    if source is None and cfg.source is None:
        raise ConfigError("no source: pass --source SPEC or set source = \"...\" in the pipeline file")
    from stereoslam.pipeline.runs._sources import open_with_rig

    # the programs' own 'rectify' stage rectifies (with its parameters); a stage that needs a
    # rig the source lacks is named by the pipeline's order check
    src = open_with_rig(source if source is not None else cfg.source, cfg.rig if rig is None or
                        isinstance(rig, str | Path) else rig, rectify=False, need_rig=False)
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


def resume_pipeline(out_dir, *, progress=None, on_frame=None) -> RunSummary:
    """Continue the interrupted run in ``out_dir`` after its last committed frame (``stereoslam run --resume``).

    The run's own ``config.toml`` gives the source, rig and programs; the sinks append to the
    committed part of their files (what a killed run wrote after its last commit is dropped), so
    a deterministic program ends with the files an uninterrupted run writes.

    Parameters
    ----------
    out_dir : str or Path
        The folder of a run started by :func:`run_pipeline`.
    progress, on_frame
        As for :func:`run_pipeline`.

    Returns
    -------
    RunSummary
        The whole run, the frames before the interruption included.

    Raises
    ------
    InputError
        ``out_dir`` holds no ``config.toml`` or no source, another run holds it, or the source
        cannot seek (a live camera, a bag).
    """
    from stereoslam.errors import InputError
    from stereoslam.pipeline.runs._sources import open_with_rig

    toml = Path(out_dir) / "config.toml"
    if not toml.is_file():
        raise InputError(f"cannot resume {out_dir}: no config.toml there (not the folder of a stereoslam run)")
    cfg = load_config(toml)
    if cfg.source is None:
        raise InputError(f"cannot resume {out_dir}: its config.toml names no source (the run was given an "
                         "opened source)")
    src = open_with_rig(cfg.source, cfg.rig, rectify=False, need_rig=False)
    return Pipeline(cfg).run(src, out_dir, progress=progress, on_frame=on_frame, resume=True)

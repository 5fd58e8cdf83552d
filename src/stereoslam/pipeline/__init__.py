"""Streaming pipeline: stages, named programs switchable at run time, per-stage timing.

A run reads frames from a source (:func:`stereoslam.io.sources.open_source`), passes each as a
:class:`FrameRecord` through the stages of the current :class:`Program` and hands the record to
the sinks that write what a user keeps. Programs switch at a frame boundary without restarting the
source, as ChipVision2 switches its FPGA programs. Pipelines are described in TOML
(:func:`load_config`).

Modules
-------
config
    :class:`PipelineConfig` and :func:`load_config` (a TOML file plus ``--set`` overrides).
programs
    The built-in :data:`PROGRAMS` and the :class:`ProgramSwitcher` that polls the control file.
stage
    :class:`Stage`, the stage registry (:func:`register_stage`, :func:`known_stages`,
    :func:`make_stage`) and the check that every stage's inputs exist.
stages_vision, stages_slam, stages_robot
    The built-in stages (rectify, enhance, features, disparity, sparse, consistency, triangulate,
    cloud; fastslam, vo; robocup, landmarks).
sinks
    Stages that write files (disparity, images, features, trajectory, cloud) or stream to rerun.
record
    :class:`FrameRecord`: what one frame carries from stage to stage (:data:`FIELDS`).
runner
    :class:`Pipeline`: the frame loop, its :class:`RunSummary` and per-stage timing.
timing, report, viewer
    :class:`StageTimer`, the self-contained HTML :class:`Report`, the :class:`LiveViewer`.
runs
    End-to-end runs behind the CLI: ``stereoslam run``, ``vo``, ``fastslam``, ``demo``.

References
----------
.. [1] "ChipVision2 - A Stereo Vision System for Robots Based on Reconfigurable Hardware"
   (programs selectable at run time).
.. [2] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots" (a modular
   stereo pipeline with per-stage timing).
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "config": ["PipelineConfig", "load_config", "parse_override"],
    "programs": ["Program", "PROGRAMS", "get_program", "ProgramSwitcher"],
    "record": ["FrameRecord", "FIELDS"],
    "report": ["Report"],
    "runner": ["Pipeline", "RunSummary"],
    "stage": ["Stage", "RunContext", "register_stage", "known_stages", "make_stage", "check_order"],
    "timing": ["StageTimer"],
    "viewer": ["LiveViewer"],
    "runs": ["run_pipeline", "run_vo_to_dir", "run_fastslam_to_dir", "run_demo", "DemoConfig"],
}, submodules=["runs"])

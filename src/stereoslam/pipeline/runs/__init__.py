"""End-to-end runs: a source in, a folder of results out.

Algorithms (``stereo``, ``slam``, ...) return results and never write folders; the runs here are
the one place that opens a source, drives an algorithm frame by frame and writes what a user
keeps (trajectories, maps, clouds, reports), flushed as it goes.

Modules
-------
pipeline
    :func:`run_pipeline`, behind ``stereoslam run``.
vo
    :func:`run_vo_to_dir`, behind ``stereoslam vo`` and ``stereoslam slam``.
fastslam
    :func:`run_fastslam_to_dir`, behind ``stereoslam fastslam``.
fastslam_outputs
    FastSLAM's TUM trajectories, map CSV/PLY and the map-and-path figure.
robocup
    :func:`run_robocup_to_dir`, behind ``stereoslam robocup``.
demo
    :func:`run_demo`, behind ``stereoslam demo``.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "pipeline": ["run_pipeline"],
    "vo": ["run_vo_to_dir"],
    "fastslam": ["run_fastslam_to_dir", "load_observation_log"],
    "fastslam_outputs": ["write_fastslam_outputs", "plot_map_and_path"],
    "robocup": ["run_robocup_to_dir"],
    "demo": ["run_demo", "DemoConfig"],
})

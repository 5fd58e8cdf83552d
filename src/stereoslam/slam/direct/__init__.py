"""Semi-dense direct visual odometry and SLAM after LSD-SLAM: tracking, depth filter, keyframes, pose graph.

Public entry points: :func:`run_vo` (a whole sequence, returns a :class:`VOResult`),
:class:`DirectStereoSLAM` (frame by frame), :class:`VOConfig` (LSD-SLAM defaults) and
:func:`trajectory_error` (ATE/RPE). :func:`stereoslam.pipeline.runs.vo.run_vo_to_dir` writes a
run's files. Submodules are imported lazily, so importing this package is cheap.

References
----------
.. [1] J. Engel, T. Schoeps and D. Cremers, "LSD-SLAM: Large-Scale Direct Monocular SLAM",
   ECCV 2014.
.. [2] J. Engel, J. Stueckler and D. Cremers, "Large-Scale Direct SLAM with Stereo Cameras",
   IROS 2015.
.. [3] K. Boikos and C.-S. Bouganis, "Semi-Dense SLAM on an FPGA SoC", FPL 2016.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "system": ["run_vo", "DirectStereoSLAM", "VOResult"],
    "config": ["VOConfig", "TrackerConfig", "DepthConfig"],
    "stereoslam.geometry.trajectory": ["trajectory_error"],
})

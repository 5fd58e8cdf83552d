"""SLAM: FastSLAM 1.0/2.0 with stereo point landmarks, and semi-dense direct VO/SLAM.

Subpackages
-----------
fastslam
    FastSLAM with 3-D stereo point landmarks (Kalomiros and Lygouras; Montemerlo et al.).
direct
    Semi-dense direct visual odometry and SLAM after LSD-SLAM (Engel et al.), as accelerated in
    Boikos and Bouganis, "Semi-Dense SLAM on an FPGA SoC" (FPL 2016).
trajectory_eval
    ATE, RPE, Sim(3) scale and KITTI t_rel/r_rel of a trajectory file against ground truth, equal
    to evo's (``stereoslam eval-trajectory``).

Algorithms here return results and never write folders; the runs that write a folder
(``stereoslam fastslam``, ``vo``, ``slam``) are in :mod:`stereoslam.pipeline.runs`.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "stereoslam.slam.fastslam.filter": ["FastSLAM", "FastSLAMConfig", "run_fastslam"],
    "stereoslam.slam.direct.system": ["DirectStereoSLAM", "run_vo"],
    "stereoslam.slam.direct.config": ["VOConfig"],
    "stereoslam.slam.trajectory_eval": ["read_trajectory", "evaluate_trajectory", "evaluate_files"],
}, submodules=["fastslam", "direct"])

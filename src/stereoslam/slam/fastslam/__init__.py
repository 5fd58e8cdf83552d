"""FastSLAM 1.0 and 2.0 with 3-D stereo point landmarks.

The host-side SLAM of Kalomiros and Lygouras's FPGA stereo sensor: corners and their disparity
``(u, v, d)`` streamed from the stereo head are the landmark observations of a Rao-Blackwellised
particle filter (Montemerlo et al.), each particle carrying one EKF per landmark.

Modules
-------
filter
    :class:`FastSLAM` (frame by frame), :func:`run_fastslam` (a whole log), their config and results.
observations
    :class:`LandmarkObservations` (one frame), :class:`ObservationLog` (a run with odometry) and the
    observation CSV.
frames
    The image chain: stereo frames -> corners -> sparse disparity -> observations.
evaluate
    ATE and map RMSE of a run against its ground truth.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
.. [2] M. Montemerlo, S. Thrun, D. Koller and B. Wegbreit, "FastSLAM: A factored solution to the
   simultaneous localization and mapping problem", AAAI 2002; "FastSLAM 2.0", IJCAI 2003.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "filter": ["FastSLAM", "FastSLAMConfig", "FastSLAMResult", "LandmarkMap", "run_fastslam",
               "weighted_mean_pose", "ASSOCIATIONS"],
    "observations": ["LandmarkObservations", "ObservationLog", "check_observations",
                     "read_observation_csv", "write_observation_csv"],
    "frames": ["FrameObservationConfig", "frame_observations", "observations_from_frames"],
    "evaluate": ["FastSLAMAccuracy", "evaluate_fastslam"],
})

"""Scharstein-Briggs self-similar landmarks for robot self-localisation.

Pattern, bar code and printable cards (:mod:`.pattern`), the scanline detector
(:mod:`.detect`) and range / self-localisation / stereo check (:mod:`.localise`), as used by
"Real-Time 3D Environment Perception: An Application for Small Humanoid Robots". Everything is
loaded on first use.

References
----------
.. [1] D. Scharstein and A. J. Briggs, "Real-time recognition of self-similar landmarks", Image
   and Vision Computing 19 (2001) 763-772.
.. [2] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots".
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "pattern": ["LandmarkSpec", "encode_bits", "decode_bits", "crc3", "stripe_profile", "reflectance",
                "render_landmark", "landmark_svg"],
    "detect": ["DetectorConfig", "LandmarkDetection", "detect_landmarks"],
    "localise": ["Pose2D", "localise", "fit_pose_2d", "robot_points", "stereo_range_check",
                 "load_landmark_map", "write_landmark_map"],
}, submodules=["pattern", "detect", "localise"])

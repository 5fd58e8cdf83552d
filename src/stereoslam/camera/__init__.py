"""Camera models, stereo rigs, calibration and rectification.

Submodules: :mod:`~stereoslam.camera.model` (Camera, StereoRig),
:mod:`~stereoslam.camera.projection` (project / unproject / distort / undistort),
:mod:`~stereoslam.camera.chessboard` (board geometry, corner detection),
:mod:`~stereoslam.camera.calibrate` (Zhang calibration via OpenCV, outlier rejection),
:mod:`~stereoslam.camera.rectify` (Fusiello-Trucco-Verri and OpenCV rectification, remap),
:mod:`~stereoslam.camera.report` (coverage / reprojection report figure).
Every name is loaded on first use.

References
----------
.. [1] Z. Zhang, "A flexible new technique for camera calibration", IEEE Trans. Pattern Analysis
   and Machine Intelligence 22(11) (2000) 1330-1334.
.. [2] A. Fusiello, E. Trucco and A. Verri, "A compact algorithm for rectification of stereo
   pairs", Machine Vision and Applications 12 (2000) 16-22.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "model": ["Camera", "StereoRig"],
    "projection": ["UndistortConfig", "distort_points", "project_points", "undistort_points",
                   "undistort_pixels", "unproject"],
    "chessboard": ["BoardSpec"],
    "calibrate": ["CalibrationConfig", "CameraCalibration", "StereoCalibration", "calibrate_camera",
                  "calibrate_stereo", "calibrate_images"],
    "rectify": ["RectifyConfig", "Rectification", "rectify_stereo", "fusiello_rotation",
                "undistort_rectify_map", "undistort_image"],
    "report": ["calibration_report"],
}, submodules=["model", "projection", "chessboard", "calibrate", "rectify", "report"])

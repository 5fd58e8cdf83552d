"""Camera models, stereo rigs, calibration and rectification.

Submodules: :mod:`~stereoslam.camera.model` (Camera, StereoRig),
:mod:`~stereoslam.camera.projection` (project / unproject / distort / undistort),
:mod:`~stereoslam.camera.chessboard` (board geometry, corner detection),
:mod:`~stereoslam.camera.calibrate` (Zhang calibration via OpenCV, outlier rejection),
:mod:`~stereoslam.camera.rectify` (Fusiello-Trucco-Verri and OpenCV rectification, remap),
:mod:`~stereoslam.camera.report` (coverage / reprojection report figure).
Only the light names are imported here; import the submodules for the rest.
"""

from stereoslam.camera.model import Camera, StereoRig

__all__ = ["Camera", "StereoRig"]

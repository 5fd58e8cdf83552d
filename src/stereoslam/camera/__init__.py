"""Camera models, stereo rigs, calibration and rectification."""

from stereoslam.camera.model import Camera, StereoRig

__all__ = ["Camera", "StereoRig"]

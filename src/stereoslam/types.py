"""Core records that flow between sources, algorithms and sinks."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import InputError


def check_rig_size(rig, shape, where: str = "") -> None:
    """Refuse a rig whose cameras are not of the images' size (a 640x480 calibration with 64x48
    images gives wrong depths without any other sign).

    Parameters
    ----------
    rig : StereoRig
        The calibration.
    shape : tuple of int
        The images' shape, ``(H, W)`` or ``(H, W, C)``.
    where : str
        What the images are (a frame or file name), to start the message with.

    Raises
    ------
    InputError
        ``rig`` is not a :class:`~stereoslam.camera.model.StereoRig`, or its ``size`` is not
        ``(W, H)``; the message names both sizes.
    """
    if not isinstance(rig, StereoRig):
        raise InputError(f"rig must be a StereoRig; got {type(rig).__name__}")
    h, w = tuple(shape)[:2]
    if tuple(rig.size) != (w, h):
        prefix = f"{where}: " if where else ""
        raise InputError(f"{prefix}the images are {w}x{h} but the rig (calibration) is for {rig.size[0]}x"
                         f"{rig.size[1]} images; use the calibration of this camera and resolution")


@dataclass
class GroundTruth:
    """Exact or dataset-provided truth for one stereo frame. Every field is optional.

    Attributes
    ----------
    disparity : (H, W) float32 or None
        Left-referenced disparity in pixels, NaN where unknown.
    depth : (H, W) float32 or None
        Left-camera depth z in metres, NaN where unknown.
    T_world_cam : (4, 4) float64 or None
        Pose of the left camera in the world frame.
    """

    disparity: np.ndarray | None = None
    depth: np.ndarray | None = None
    T_world_cam: np.ndarray | None = None
    extra: dict = field(default_factory=dict)


@dataclass
class StereoPair:
    """One synchronised stereo frame.

    Attributes
    ----------
    left, right : (H, W) or (H, W, 3) uint8
        Images, same shape.
    timestamp : float
        Seconds.
    rig : StereoRig or None
        Calibration, when the source knows it; its image size must be the images' size (checked
        whenever a rig is given or assigned, so a 640x480 calibration never meets 64x48 images).
    gt : GroundTruth or None
        Ground truth, when the source carries it.
    index : int
        Frame number within its source.
    """

    left: np.ndarray
    right: np.ndarray
    timestamp: float = 0.0
    rig: StereoRig | None = None
    gt: GroundTruth | None = None
    index: int = 0
    name: str = ""

    def __post_init__(self):
        if self.left.shape != self.right.shape:
            raise InputError(
                f"left and right images must have the same shape; got {self.left.shape} "
                f"and {self.right.shape}" + (f" ({self.name})" if self.name else "")
            )
        for side, img in (("left", self.left), ("right", self.right)):
            if img.dtype != np.uint8:
                raise InputError(f"{side} image must be uint8; got {img.dtype}")
        if self.rig is not None:
            self._check_rig(self.rig)

    def __setattr__(self, name, value):
        # the one place a pair meets its rig: at construction (__post_init__, once the name is set)
        # and whenever a source puts its calibration on a built pair
        if name == "rig" and value is not None and "name" in self.__dict__:
            self._check_rig(value)
        object.__setattr__(self, name, value)

    def _check_rig(self, rig) -> None:
        check_rig_size(rig, np.shape(self.left), self.name)

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` of the images."""
        return self.left.shape[:2]

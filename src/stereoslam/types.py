"""Core records that flow between sources, algorithms and sinks."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import InputError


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
        Calibration, when the source knows it.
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

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` of the images."""
        return self.left.shape[:2]

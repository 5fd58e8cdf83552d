"""The frame record every stage takes in and hands on, with fields added."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.types import GroundTruth, StereoPair

#: The fields a record can carry, and what each holds. Stages declare which they need and add.
FIELDS = {
    "left": "(H, W[, 3]) uint8 left image (rectified once a rectify stage ran)",
    "right": "(H, W[, 3]) uint8 right image",
    "rig": "StereoRig of the images as they are now",
    "rectified": "True once the images are row-aligned (rig.rectified)",
    "gt": "GroundTruth from the source",
    "enhanced": "(left, right) uint8 after Gaussian enhancement",
    "features_left": "Features of the left image",
    "features_right": "Features of the right image",
    "disparity": "(H, W) float32 left disparity, NaN invalid",
    "sparse": "SparseMatches of significant points",
    "consistent": "Features of the left image that passed the left-right feature check",
    "points": "(N, 3) float32 points in the left camera frame, metres",
    "point_colors": "(N, 3) uint8 colours of the points",
    "point_index": "(N,) int64 row of observations that each point of points came from",
    "observations": "(N, 3) float64 stereo observations (u, v, d) of features",
    "T_world_cam": "(4, 4) float64 estimated left-camera pose",
    "detections": "dict of program-specific detections (ball, lines, landmarks)",
}


@dataclass
class FrameRecord:
    """One frame travelling down a pipeline.

    Attributes
    ----------
    index : int
        Frame number within the run.
    timestamp : float
        Seconds.
    values : dict
        The fields of :data:`FIELDS` that are set.
    timings_ms : dict
        Per-stage wall time for this frame.
    program : str
        Name of the program that processed it.
    """

    index: int
    timestamp: float
    values: dict = field(default_factory=dict)
    timings_ms: dict = field(default_factory=dict)
    program: str = ""

    @classmethod
    def from_pair(cls, pair: StereoPair, index: int | None = None) -> FrameRecord:
        """A record holding one stereo pair: ``left``, ``right`` and, where the pair has them, ``rig``,
        ``rectified`` and ``gt``.

        Parameters
        ----------
        pair : StereoPair
        index : int, optional
            Frame index; by default ``pair.index``.

        Returns
        -------
        FrameRecord
        """
        rec = cls(index=pair.index if index is None else index, timestamp=pair.timestamp)
        rec.values["left"] = pair.left
        rec.values["right"] = pair.right
        if pair.rig is not None:
            rec.values["rig"] = pair.rig
            rec.values["rectified"] = bool(pair.rig.rectified)
        if pair.gt is not None:
            rec.values["gt"] = pair.gt
        return rec

    def has(self, name: str) -> bool:
        """Whether field ``name`` is set (and not ``None``).

        Parameters
        ----------
        name : str

        Returns
        -------
        bool
        """
        return self.values.get(name) is not None

    def __getitem__(self, name: str) -> Any:
        try:
            return self.values[name]
        except KeyError:
            raise KeyError(f"frame {self.index} has no field {name!r}; it has {sorted(self.values)}") from None

    def __setitem__(self, name: str, value: Any) -> None:
        self.values[name] = value

    def get(self, name: str, default=None):
        """Field ``name``, or ``default`` where it is not set.

        Parameters
        ----------
        name : str
        default : object

        Returns
        -------
        object
        """
        return self.values.get(name, default)

    @property
    def rig(self) -> StereoRig | None:
        return self.values.get("rig")

    @property
    def gt(self) -> GroundTruth | None:
        return self.values.get("gt")

    def gray(self, side: str = "left") -> np.ndarray:
        """The (possibly rectified) image of ``side`` as uint8 grey, cached on the record.

        Parameters
        ----------
        side : {"left", "right"}

        Returns
        -------
        ndarray
            ``(H, W)`` uint8, C-contiguous.
        """
        key = f"_gray_{side}"
        if key not in self.values:
            from stereoslam._validate import as_gray_u8

            self.values[key] = as_gray_u8(self.values[side], side)
        return self.values[key]

    def replace_images(self, left: np.ndarray, right: np.ndarray) -> None:
        """Set new images and drop the grey caches derived from the old ones.

        Parameters
        ----------
        left, right : ndarray
            ``(H, W)`` or ``(H, W, 3)`` uint8 images of the same size.
        """
        self.values["left"], self.values["right"] = left, right
        self.values.pop("_gray_left", None)
        self.values.pop("_gray_right", None)

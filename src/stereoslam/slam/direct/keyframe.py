"""Frames and keyframes of the direct VO/SLAM.

A :class:`Frame` holds a stereo pair's left image prepared for tracking (pyramid of
``(dI/du, dI/dv, I)``) and for mapping (level-0 float image, gradients, 3x3 max gradient).
A :class:`Keyframe` adds the semi-dense inverse-depth state of LSD-SLAM (per pixel:
inverse depth, variance, smoothed copies, validity counter, valid flag, blacklist counter),
its world pose and a cached :class:`~stereoslam.slam.direct.tracker.TrackingReference`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import as_gray_u8
from stereoslam.imgproc.pyramid import max_gradient_3x3
from stereoslam.slam.direct import _kernels as K
from stereoslam.slam.direct.tracker import TrackingReference, _reference_from_levels, frame_levels

__all__ = ["Frame", "Keyframe", "keyframe_score"]


@dataclass
class Frame:
    """One input frame prepared for tracking and mapping.

    Attributes
    ----------
    index : int
        Frame number in the sequence.
    timestamp : float
        Seconds.
    levels : list of (H_l, W_l, 3) float32
        ``(dI/du, dI/dv, I)`` per pyramid level of the left image.
    right : (H, W) float32 or None
        Right image (for static stereo at keyframes).
    maxgrad : (H, W) float32
        3x3 max of the gradient magnitude (pixel selection).
    rgb : (H, W, 3) uint8 or None
        Colour of the left image, for the point cloud.
    """

    index: int
    timestamp: float
    levels: list
    right: np.ndarray | None
    maxgrad: np.ndarray
    rgb: np.ndarray | None = None

    @classmethod
    def from_images(cls, left, right=None, *, index: int = 0, timestamp: float = 0.0, levels: int = 5) -> Frame:
        """Prepare a frame from uint8 grey or RGB images ``(H, W)`` / ``(H, W, 3)``."""
        rgb = np.ascontiguousarray(left) if np.ndim(left) == 3 else None
        g = as_gray_u8(left, "left image")
        lv = frame_levels(g, levels)
        r = None
        if right is not None:
            r = as_gray_u8(right, "right image").astype(np.float32)
        return cls(index, float(timestamp), lv, r, max_gradient_3x3(lv[0][..., 2]), rgb)

    def __post_init__(self):
        self._image = np.ascontiguousarray(self.levels[0][..., 2])
        self._gradients = np.ascontiguousarray(self.levels[0][..., :2])

    @property
    def image(self) -> np.ndarray:
        """Level-0 grey image, float32 ``(H, W)``."""
        return self._image

    @property
    def gradients(self) -> np.ndarray:
        """Level-0 central-difference gradients, float32 ``(H, W, 2)``."""
        return self._gradients

    @property
    def shape(self) -> tuple[int, int]:
        return self.levels[0].shape[:2]


@dataclass
class Keyframe:
    """A keyframe: a frame with semi-dense inverse depth and a world pose.

    Attributes
    ----------
    id : int
        Keyframe number (0, 1, ...).
    frame : Frame
    T_world_kf : (4, 4) float64
        Pose (optimised by the pose graph in SLAM mode).
    state : (H, W, 7) float32
        LSD-SLAM depth hypotheses; layout in :mod:`._kernels` (``S_IDEPTH`` ... ``S_BLACK``).
    """

    id: int
    frame: Frame
    T_world_kf: np.ndarray
    state: np.ndarray
    n_tracked: int = 0
    _ref: TrackingReference | None = field(default=None, repr=False)
    _ref_min_level: int = field(default=0, repr=False)

    @classmethod
    def empty(cls, kf_id: int, frame: Frame, T_world_kf) -> Keyframe:
        h, w = frame.shape
        return cls(kf_id, frame, np.array(T_world_kf, dtype=np.float64), np.zeros((h, w, K.N_STATE), np.float32))

    @property
    def valid(self) -> np.ndarray:
        """(H, W) bool: pixels holding a depth hypothesis."""
        return self.state[..., K.S_VALID] > 0.5

    @property
    def n_valid(self) -> int:
        return int(np.count_nonzero(self.valid))

    def idepth(self, smoothed: bool = True) -> np.ndarray:
        """(H, W) float32 inverse depth (1/m), NaN where invalid."""
        ch = K.S_IDEPTH_S if smoothed else K.S_IDEPTH
        return np.where(self.valid, self.state[..., ch], np.nan).astype(np.float32)

    def idepth_var(self, smoothed: bool = True) -> np.ndarray:
        """(H, W) float32 inverse-depth variance, 0 where invalid."""
        ch = K.S_VAR_S if smoothed else K.S_VAR
        return np.where(self.valid, self.state[..., ch], 0).astype(np.float32)

    @property
    def mean_idepth(self) -> float:
        """Mean inverse depth of the valid pixels (1/m); 1.0 when there are none."""
        v = self.valid
        return float(np.mean(self.state[..., K.S_IDEPTH_S][v])) if v.any() else 1.0

    def invalidate_reference(self) -> None:
        self._ref = None

    def reference(self, fx, fy, cx, cy, min_level: int = 0) -> TrackingReference:
        """The tracking reference built from the smoothed inverse depth (cached; rebuilt after
        every depth update). Points are made for levels >= ``min_level``."""
        if self._ref is None or self._ref_min_level > min_level:
            idepth, var = K.state_idepth(self.state)
            self._ref = _reference_from_levels(self.frame.levels, idepth, var, fx, fy, cx, cy, min_level)
            self._ref_min_level = min_level
        return self._ref

    def points_world(self, fx, fy, cx, cy, max_var: float = 0.01):
        """Semi-dense points of this keyframe in world coordinates.

        Returns
        -------
        xyz : (N, 3) float64
            World points (metres) of valid pixels with variance <= ``max_var``.
        rgb : (N, 3) uint8
            Their colours (grey replicated when the frame has no colour).
        """
        v = self.valid & (self.state[..., K.S_VAR_S] <= max_var)
        ys, xs = np.nonzero(v)
        z = 1.0 / self.state[ys, xs, K.S_IDEPTH_S].astype(np.float64)
        p = np.stack([(xs - cx) / fx * z, (ys - cy) / fy * z, z], axis=1)
        R, t = self.T_world_kf[:3, :3], self.T_world_kf[:3, 3]
        xyz = p @ R.T + t
        if self.frame.rgb is not None:
            rgb = self.frame.rgb[ys, xs]
        else:
            g = np.clip(self.frame.image[ys, xs], 0, 255).astype(np.uint8)
            rgb = np.stack([g, g, g], axis=1)
        return xyz, rgb


def keyframe_score(t_frame_kf, mean_idepth: float, usage: float, w_dist: float = 4.0, w_usage: float = 3.0) -> float:
    """LSD-SLAM's keyframe distance/usage score.

    ``|t * mean_idepth|^2 w_dist^2 + (1 - usage)^2 w_usage^2``, with ``t`` the translation
    between frame and keyframe (metres) and ``usage`` the tracker's point usage in [0, 1].
    A new keyframe is taken when the score exceeds ``min(0.2 + 0.8 n_kf / 5, 1)`` (times 0.7
    while fewer than 5 keyframes exist).
    """
    d = np.asarray(t_frame_kf, dtype=np.float64) * mean_idepth
    return float(d @ d * w_dist * w_dist + (1.0 - usage) ** 2 * w_usage * w_usage)

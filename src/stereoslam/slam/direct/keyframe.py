"""Frames and keyframes of the direct VO/SLAM.

A :class:`Frame` holds a stereo pair's left image prepared for tracking (pyramid of
``(dI/du, dI/dv, I)``) and for mapping (level-0 float image; the 3x3 max gradient and the
other mapping arrays are derived on first use, i.e. only for frames that become keyframes).
A :class:`Keyframe` adds the semi-dense inverse-depth state of LSD-SLAM (per pixel:
inverse depth, variance, smoothed copies, validity counter, valid flag, blacklist counter),
its world pose and a cached :class:`~stereoslam.slam.direct.tracker.TrackingReference`.

A keyframe that can no longer be tracked on or refined is *retired* (:meth:`Keyframe.retire`):
its pixel state is dropped and what the rest of a run reads from it - its cloud points and,
for loop closure, its tracking reference and image levels - moves to a :class:`Spill` file, so
that a long run's memory does not grow with its keyframes.
"""

from __future__ import annotations

import tempfile
import weakref
from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import as_gray_u8
from stereoslam.errors import InputError
from stereoslam.slam.direct import _kernels as K
from stereoslam.slam.direct.tracker import TrackingReference, _frame_levels_and_image, _reference_from_levels

__all__ = ["Frame", "Keyframe", "Spill", "keyframe_score"]

#: measured disparities a keyframe keeps for a later change of the disparity offset
DISP_SAMPLE = 512


class Spill:
    """Arrays kept in an anonymous temporary file instead of memory.

    The file is created in the temporary folder (``TMPDIR``) at the first :meth:`put` and is
    already unlinked, so it vanishes with the process, however that ends.
    """

    def __init__(self):
        self._fh = None
        self.nbytes = 0

    def put(self, *arrays) -> tuple:
        """Append arrays; returns the handle that :meth:`get` takes."""
        if self._fh is None:
            self._fh = tempfile.TemporaryFile(prefix="stereoslam-spill-")
            weakref.finalize(self, self._fh.close)
        self._fh.seek(0, 2)
        handle = []
        for a in arrays:
            a = np.ascontiguousarray(a)
            handle.append((self._fh.tell(), a.dtype, a.shape))
            self._fh.write(a.tobytes())
            self.nbytes += a.nbytes
        return tuple(handle)

    def get(self, handle) -> list:
        """The arrays of one :meth:`put`, as fresh writable C-contiguous copies."""
        out = []
        for offset, dtype, shape in handle:
            self._fh.seek(offset)
            n = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
            out.append(np.frombuffer(self._fh.read(n), dtype=dtype).reshape(shape).copy())
        return out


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
    rgb : (H, W, 3) uint8 or None
        Colour of the left image, for the point cloud.

    The mapping arrays (:attr:`maxgrad`, :attr:`gradients`, level-1 intensity) are derived
    from ``levels`` on first use: only a frame that becomes a keyframe needs them.
    """

    index: int
    timestamp: float
    levels: list
    right: np.ndarray | None
    rgb: np.ndarray | None = None

    @classmethod
    def from_images(cls, left, right=None, *, index: int = 0, timestamp: float = 0.0, levels: int = 5) -> Frame:
        """Prepare a frame from uint8 grey or RGB images ``(H, W)`` / ``(H, W, 3)``."""
        rgb = np.ascontiguousarray(left) if np.ndim(left) == 3 else None
        g = as_gray_u8(left, "left image")
        lv, img = _frame_levels_and_image(g, levels)
        r = None
        if right is not None:
            r = as_gray_u8(right, "right image").astype(np.float32)
        f = cls(index, float(timestamp), lv, r, rgb)
        f._image = img  # equal to levels[0][..., 2], already contiguous
        return f

    def __post_init__(self):
        self._image = None
        self._gradients = None
        self._maxgrad = None
        self._image1 = None
        self._sel = None
        self._right1 = None

    def select(self, min_use_grad: float, exposure_limits=(5.0, 250.0), block: int = 1):
        """The semi-dense candidate pixels (cached for the same arguments).

        Pixels at least 3 from the border with ``max 3x3 |grad| >= min_use_grad`` whose
        intensity is strictly inside ``exposure_limits`` (neither under- nor over-exposed);
        with ``block > 1`` only the strongest-gradient one of each ``block x block`` cell.

        Returns
        -------
        ys, xs : (N,) int32
            Row-major pixel list.
        mask : (H, W) uint8
            1 at the listed pixels.
        """
        key = (float(min_use_grad), float(exposure_limits[0]), float(exposure_limits[1]), int(block))
        if self._sel is None or self._sel[0] != key:
            self._sel = (key, K.select_pixels(self.maxgrad, self.image, self.levels[0], key[0], key[1], key[2],
                                              3, key[3]))
        return self._sel[1]

    @property
    def right_level1(self) -> np.ndarray:
        """The right image at pyramid level 1 (2x2 means), float32; for static stereo."""
        if self.right is None:
            raise InputError("the frame has no right image")
        if self._right1 is None:
            from stereoslam.imgproc.pyramid import downsample_mean2

            self._right1 = downsample_mean2(self.right)
        return self._right1

    @property
    def image(self) -> np.ndarray:
        """Level-0 grey image, float32 ``(H, W)``."""
        if self._image is None:
            self._image = K.level_channels(self.levels[0], 2, 3)[..., 0]
        return self._image

    @property
    def gradients(self) -> np.ndarray:
        """Level-0 central-difference gradients, float32 ``(H, W, 2)``."""
        if self._gradients is None:
            self._gradients = K.level_channels(self.levels[0], 0, 2)
        return self._gradients

    @property
    def maxgrad(self) -> np.ndarray:
        """3x3 max of the level-0 gradient magnitude, float32 ``(H, W)`` (pixel selection)."""
        if self._maxgrad is None:
            self._maxgrad = K.max_gradient_level(self.levels[0])
        return self._maxgrad

    @property
    def image_level1(self) -> np.ndarray:
        """Level-1 grey image, float32 ``(H/2, W/2)`` (static stereo's coarse search)."""
        if self._image1 is None:
            self._image1 = K.level_channels(self.levels[1], 2, 3)[..., 0]
        return self._image1

    @property
    def shape(self) -> tuple[int, int]:
        return self.levels[0].shape[:2]


@dataclass(frozen=True)
class _Retired:
    """What a retired keyframe keeps in memory: counts, and handles into its :class:`Spill`."""

    spill: Spill
    n_valid: int
    mean_idepth: float
    max_var: float
    cloud: tuple  # (u, v, smoothed inverse depth, rgb) of the cloud points
    n_cloud: int
    tracking: tuple | None  # reference points, intensities, variances and image levels from `lo` on
    lo: int
    intrinsics: list
    shapes: list


@dataclass
class Keyframe:
    """A keyframe: a frame with semi-dense inverse depth and a world pose.

    Attributes
    ----------
    id : int
        Keyframe number (0, 1, ...).
    frame : Frame or None
        ``None`` once retired (:meth:`retire`).
    T_world_kf : (4, 4) float64
        Pose (optimised by the pose graph in SLAM mode).
    state : (H, W, 7) float32 or None
        LSD-SLAM depth hypotheses; layout in :mod:`._kernels` (``S_IDEPTH`` ... ``S_BLACK``);
        ``None`` once retired.
    sel : (ys, xs, mask) or None
        The semi-dense candidate pixels (:meth:`Frame.select`) that alone may hold a
        hypothesis; the depth kernels visit only these. Set by the depth filter on first use.
    static_disp : (len(sel[0]),) float32 or None
        The measured static-stereo disparity (px, before the rig's offset; NaN where none) of
        each selected pixel, set by "rectified" static stereo.
    parent : int
        Id of the keyframe this one was tracked from (-1 for the first).
    doff : float
        The disparity offset (px) of the inverse depths that motions tracked on this keyframe
        were measured against.
    disp_sample : (M,) float32 or None
        Up to :data:`DISP_SAMPLE` of its measured static-stereo disparities (px, before any
        offset), kept through :meth:`retire`: what a later change of the offset rescales its
        motions by.
    """

    id: int
    frame: Frame | None
    T_world_kf: np.ndarray
    state: np.ndarray | None
    n_tracked: int = 0
    sel: tuple | None = field(default=None, repr=False)
    _stats: tuple | None = field(default=None, repr=False)
    _ref: TrackingReference | None = field(default=None, repr=False)
    _ref_min_level: int = field(default=0, repr=False)
    _retired: _Retired | None = field(default=None, repr=False)
    static_disp: np.ndarray | None = field(default=None, repr=False)
    parent: int = -1
    doff: float = 0.0
    disp_sample: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def empty(cls, kf_id: int, frame: Frame, T_world_kf) -> Keyframe:
        h, w = frame.shape
        return cls(kf_id, frame, np.array(T_world_kf, dtype=np.float64), np.zeros((h, w, K.N_STATE), np.float32))

    @property
    def retired(self) -> bool:
        """Whether :meth:`retire` dropped the pixel state."""
        return self._retired is not None

    @property
    def valid(self) -> np.ndarray:
        """(H, W) bool: pixels holding a depth hypothesis."""
        if self._retired is not None:
            raise InputError(f"keyframe {self.id} is retired: its pixel state was dropped")
        return self.state[..., K.S_VALID] > 0.5

    def _valid_stats(self) -> tuple:
        if self._stats is None:
            if self.sel is not None:
                n, m = K.valid_stats_list(self.state, self.sel[0], self.sel[1])
                self._stats = (int(n), float(m))
            else:
                v = self.valid
                n = int(np.count_nonzero(v))
                self._stats = (n, float(np.mean(self.state[..., K.S_IDEPTH_S][v])) if n else 1.0)
        return self._stats

    @property
    def n_valid(self) -> int:
        if self._retired is not None:
            return self._retired.n_valid
        return self._valid_stats()[0]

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
        if self._retired is not None:
            return self._retired.mean_idepth
        return self._valid_stats()[1]

    def invalidate_reference(self) -> None:
        """Forget what was derived from the depth state (after it changed)."""
        self._ref = None
        self._stats = None

    def reference(self, fx, fy, cx, cy, min_level: int = 0, max_points: int = 0) -> TrackingReference:
        """The tracking reference built from the smoothed inverse depth (cached; rebuilt after
        every depth update). Points are made for levels >= ``min_level``, at most ``max_points``
        per level (evenly spaced; 0 = all). A retired keyframe reads back the reference it had
        when it was retired."""
        r = self._retired
        if r is not None:
            self._live_tracking(min_level)
            n = len(r.tracking) // 4
            arrays = r.spill.get(r.tracking[:3 * n])
            empty = [np.zeros((0, 3), np.float32)] * r.lo, [np.zeros(0, np.float32)] * r.lo
            return TrackingReference(empty[0] + arrays[:n], empty[1] + arrays[n:2 * n],
                                     empty[1] + arrays[2 * n:3 * n], list(r.intrinsics), list(r.shapes))
        if self._ref is None or self._ref_min_level > min_level:
            first = 0
            if self.sel is not None and min_level >= 1 and len(self.frame.levels) > 1:
                # straight to level 1: tracking reads no level-0 points (equal to the level-0 route)
                idepth, var = K.state_idepth_level1_list(self.state, self.sel[0], self.sel[1])
                first = 1
            elif self.sel is not None:
                idepth, var = K.state_idepth_list(self.state, self.sel[0], self.sel[1])
            else:
                idepth, var = K.state_idepth(self.state)
            self._ref = _reference_from_levels(self.frame.levels, idepth, var, fx, fy, cx, cy, min_level,
                                               max_points, first)
            self._ref_min_level = min_level
        return self._ref

    def _live_tracking(self, min_level: int) -> None:
        r = self._retired
        if r.tracking is None or r.lo > min_level:
            raise InputError(f"keyframe {self.id} was retired without its tracking data for level {min_level}")

    def tracking_levels(self, min_level: int = 0) -> list:
        """The image levels ``(dI/du, dI/dv, I)`` that :func:`~.tracker.track` aligns to this
        keyframe; a retired keyframe reads back those from ``min_level`` on (``None`` below)."""
        r = self._retired
        if r is None:
            return self.frame.levels
        self._live_tracking(min_level)
        n = len(r.tracking) // 4
        return [None] * r.lo + r.spill.get(r.tracking[3 * n:])

    def _world(self, xs, ys, idepth, fx, fy, cx, cy) -> np.ndarray:
        z = 1.0 / idepth.astype(np.float64)
        p = np.stack([(xs - cx) / fx * z, (ys - cy) / fy * z, z], axis=1)
        R, t = self.T_world_kf[:3, :3], self.T_world_kf[:3, 3]
        return p @ R.T + t

    def _cloud_yx(self, max_var: float):
        """Row-major pixels ``(ys, xs)`` of the valid hypotheses with variance <= ``max_var``
        (read from the selection alone where one is set: the other pixels hold none)."""
        if self.sel is not None:
            # one pass over the list (numpy's gathers at flat indices took 3 ms per KITTI keyframe)
            keep = K.cloud_list(self.state, self.sel[0], self.sel[1], np.float32(max_var))
            return self.sel[0][keep].astype(np.intp), self.sel[1][keep].astype(np.intp)
        return np.nonzero(self.valid & (self.state[..., K.S_VAR_S] <= max_var))

    def _cloud_pixels(self, max_var: float):
        """Pixels ``(ys, xs)`` of the cloud points, their smoothed inverse depth and colours."""
        ys, xs = self._cloud_yx(max_var)
        if self.frame.rgb is not None:
            rgb = self.frame.rgb[ys, xs]
        else:
            g = np.clip(self.frame.image[ys, xs], 0, 255).astype(np.uint8)
            rgb = np.stack([g, g, g], axis=1)
        flat = ys * self.state.shape[1] + xs
        return ys, xs, self.state.reshape(-1, K.N_STATE)[flat, K.S_IDEPTH_S], rgb

    def _check_max_var(self, max_var: float) -> None:
        if self._retired is not None and max_var != self._retired.max_var:
            raise InputError(f"keyframe {self.id} was retired with its cloud for max_var "
                             f"{self._retired.max_var:g}; got {max_var:g}")

    def n_points(self, max_var: float = 0.01) -> int:
        """Number of points :meth:`points_world` returns."""
        self._check_max_var(max_var)
        if self._retired is not None:
            return self._retired.n_cloud
        return len(self._cloud_yx(max_var)[0])

    def points_world(self, fx, fy, cx, cy, max_var: float = 0.01):
        """Semi-dense points of this keyframe in world coordinates (at its current pose).

        Returns
        -------
        xyz : (N, 3) float64
            World points (metres) of valid pixels with variance <= ``max_var``.
        rgb : (N, 3) uint8
            Their colours (grey replicated when the frame has no colour).
        """
        self._check_max_var(max_var)
        r = self._retired
        if r is not None:
            xs, ys, idepth, rgb = r.spill.get(r.cloud)
            return self._world(xs.astype(np.intp), ys.astype(np.intp), idepth, fx, fy, cx, cy), rgb
        ys, xs, idepth, rgb = self._cloud_pixels(max_var)
        return self._world(xs, ys, idepth, fx, fy, cx, cy), rgb

    def retire(self, spill: Spill, fx, fy, cx, cy, *, max_var: float, min_level: int,
               keep_tracking: bool) -> None:
        """Drop the pixel state, keeping what a finished keyframe is still asked for.

        Kept: the pose, :attr:`n_valid`, :attr:`mean_idepth`, the cloud points of
        :meth:`points_world` for ``max_var`` (their pixels, inverse depth and colour, in
        ``spill``) and, with ``keep_tracking``, the tracking reference and image levels from
        ``min_level`` on (loop closure aligns to them). Everything read back equals what the
        keyframe gave before, bit for bit.

        Parameters
        ----------
        spill : Spill
            Where the kept arrays go.
        fx, fy, cx, cy : float
            Level-0 intrinsics (pixels).
        max_var : float
            Inverse-depth variance limit of the cloud points.
        min_level : int
            Finest tracking level.
        keep_tracking : bool
            Keep the tracking data (SLAM mode).
        """
        if self._retired is not None:
            return
        ys, xs, idepth, rgb = self._cloud_pixels(max_var)
        pix = np.uint16 if max(self.frame.shape) <= 2**16 else np.int32
        cloud = spill.put(xs.astype(pix), ys.astype(pix), idepth, rgb)
        tracking, lo, intr, shapes = None, min_level, [], []
        if keep_tracking:
            ref = self.reference(fx, fy, cx, cy, min_level)
            lo, intr, shapes = self._ref_min_level, ref.intrinsics, ref.shapes
            tracking = spill.put(*ref.points[lo:], *ref.intensity[lo:], *ref.variance[lo:],
                                 *self.frame.levels[lo:])
        self._retired = _Retired(spill, self.n_valid, self.mean_idepth, max_var, cloud, len(xs), tracking,
                                 lo, list(intr), list(shapes))
        self.frame = self.state = self._ref = self.sel = self.static_disp = None


def keyframe_score(t_frame_kf, mean_idepth: float, usage: float, w_dist: float = 4.0, w_usage: float = 3.0) -> float:
    """LSD-SLAM's keyframe distance/usage score.

    ``|t * mean_idepth|^2 w_dist^2 + (1 - usage)^2 w_usage^2``, with ``t`` the translation
    between frame and keyframe (metres) and ``usage`` the tracker's point usage in [0, 1].
    A new keyframe is taken when the score exceeds ``min(0.2 + 0.8 n_kf / 5, 1)`` (times 0.7
    while fewer than 5 keyframes exist).
    """
    d = np.asarray(t_frame_kf, dtype=np.float64) * mean_idepth
    return float(d @ d * w_dist * w_dist + (1.0 - usage) ** 2 * w_usage * w_usage)

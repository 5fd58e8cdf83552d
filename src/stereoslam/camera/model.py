"""Pinhole camera with radial-tangential distortion, and the stereo rig built from two.

Conventions: camera frame x right, y down, z forward (OpenCV); pixels ``(u, v)`` with centres at
integers; ``T_right_left`` takes points in the left camera frame into the right camera frame.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import check_finite, check_transform
from stereoslam.errors import InputError


def _as_dist(dist) -> np.ndarray:
    d = np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64).ravel()
    if d.size not in (4, 5):
        raise InputError(
            f"distortion must have 4 (k1, k2, p1, p2) or 5 (k1, k2, p1, p2, k3) values; got {d.size}"
        )
    if d.size == 4:
        d = np.append(d, 0.0)
    check_finite(d, "distortion")
    return d


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with OpenCV radial-tangential distortion.

    Attributes
    ----------
    K : (3, 3) float64
        Intrinsic matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    dist : (5,) float64
        ``(k1, k2, p1, p2, k3)``, OpenCV's order.
    size : (int, int)
        Image ``(width, height)`` in pixels.
    """

    K: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    size: tuple[int, int] = (640, 480)

    def __post_init__(self):
        K = np.asarray(self.K, dtype=np.float64)
        if K.shape != (3, 3):
            raise InputError(f"camera K must be 3x3; got shape {K.shape}")
        check_finite(K, "camera K")
        if K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
            raise InputError(
                f"camera K must be upper triangular with fx, fy > 0 and last row [0, 0, 1]; got {K.tolist()}"
            )
        w, h = (int(s) for s in self.size)
        if w <= 0 or h <= 0:
            raise InputError(f"camera size must be positive (width, height); got {self.size}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", _as_dist(self.dist))
        object.__setattr__(self, "size", (w, h))

    @classmethod
    def from_intrinsics(cls, fx, fy, cx, cy, size, dist=None) -> Camera:
        """Build from ``fx, fy, cx, cy`` (pixels) and ``size = (width, height)``."""
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        return cls(K=K, dist=_as_dist(dist), size=tuple(size))

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def width(self) -> int:
        return self.size[0]

    @property
    def height(self) -> int:
        return self.size[1]

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist != 0))

    def project(self, X_cam) -> np.ndarray:
        """Pixels ``(..., 2)`` of camera-frame points ``(..., 3)``; see
        :func:`stereoslam.camera.projection.project_points`."""
        from stereoslam.camera.projection import project_points

        return project_points(self, X_cam)

    def unproject(self, uv, depth=None) -> np.ndarray:
        """Rays (``Z = 1``) or points at depth ``Z`` of pixels ``(..., 2)``; see
        :func:`stereoslam.camera.projection.unproject`."""
        from stereoslam.camera.projection import unproject

        return unproject(self, uv, depth)

    def undistort(self, uv) -> np.ndarray:
        """Undistorted normalised coordinates of pixels; see
        :func:`stereoslam.camera.projection.undistort_points`."""
        from stereoslam.camera.projection import undistort_points

        return undistort_points(self, uv)

    def distort(self, xy) -> np.ndarray:
        """Pixels of undistorted normalised coordinates; see
        :func:`stereoslam.camera.projection.distort_points`."""
        from stereoslam.camera.projection import distort_points

        return distort_points(self, xy)

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, Camera)
            and np.array_equal(self.K, other.K)
            and np.array_equal(self.dist, other.dist)
            and self.size == other.size
        )

    __hash__ = None


@dataclass(frozen=True)
class StereoRig:
    """Two cameras and the transform between them.

    Attributes
    ----------
    left, right : Camera
    T_right_left : (4, 4) float64
        Takes points in the left camera frame into the right camera frame. For a rectified
        rig with baseline ``B`` metres this is a translation of ``(-B, 0, 0)``.
    rectified : bool
        True when both images are row-aligned with no distortion and intrinsics that are
        identical except, possibly, the right camera's ``cx`` (:attr:`doffs`), so that
        ``Z = f * B / (d + doffs)``.
    """

    left: Camera
    right: Camera
    T_right_left: np.ndarray = field(default_factory=lambda: np.eye(4))
    rectified: bool = False

    def __post_init__(self):
        object.__setattr__(self, "T_right_left", check_transform(self.T_right_left, "T_right_left"))
        if self.left.size != self.right.size:
            raise InputError(
                f"left and right cameras must have the same image size; got {self.left.size} "
                f"and {self.right.size}"
            )
        if self.baseline <= 0:
            raise InputError(f"stereo baseline must be positive; got {self.baseline} m")
        if self.rectified:
            # Only the principal points' x may differ (Middlebury's doffs); every other entry of K must agree.
            Kl, Kr = self.left.K.copy(), self.right.K.copy()
            Kl[0, 2] = Kr[0, 2] = 0.0
            if not (np.allclose(Kl, Kr) and not self.left.has_distortion and not self.right.has_distortion):
                raise InputError(
                    "a rectified rig needs the same K on both sides (only the right cx may differ, "
                    "by doffs) and zero distortion; got left K "
                    f"{self.left.K.tolist()}, right K {self.right.K.tolist()}"
                )
            t = self.T_right_left[:3, 3]
            tol = 1e-9 * max(1, abs(t[0]))
            if (not np.allclose(self.T_right_left[:3, :3], np.eye(3), atol=1e-9)
                    or abs(t[1]) > tol or abs(t[2]) > tol):
                raise InputError(
                    "a rectified rig needs T_right_left = pure translation along -x; "
                    f"got t = {t.tolist()}"
                )

    @classmethod
    def from_rectified(cls, f: float, cx: float, cy: float, baseline: float, size, *,
                       doffs: float = 0.0) -> StereoRig:
        """A rectified rig from its focal length, principal point, baseline and disparity offset.

        Parameters
        ----------
        f, cx, cy : float
            Focal length and left principal point, pixels.
        baseline : float
            Distance between the optical centres, metres (> 0).
        size : (int, int)
            Image ``(width, height)``.
        doffs : float
            Right principal point's ``cx`` minus the left's, pixels (Middlebury's ``doffs``);
            0 for the usual rectification.

        Returns
        -------
        StereoRig
            Left ``K = [[f,0,cx],[0,f,cy],[0,0,1]]``, right the same with ``cx + doffs``,
            ``T_right_left`` a translation of ``(-baseline, 0, 0)``.
        """
        if isinstance(doffs, bool) or not isinstance(doffs, numbers.Real) or not math.isfinite(doffs):
            raise InputError(f"doffs must be a finite number of pixels; got {doffs!r}")
        left = Camera.from_intrinsics(f, f, cx, cy, size)
        right = Camera.from_intrinsics(f, f, cx + float(doffs), cy, size)
        T = np.eye(4)
        T[0, 3] = -float(baseline)
        return cls(left=left, right=right, T_right_left=T, rectified=True)

    @property
    def baseline(self) -> float:
        """Distance between the optical centres in metres."""
        return float(np.linalg.norm(self.T_right_left[:3, 3]))

    @property
    def size(self) -> tuple[int, int]:
        """Image ``(width, height)``."""
        return self.left.size

    def _need_rectified(self, what: str) -> None:
        if not self.rectified:
            raise InputError(f"{what} needs a rectified rig; rectify it first (stereoslam.camera.rectify)")

    @property
    def f(self) -> float:
        """Focal length in pixels of the rectified rig."""
        self._need_rectified("f")
        return self.left.fx

    @property
    def cx(self) -> float:
        self._need_rectified("cx")
        return self.left.cx

    @property
    def cy(self) -> float:
        self._need_rectified("cy")
        return self.left.cy

    @property
    def doffs(self) -> float:
        """Disparity offset in pixels: the right camera's ``cx`` minus the left's.

        Middlebury's ``doffs`` (calib.txt): a point at depth ``Z`` has disparity
        ``d = f B / Z - doffs``. 0.0 for the usual rectification (equal principal points).
        """
        self._need_rectified("doffs")
        return self.right.cx - self.left.cx

    @property
    def Q(self) -> np.ndarray:
        """4x4 reprojection matrix: ``[X Y Z W]^T = Q [u v d 1]^T`` (OpenCV's convention).

        ``Q[3, 2] = 1 / B`` and ``Q[3, 3] = doffs / B``, as ``cv2.stereoRectify`` writes
        ``(cx - cx') / Tx`` with ``Tx = -B``, so ``cv2.reprojectImageTo3D(d, Q)`` gives
        ``Z = f B / (d + doffs)``.
        """
        self._need_rectified("Q")
        f, cx, cy, B = self.f, self.cx, self.cy, self.baseline
        return np.array(
            [[1.0, 0, 0, -cx], [0, 1.0, 0, -cy], [0, 0, 0, f], [0, 0, 1.0 / B, self.doffs / B]],
            dtype=np.float64,
        )

    def depth_from_disparity(self, d):
        """Depth of disparities.

        Parameters
        ----------
        d : array_like
            Left-referenced disparity, pixels.

        Returns
        -------
        ndarray float64, the shape of ``d``
            ``Z = f B / (d + doffs)`` metres; NaN where ``d + doffs <= 0`` or ``d`` is NaN.
        """
        d = np.asarray(d, dtype=np.float64) + self.doffs
        with np.errstate(divide="ignore", invalid="ignore"):
            z = self.f * self.baseline / d
        return np.where(d > 0, z, np.nan)

    def disparity_from_depth(self, z):
        """Disparity of depths, the inverse of :meth:`depth_from_disparity`.

        Parameters
        ----------
        z : array_like
            Depth along the left optical axis, metres.

        Returns
        -------
        ndarray float64, the shape of ``z``
            ``d = f B / Z - doffs`` pixels; NaN where ``z <= 0`` or ``z`` is NaN.
        """
        z = np.asarray(z, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            d = self.f * self.baseline / z - self.doffs
        return np.where(z > 0, d, np.nan)

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, StereoRig)
            and self.left == other.left
            and self.right == other.right
            and np.array_equal(self.T_right_left, other.T_right_left)
            and self.rectified == other.rectified
        )

    __hash__ = None

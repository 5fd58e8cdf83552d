"""Vectorised pinhole projection with radial-tangential distortion (OpenCV's model).

Model (Brown-Conrady "plumb bob", the model of ``cv2.projectPoints``). A point ``X = (X, Y, Z)``
in the camera frame (x right, y down, z forward, metres) has normalised coordinates
``x = X / Z, y = Y / Z``, ``r^2 = x^2 + y^2`` and distorted normalised coordinates::

    radial = 1 + k1 r^2 + k2 r^4 + k3 r^6
    x'' = x radial + 2 p1 x y + p2 (r^2 + 2 x^2)
    y'' = y radial + p1 (r^2 + 2 y^2) + 2 p2 x y

and the pixel is ``u = fx x'' + s y'' + cx``, ``v = fy y'' + cy`` (``s = K[0, 1]`` skew, zero
for every OpenCV-calibrated camera; OpenCV ignores it). Undistortion inverts the distortion by
OpenCV's fixed-point iteration followed by Newton's method until the step is below
``UndistortConfig.tol``, so it is exact to rounding where OpenCV's default (5 fixed-point steps)
is not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_finite, check_float, check_int
from stereoslam.camera import _kernels
from stereoslam.camera.model import Camera
from stereoslam.errors import ConfigError, InputError


@dataclass(frozen=True)
class UndistortConfig:
    """Parameters of the iterative undistortion.

    Attributes
    ----------
    n_fixed : int
        Fixed-point iterations (OpenCV's scheme) before Newton's method; OpenCV uses 5.
    max_newton : int
        Upper bound on Newton iterations.
    tol : float
        Stop when the Newton step (normalised units) is below this.
    max_residual : float
        A point whose re-distorted position misses the input by more than this (normalised
        units; 1e-9 is about 1e-6 px at f = 1000) did not converge and is returned as NaN.
    """

    n_fixed: int = 5
    max_newton: int = 20
    tol: float = 1e-15
    max_residual: float = 1e-9

    def __post_init__(self):
        check_int("n_fixed", self.n_fixed, 0)
        check_int("max_newton", self.max_newton, 0)
        if self.n_fixed + self.max_newton == 0:
            raise ConfigError("n_fixed and max_newton must not both be 0")
        check_float("tol", self.tol, 0.0, lo_open=True)
        check_float("max_residual", self.max_residual, 0.0, lo_open=True)


def _check_camera(camera) -> Camera:
    if not isinstance(camera, Camera):
        raise InputError(f"camera must be a stereoslam Camera; got {type(camera).__name__}")
    return camera


def _as_points(arr, ncols: int, name: str) -> tuple[np.ndarray, tuple]:
    a = np.asarray(arr)
    if a.dtype.kind not in "fiu":
        raise InputError(f"{name} must be numeric; got dtype {a.dtype}")
    if a.ndim == 0 or a.shape[-1] != ncols:
        raise InputError(f"{name} must have shape (..., {ncols}); got {a.shape}")
    lead = a.shape[:-1]
    a = np.ascontiguousarray(a.reshape(-1, ncols), dtype=np.float64)
    check_finite(a, name)
    return a, lead


def distort_points(camera: Camera, xy) -> np.ndarray:
    """Distort normalised coordinates and map them to pixels.

    Parameters
    ----------
    camera : Camera
    xy : (..., 2) array_like
        Undistorted normalised coordinates ``(X / Z, Y / Z)``.

    Returns
    -------
    uv : (..., 2) float64
        Pixel coordinates ``(u, v)`` in the (distorted) image.
    """
    camera = _check_camera(camera)
    pts, lead = _as_points(xy, 2, "xy")
    d = _kernels.distort_normalized(pts, camera.dist)
    K = camera.K
    uv = np.empty_like(d)
    uv[:, 0] = K[0, 0] * d[:, 0] + K[0, 1] * d[:, 1] + K[0, 2]
    uv[:, 1] = K[1, 1] * d[:, 1] + K[1, 2]
    return uv.reshape(*lead, 2)


def project_points(camera: Camera, X_cam) -> np.ndarray:
    """Project 3-D points given in the camera frame to pixels (with distortion).

    Parameters
    ----------
    camera : Camera
    X_cam : (..., 3) array_like
        Points in the camera frame, metres (x right, y down, z forward).

    Returns
    -------
    uv : (..., 2) float64
        Pixel coordinates; NaN for points with ``Z <= 0`` (behind the camera).

    Examples
    --------
    >>> cam = Camera.from_intrinsics(500, 500, 320, 240, (640, 480))
    >>> project_points(cam, [[0.1, 0.0, 1.0]])
    array([[370., 240.]])
    """
    camera = _check_camera(camera)
    X, lead = _as_points(X_cam, 3, "X_cam")
    Z = X[:, 2]
    ok = Z > 0
    xy = np.full((X.shape[0], 2), np.nan)
    xy[ok] = X[ok, :2] / Z[ok, None]
    uv = np.full_like(xy, np.nan)
    if np.any(ok):
        uv[ok] = distort_points(camera, xy[ok])
    return uv.reshape(*lead, 2)


def undistort_points(camera: Camera, uv, config: UndistortConfig | None = None) -> np.ndarray:
    """Pixels of the distorted image to undistorted normalised coordinates (iterative).

    Parameters
    ----------
    camera : Camera
    uv : (..., 2) array_like
        Pixel coordinates in the distorted image.
    config : UndistortConfig, optional

    Returns
    -------
    xy : (..., 2) float64
        Normalised coordinates ``(X / Z, Y / Z)``; NaN where the inversion did not converge
        (far outside the region where the distortion polynomial is invertible).
    """
    camera = _check_camera(camera)
    cfg = config or UndistortConfig()
    pts, lead = _as_points(uv, 2, "uv")
    K = camera.K
    yd = (pts[:, 1] - K[1, 2]) / K[1, 1]
    xd = (pts[:, 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
    xyd = np.ascontiguousarray(np.stack([xd, yd], axis=1))
    if not camera.has_distortion:
        return xyd.reshape(*lead, 2)
    xy = _kernels.undistort_normalized(xyd, camera.dist, cfg.n_fixed, cfg.max_newton, cfg.tol,
                                       cfg.max_residual)
    return xy.reshape(*lead, 2)


def undistort_pixels(camera: Camera, uv, K_new=None, R=None, config: UndistortConfig | None = None):
    """Undistort (and optionally rotate) pixels into a new ideal pinhole image.

    The sparse equivalent of ``cv2.undistortPoints(uv, K, dist, R=R, P=K_new)``.

    Parameters
    ----------
    camera : Camera
    uv : (..., 2) array_like
        Pixels of the distorted image.
    K_new : (3, 3) or (3, 4) array_like, optional
        Intrinsics (or projection matrix, whose left 3x3 is used) of the output image;
        defaults to ``camera.K``.
    R : (3, 3) array_like, optional
        Rotation taking the source camera frame into the output camera frame.

    Returns
    -------
    uv_new : (..., 2) float64
    """
    xy = undistort_points(camera, uv, config)
    lead = xy.shape[:-1]
    xy = xy.reshape(-1, 2)
    K_new = camera.K if K_new is None else np.asarray(K_new, dtype=np.float64)
    if K_new.shape not in ((3, 3), (3, 4)):
        raise InputError(f"K_new must be 3x3 or 3x4; got {K_new.shape}")
    R = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
    if R.shape != (3, 3):
        raise InputError(f"R must be 3x3; got {R.shape}")
    M = K_new[:, :3] @ R  # pixel of ray (x, y, 1): M @ (x, y, 1); written out below (no BLAS)
    x, y = xy[:, 0], xy[:, 1]
    pw = M[2, 0] * x + M[2, 1] * y + M[2, 2]
    out = np.empty_like(xy)
    with np.errstate(invalid="ignore", divide="ignore"):
        out[:, 0] = (M[0, 0] * x + M[0, 1] * y + M[0, 2]) / pw
        out[:, 1] = (M[1, 0] * x + M[1, 1] * y + M[1, 2]) / pw
    return out.reshape(*lead, 2)


def unproject(camera: Camera, uv, depth=None, config: UndistortConfig | None = None) -> np.ndarray:
    """Back-project pixels to rays or 3-D points in the camera frame.

    Parameters
    ----------
    camera : Camera
    uv : (..., 2) array_like
        Pixel coordinates in the (distorted) image.
    depth : float or (...,) array_like, optional
        Depth ``Z`` in metres (distance along the optical axis, not along the ray).

    Returns
    -------
    X : (..., 3) float64
        Without ``depth``: rays ``(x, y, 1)`` with unit ``Z``. With ``depth``: the points
        ``Z * (x, y, 1)`` in metres. Rows are NaN where undistortion did not converge.
    """
    xy = undistort_points(camera, uv, config)
    rays = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
    if depth is None:
        return rays
    z = np.asarray(depth, dtype=np.float64)
    try:
        z = np.broadcast_to(z, xy.shape[:-1])
    except ValueError as exc:
        raise InputError(f"depth must be a scalar or have shape {xy.shape[:-1]}; got {z.shape}") from exc
    return rays * z[..., None]

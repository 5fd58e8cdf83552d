"""Dense disparity to a coloured 3-D point cloud through the rig's reprojection matrix Q.

``[X, Y, Z, W]^T = Q [u, v, d, 1]^T`` and the point is ``(X, Y, Z) / W``; for a rectified rig
this is ``Z = f B / (d + doffs)``, ``X = (u - cx) Z / f``, ``Y = (v - cy) Z / f`` in the LEFT camera frame
(x right, y down, z forward, metres), the same as :func:`stereoslam.geometry.triangulation.triangulate`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import InputError


@dataclass(frozen=True)
class PointCloud:
    """Points with optional colours and the pixels they came from.

    Attributes
    ----------
    xyz : (N, 3) float32
        Left-camera-frame points, metres.
    rgb : (N, 3) uint8 or None
        Colours (grey images give three equal channels).
    uv : (N, 2) int32
        Source pixel ``(u, v)`` of each point.
    """

    xyz: np.ndarray
    rgb: np.ndarray | None
    uv: np.ndarray

    def __len__(self) -> int:
        return int(self.xyz.shape[0])


def disparity_to_points(disparity, rig: StereoRig, image=None, *, mask=None, min_valid_disparity: float = 0.0,
                        max_depth: float | None = None) -> PointCloud:
    """Reproject every valid disparity pixel to 3-D.

    Parameters
    ----------
    disparity : (H, W) float
        Left-referenced disparity in pixels, NaN (or inf) where invalid.
    rig : StereoRig
        Rectified rig; its size must equal the map's ``(W, H)``.
    image : (H, W) or (H, W, 3) uint8, optional
        Left image giving the colours.
    mask : (H, W) bool, optional
        Use only these pixels.
    min_valid_disparity : float
        Validity threshold, pixels: keep ``d > min_valid_disparity`` (>= 0). Pixels with
        ``d + rig.doffs <= 0`` (at or beyond infinity) are always dropped. Not a searched range.
    max_depth : float, optional
        Drop points farther than this (metres).

    Returns
    -------
    PointCloud
        Points in raster order of their pixels.
    """
    if not isinstance(rig, StereoRig):
        raise InputError(f"rig must be a StereoRig; got {type(rig).__name__}")
    if not rig.rectified:
        raise InputError("disparity_to_points needs a rectified rig; rectify it first")
    D = np.asarray(disparity)
    if D.ndim != 2 or D.size == 0 or D.dtype.kind != "f":
        raise InputError(f"disparity must be a non-empty (H, W) float map; got {D.dtype} {D.shape}")
    h, w = D.shape
    if rig.size != (w, h):
        raise InputError(f"rig size {rig.size} does not match the disparity map's (width, height) {(w, h)}")
    if not (np.isfinite(min_valid_disparity) and min_valid_disparity >= 0):
        raise InputError(f"min_valid_disparity must be a finite number >= 0; got {min_valid_disparity}")
    if max_depth is not None and not (np.isfinite(max_depth) and max_depth > 0):
        raise InputError(f"max_depth must be a positive number or None; got {max_depth}")
    valid = np.isfinite(D) & (D > min_valid_disparity) & (D + rig.doffs > 0)
    if mask is not None:
        m = np.asarray(mask)
        if m.shape != D.shape:
            raise InputError(f"mask must have the disparity map's shape {D.shape}; got {m.shape}")
        valid &= m.astype(bool)
    v, u = np.nonzero(valid)
    d = D[v, u].astype(np.float64)
    Q = rig.Q
    hom = np.stack([u, v, d, np.ones_like(d)], axis=0).astype(np.float64)
    X = Q @ hom
    xyz = (X[:3] / X[3]).T
    if max_depth is not None:
        keep = xyz[:, 2] <= max_depth
        xyz, u, v = xyz[keep], u[keep], v[keep]
    rgb = None
    if image is not None:
        img = np.asarray(image)
        if img.dtype != np.uint8 or img.shape[:2] != D.shape or img.ndim not in (2, 3) or (
            img.ndim == 3 and img.shape[2] != 3
        ):
            raise InputError(
                f"image must be uint8 (H, W) or (H, W, 3) matching the map {D.shape}; got {img.dtype} {img.shape}"
            )
        rgb = img[v, u]
        if rgb.ndim == 1:
            rgb = np.repeat(rgb[:, None], 3, axis=1)
        rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    return PointCloud(xyz=xyz.astype(np.float32), rgb=rgb, uv=np.stack([u, v], axis=1).astype(np.int32))

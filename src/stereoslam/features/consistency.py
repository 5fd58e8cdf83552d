"""Kalomiros and Lygouras's left-right feature consistency check.

"Each corner feature in the left stereo frame is compared to the corresponding pixel in the
right image frame. The corresponding feature is found by displacement according to the
disparity value." Here a left corner ``(u, v)`` with dense left disparity ``d = D[v, u]`` (the
nearest pixel of the map; NaN = no disparity) is kept when some right corner lies within
``tol`` pixels (Euclidean) of ``(u - d, v)``. Any dense method may supply ``D``.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import InputError
from stereoslam.features.types import Features


@dataclass(frozen=True)
class ConsistencyResult:
    """Outcome of :func:`check_feature_consistency`.

    Attributes
    ----------
    mask : (N,) bool
        True for the left features that passed.
    disparity : (N,) float32
        Disparity read at each left feature (NaN where the map has none).
    right_index : (N,) int64
        Index of the nearest right corner to ``(u - d, v)``, -1 when none within ``tol``.
    distance : (N,) float32
        Distance to that corner in pixels (inf when none).
    """

    mask: np.ndarray
    disparity: np.ndarray
    right_index: np.ndarray
    distance: np.ndarray

    def __len__(self) -> int:
        return int(self.mask.shape[0])


def check_feature_consistency(
    feats_left: Features, feats_right: Features, disparity, tol: float = 1.0
) -> ConsistencyResult:
    """Keep left corners whose disparity points at a right corner (Kalomiros and Lygouras).

    Parameters
    ----------
    feats_left, feats_right : Features
        Corners of the left and right image.
    disparity : (H, W) float
        Left-referenced dense disparity (``x_right = x_left - d``), NaN where invalid.
    tol : float
        Largest accepted distance in pixels between ``(u - d, v)`` and a right corner, >= 0.

    Returns
    -------
    ConsistencyResult
        ``feats_left.subset(result.mask)`` gives the surviving features.

    Examples
    --------
    >>> import numpy as np
    >>> L = Features([[10, 5], [20, 5]], [1, 1]); R = Features([[7, 5]], [1])
    >>> D = np.full((10, 30), 3.0, np.float32)
    >>> check_feature_consistency(L, R, D).mask.tolist()
    [True, False]
    """
    for name, f in (("feats_left", feats_left), ("feats_right", feats_right)):
        if not isinstance(f, Features):
            raise InputError(f"{name} must be a Features result; got {type(f).__name__}")
    D = np.asarray(disparity)
    if D.ndim != 2 or D.size == 0 or D.dtype.kind != "f":
        raise InputError(f"disparity must be a non-empty (H, W) float map; got {D.dtype} {D.shape}")
    if not (np.isfinite(tol) and tol >= 0):
        raise InputError(f"tol must be a finite number >= 0; got {tol}")
    h, w = D.shape
    n = len(feats_left)
    u = np.rint(feats_left.uv[:, 0]).astype(np.int64)
    v = np.rint(feats_left.uv[:, 1]).astype(np.int64)
    if n and np.any((u < 0) | (u >= w) | (v < 0) | (v >= h)):
        raise InputError(f"feats_left has points outside the {w}x{h} disparity map")
    d = D[v, u].astype(np.float32) if n else np.zeros(0, np.float32)
    right_index = np.full(n, -1, np.int64)
    distance = np.full(n, np.inf, np.float32)
    ok = np.isfinite(d)
    if n and len(feats_right) and ok.any():
        from scipy.spatial import cKDTree

        target = np.stack([feats_left.uv[ok, 0] - d[ok], feats_left.uv[ok, 1]], axis=1)
        dist, idx = cKDTree(feats_right.uv.astype(np.float64)).query(target, k=1)
        hit = dist <= tol
        sel = np.flatnonzero(ok)
        right_index[sel[hit]] = idx[hit]
        distance[sel[hit]] = dist[hit]
    return ConsistencyResult(mask=right_index >= 0, disparity=d, right_index=right_index, distance=distance)

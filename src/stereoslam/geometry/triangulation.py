"""Triangulation of rectified stereo measurements and first-order covariance propagation.

For a rectified rig with focal length ``f`` (pixels), left principal point ``(cx, cy)``,
baseline ``B`` (metres) and disparity offset ``doffs`` (the right ``cx`` minus the left's,
pixels; 0 unless the principal points differ, as in Middlebury's ``calib.txt``), a left-image
pixel ``(u, v)`` with left-referenced disparity ``d`` (``x_right = u - d``) is the point, in the
LEFT camera frame (x right, y down, z forward), with ``e = d + doffs``,

    Z = f B / e,   X = (u - cx) Z / f = (u - cx) B / e,   Y = (v - cy) B / e

("Stereo Calculation of Significant Points Using a FPGA", sec. 3, writes ``X = B x / d``,
``Y = B y / d`` with ``x, y`` measured from the principal point, ``doffs = 0``). Its Jacobian
with respect to ``(u, v, d)`` is

    J = [[B/e, 0,   -(u - cx) B / e^2],
         [0,   B/e, -(v - cy) B / e^2],
         [0,   0,   -f B / e^2      ]]

and, for independent pixel noise ``sigma_u, sigma_v, sigma_d``, the covariance of ``(X, Y, Z)``
is ``J diag(sigma_u^2, sigma_v^2, sigma_d^2) J^T`` (first order; exact to ``O(sigma_d^2/e^2)``).
Disparities with ``d + doffs <= 0`` (at or beyond infinity) or non-finite give NaN points.

References
----------
.. [1] "Stereo Calculation of Significant Points Using a FPGA".
"""

from __future__ import annotations

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import InputError


def _rig_params(rig) -> tuple[float, float, float, float, float]:
    if not isinstance(rig, StereoRig):
        raise InputError(f"rig must be a stereoslam StereoRig; got {type(rig).__name__}")
    if not rig.rectified:
        raise InputError(
            "triangulation needs a rectified rig (Z = f B / (d + doffs) holds only for row-aligned "
            "undistorted images); rectify it first (stereoslam.camera.rectify)"
        )
    return rig.f, rig.cx, rig.cy, rig.baseline, rig.doffs


def _as_uvd(uv, d) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    uv = np.asarray(uv, dtype=np.float64)
    if uv.ndim == 1 and uv.shape[0] == 2:
        uv = uv[None, :]
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise InputError(f"uv must have shape (N, 2); got {uv.shape}")
    d = np.asarray(d, dtype=np.float64).reshape(-1)
    if d.shape[0] != uv.shape[0]:
        raise InputError(f"d must have one disparity per point, shape ({uv.shape[0]},); got {d.shape}")
    if not np.all(np.isfinite(uv)):
        raise InputError("uv holds non-finite values; expected finite pixel coordinates")
    return uv[:, 0], uv[:, 1], d


def triangulate(uv, d, rig: StereoRig) -> np.ndarray:
    """3-D points in the left camera frame from left pixels and disparities.

    Parameters
    ----------
    uv : (N, 2) float
        Left-image pixels ``(u, v)``.
    d : (N,) float
        Disparities in pixels, ``x_right = u - d``; ``d + rig.doffs <= 0`` or NaN give a NaN row.
    rig : StereoRig
        Rectified rig (``rig.rectified`` must be True).

    Returns
    -------
    (N, 3) float64
        ``(X, Y, Z)`` metres.

    Examples
    --------
    >>> rig = StereoRig.from_rectified(500.0, 320.0, 240.0, 0.1, (640, 480))
    >>> triangulate([[320.0, 240.0]], [25.0], rig).round(6).tolist()
    [[0.0, 0.0, 2.0]]
    """
    f, cx, cy, B, doffs = _rig_params(rig)
    u, v, d = _as_uvd(uv, d)
    e = d + doffs
    ok = np.isfinite(e) & (e > 0)
    inv = np.full(d.shape, np.nan)
    inv[ok] = B / e[ok]
    return np.stack([(u - cx) * inv, (v - cy) * inv, f * inv], axis=1)


def triangulation_jacobian(uv, d, rig: StereoRig) -> np.ndarray:
    """Jacobian ``d(X, Y, Z) / d(u, v, d)`` of :func:`triangulate`.

    Parameters
    ----------
    uv : (N, 2) float
    d : (N,) float
    rig : StereoRig (rectified)

    Returns
    -------
    (N, 3, 3) float64
        Row ``i`` is the gradient of ``X``, ``Y``, ``Z``; columns are ``u``, ``v``, ``d``. NaN
        for invalid disparities.
    """
    f, cx, cy, B, doffs = _rig_params(rig)
    u, v, d = _as_uvd(uv, d)
    e = d + doffs
    ok = np.isfinite(e) & (e > 0)
    inv = np.full(d.shape, np.nan)
    inv[ok] = 1.0 / e[ok]
    J = np.zeros((len(d), 3, 3))
    J[:, 0, 0] = B * inv
    J[:, 1, 1] = B * inv
    J[:, 0, 2] = -(u - cx) * B * inv * inv
    J[:, 1, 2] = -(v - cy) * B * inv * inv
    J[:, 2, 2] = -f * B * inv * inv
    J[~ok] = np.nan
    return J


def _as_sigma(s, n: int, name: str) -> np.ndarray:
    s = np.asarray(s, dtype=np.float64)
    if s.ndim == 0:
        s = np.full(n, float(s))
    s = s.reshape(-1)
    if s.shape[0] != n:
        raise InputError(f"{name} must be a scalar or have shape ({n},); got {s.shape}")
    if not np.all(np.isfinite(s)) or np.any(s < 0):
        raise InputError(f"{name} must hold finite values >= 0 (pixels)")
    return s


def triangulate_with_covariance(uv, d, rig: StereoRig, sigma_u=0.5, sigma_v=0.5, sigma_d=0.5):
    """Points and their first-order 3x3 covariances.

    Parameters
    ----------
    uv : (N, 2) float
    d : (N,) float
    rig : StereoRig (rectified)
    sigma_u, sigma_v, sigma_d : float or (N,) float
        Standard deviations of ``u``, ``v``, ``d`` in pixels (independent).

    Returns
    -------
    xyz : (N, 3) float64
        Left-camera-frame points, metres.
    cov : (N, 3, 3) float64
        ``J diag(sigma_u^2, sigma_v^2, sigma_d^2) J^T``, m^2; NaN for invalid disparities.
    """
    xyz = triangulate(uv, d, rig)
    J = triangulation_jacobian(uv, d, rig)
    n = xyz.shape[0]
    var = np.stack(
        [_as_sigma(sigma_u, n, "sigma_u") ** 2, _as_sigma(sigma_v, n, "sigma_v") ** 2,
         _as_sigma(sigma_d, n, "sigma_d") ** 2],
        axis=1,
    )
    cov = np.einsum("nij,nj,nkj->nik", J, var, J)
    return xyz, cov


def project_to_stereo(xyz, rig: StereoRig) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`triangulate`: left pixels and disparities of left-frame points.

    Parameters
    ----------
    xyz : (N, 3) float
        Points in the left camera frame, ``Z > 0``.
    rig : StereoRig (rectified)

    Returns
    -------
    uv : (N, 2) float64
    d : (N,) float64
        ``d = f B / Z - doffs``; NaN where ``Z <= 0``.
    """
    f, cx, cy, B, doffs = _rig_params(rig)
    p = np.asarray(xyz, dtype=np.float64)
    if p.ndim == 1 and p.shape[0] == 3:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"xyz must have shape (N, 3); got {p.shape}")
    z = p[:, 2]
    ok = np.isfinite(z) & (z > 0)
    iz = np.full(z.shape, np.nan)
    iz[ok] = 1.0 / z[ok]
    uv = np.stack([f * p[:, 0] * iz + cx, f * p[:, 1] * iz + cy], axis=1)
    return uv, f * B * iz - doffs

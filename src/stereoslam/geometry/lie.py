"""SE(3) and Sim(3) Lie groups: exponential and logarithm maps, adjoints, inverses.

Conventions (as Sophus, which LSD-SLAM uses):

- A twist ``xi = (v, w)`` of shape ``(6,)`` puts the translational part ``v`` first and the
  rotation vector ``w`` (axis times angle, radians) last; ``se3_exp(xi)`` is the 4x4 matrix
  exponential of ``[[hat(w), v], [0, 0]]``.
- A Sim(3) tangent ``zeta = (v, w, sigma)`` of shape ``(7,)`` adds the log-scale ``sigma``;
  ``sim3_exp(zeta)`` is the matrix exponential of ``[[hat(w) + sigma I, v], [0, 0]]`` and has
  the form ``[[s R, t], [0, 1]]`` with ``s = exp(sigma)``.
- Transforms are named ``T_a_b`` (takes points in frame b into frame a) by their callers; the
  functions here are frame-agnostic.

The Sim(3) left Jacobian ``V = integral_0^1 exp(u (hat(w) + sigma I)) du`` is evaluated by
20-point Gauss-Legendre quadrature of its three scalar coefficients, which is exact to machine
precision for the smooth integrands and needs no small-angle or small-scale special cases.
"""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError

__all__ = [
    "hat",
    "vee",
    "so3_exp",
    "so3_log",
    "se3_exp",
    "se3_log",
    "se3_inverse",
    "se3_adjoint",
    "sim3_exp",
    "sim3_log",
    "sim3_inverse",
    "sim3_adjoint",
    "sim3_scale",
]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(20)
_GL_U = 0.5 * (_GL_X + 1.0)  # nodes on [0, 1]
_GL_W = 0.5 * _GL_W


def _vec(x, n: int, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (n,):
        raise InputError(f"{name} must have shape ({n},); got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} holds non-finite values; expected finite numbers")
    return a


def _mat4(T, name: str) -> np.ndarray:
    a = np.asarray(T, dtype=np.float64)
    if a.shape != (4, 4):
        raise InputError(f"{name} must be a 4x4 matrix; got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} holds non-finite values; expected finite numbers")
    if not np.allclose(a[3], [0.0, 0.0, 0.0, 1.0]):
        raise InputError(f"{name} last row must be [0, 0, 0, 1]; got {a[3].tolist()}")
    return a


def hat(w) -> np.ndarray:
    """Skew-symmetric matrix ``[w]x`` of a 3-vector, so that ``hat(w) @ p == cross(w, p)``.

    Parameters
    ----------
    w : (3,) array_like
        Finite 3-vector (any frame, any unit; typically a rotation vector in radians).

    Returns
    -------
    (3, 3) float64
        ``[[0, -w_z, w_y], [w_z, 0, -w_x], [-w_y, w_x, 0]]``.

    Raises
    ------
    InputError
        ``w`` is not a finite ``(3,)`` vector.
    """
    w = _vec(w, 3, "w")
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def vee(W) -> np.ndarray:
    """Inverse of :func:`hat`: the 3-vector of a (3, 3) skew-symmetric matrix.

    Parameters
    ----------
    W : (3, 3) array_like
        Skew-symmetric matrix; only ``W[2, 1]``, ``W[0, 2]`` and ``W[1, 0]`` are read (the
        symmetry is not checked).

    Returns
    -------
    (3,) float64
        ``(W[2, 1], W[0, 2], W[1, 0])``.

    Raises
    ------
    InputError
        ``W`` is not 3x3.
    """
    W = np.asarray(W, dtype=np.float64)
    if W.shape != (3, 3):
        raise InputError(f"vee expects a 3x3 matrix; got shape {W.shape}")
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def _so3_exp(w: np.ndarray) -> np.ndarray:
    th2 = float(w @ w)
    th = np.sqrt(th2)
    W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if th < 1e-5:
        a = 1.0 - th2 / 6.0
        b = 0.5 - th2 / 24.0
    else:
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / th2
    return np.eye(3) + a * W + b * (W @ W)


def so3_exp(w) -> np.ndarray:
    """Rotation matrix ``exp(hat(w))`` (Rodrigues) of a rotation vector ``w`` (radians).

    Parameters
    ----------
    w : (3,) array_like
        Rotation vector: unit axis times angle in radians (a Taylor series is used below
        ``1e-5`` rad).

    Returns
    -------
    (3, 3) float64
        Rotation matrix (orthonormal, determinant 1).

    Raises
    ------
    InputError
        ``w`` is not a finite ``(3,)`` vector.
    """
    return _so3_exp(_vec(w, 3, "w"))


def _so3_log(R: np.ndarray) -> np.ndarray:
    cos_th = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    th = float(np.arccos(cos_th))
    axis_sin = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-5:
        return axis_sin * (1.0 + th * th / 6.0)
    if np.pi - th > 1e-3:
        return axis_sin * (th / np.sin(th))
    # near pi: R = I + 2 n n^T - ... ; take n from the largest diagonal of (R + I) / 2
    B = 0.5 * (R + np.eye(3))
    k = int(np.argmax(np.diag(B)))
    n = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
    n /= np.linalg.norm(n)
    if n @ axis_sin < 0:
        n = -n
    # refine the angle with atan2 for accuracy
    th = float(np.arctan2(np.linalg.norm(axis_sin), cos_th))
    return n * th


def so3_log(R) -> np.ndarray:
    """Rotation vector ``w`` with ``so3_exp(w) == R``, ``|w| <= pi``.

    Parameters
    ----------
    R : (3, 3) array_like
        Rotation matrix (orthonormal, determinant 1 within ``1e-6``; orthonormality itself is
        not checked).

    Returns
    -------
    (3,) float64
        Rotation vector: axis times angle in radians, angle in ``[0, pi]``.

    Raises
    ------
    InputError
        ``R`` is not 3x3, holds NaN/inf, or its determinant is not 1.
    """
    R = np.asarray(R, dtype=np.float64)
    if R.shape != (3, 3):
        raise InputError(f"R must be a 3x3 rotation; got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise InputError("R holds non-finite values; expected finite numbers")
    det = np.linalg.det(R)
    if abs(det - 1.0) > 1e-6:
        raise InputError(f"R must have determinant 1 but det is {det:.6g}")
    return _so3_log(R)


def _sim3_coeffs(w: np.ndarray, sigma: float) -> tuple[float, float, float]:
    """Coefficients of ``V = a I + b W + c W^2`` for ``V = int_0^1 exp(u (W + sigma I)) du``."""
    th = float(np.sqrt(w @ w))
    u = _GL_U
    es = np.exp(sigma * u)
    a = float(_GL_W @ es)
    if th < 1e-8:
        b = float(_GL_W @ (es * u))
        c = float(_GL_W @ (es * 0.5 * u * u))
    else:
        b = float(_GL_W @ (es * np.sin(u * th))) / th
        c = float(_GL_W @ (es * (1.0 - np.cos(u * th)))) / (th * th)
    return a, b, c


def _se3_V(w: np.ndarray) -> np.ndarray:
    th2 = float(w @ w)
    th = np.sqrt(th2)
    W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if th < 1e-5:
        b = 0.5 - th2 / 24.0
        c = 1.0 / 6.0 - th2 / 120.0
    else:
        b = (1.0 - np.cos(th)) / th2
        c = (th - np.sin(th)) / (th2 * th)
    return np.eye(3) + b * W + c * (W @ W)


def se3_exp(xi) -> np.ndarray:
    """4x4 rigid transform ``exp(xi)`` of a twist ``xi = (v, w)``, shape ``(6,)``.

    Parameters
    ----------
    xi : (6,) array_like
        Twist: translational part ``v`` (metres) first, rotation vector ``w`` (radians) last.

    Returns
    -------
    (4, 4) float64
        ``[[exp(hat(w)), V(w) v], [0, 1]]`` with the SE(3) left Jacobian ``V``.

    Raises
    ------
    InputError
        ``xi`` is not a finite ``(6,)`` vector.
    """
    xi = _vec(xi, 6, "xi")
    T = np.eye(4)
    T[:3, :3] = _so3_exp(xi[3:])
    T[:3, 3] = _se3_V(xi[3:]) @ xi[:3]
    return T


def se3_log(T) -> np.ndarray:
    """Twist ``xi = (v, w)`` with ``se3_exp(xi) == T`` for a 4x4 rigid transform ``T``.

    Parameters
    ----------
    T : (4, 4) array_like
        Rigid transform ``[[R, t], [0, 1]]`` (``t`` in metres), e.g. a ``T_a_b``.

    Returns
    -------
    (6,) float64
        ``(v, w)``: translational part (metres) and rotation vector (radians, ``|w| <= pi``).

    Raises
    ------
    InputError
        ``T`` is not a finite 4x4 matrix with last row ``[0, 0, 0, 1]``, or its rotation block
        does not have determinant 1.
    """
    T = _mat4(T, "T")
    w = so3_log(T[:3, :3])
    v = np.linalg.solve(_se3_V(w), T[:3, 3])
    return np.concatenate([v, w])


def se3_inverse(T) -> np.ndarray:
    """Inverse of a 4x4 rigid transform: ``[[R^T, -R^T t], [0, 1]]``.

    Parameters
    ----------
    T : (4, 4) array_like
        Rigid transform ``T_a_b`` (the rotation block is assumed orthonormal, not checked).

    Returns
    -------
    (4, 4) float64
        ``T_b_a``.

    Raises
    ------
    InputError
        ``T`` is not a finite 4x4 matrix with last row ``[0, 0, 0, 1]``.
    """
    T = _mat4(T, "T")
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def se3_adjoint(T) -> np.ndarray:
    """6x6 adjoint of ``T`` for twists ``(v, w)``: ``T exp(xi) T^-1 = exp(Ad_T xi)``.

    ``Ad_T = [[R, hat(t) R], [0, R]]``.

    Parameters
    ----------
    T : (4, 4) array_like
        Rigid transform ``[[R, t], [0, 1]]``.

    Returns
    -------
    (6, 6) float64
        ``Ad_T``, acting on twists ordered ``(v, w)``.

    Raises
    ------
    InputError
        ``T`` is not a finite 4x4 matrix with last row ``[0, 0, 0, 1]``.
    """
    T = _mat4(T, "T")
    R, t = T[:3, :3], T[:3, 3]
    A = np.zeros((6, 6))
    A[:3, :3] = R
    A[:3, 3:] = hat(t) @ R
    A[3:, 3:] = R
    return A


def sim3_exp(zeta) -> np.ndarray:
    """4x4 similarity ``[[s R, t], [0, 1]]`` = ``exp(zeta)``, ``zeta = (v, w, sigma)`` (7,).

    Parameters
    ----------
    zeta : (7,) array_like
        Translational part ``v`` (metres), rotation vector ``w`` (radians) and log-scale
        ``sigma`` (``s = exp(sigma)``).

    Returns
    -------
    (4, 4) float64
        ``[[exp(sigma) exp(hat(w)), V v], [0, 1]]`` with the Sim(3) left Jacobian ``V``.

    Raises
    ------
    InputError
        ``zeta`` is not a finite ``(7,)`` vector.
    """
    zeta = _vec(zeta, 7, "zeta")
    v, w, sigma = zeta[:3], zeta[3:6], float(zeta[6])
    a, b, c = _sim3_coeffs(w, sigma)
    W = hat(w)
    V = a * np.eye(3) + b * W + c * (W @ W)
    T = np.eye(4)
    T[:3, :3] = np.exp(sigma) * _so3_exp(w)
    T[:3, 3] = V @ v
    return T


def sim3_scale(S) -> float:
    """Scale ``s > 0`` of a 4x4 similarity ``[[s R, t], [0, 1]]``.

    Parameters
    ----------
    S : (4, 4) array_like
        Similarity transform.

    Returns
    -------
    float
        ``cbrt(det(s R))``.

    Raises
    ------
    InputError
        ``S`` is not a finite 4x4 matrix with last row ``[0, 0, 0, 1]``, or ``det(s R) <= 0``.
    """
    S = _mat4(S, "S")
    det = np.linalg.det(S[:3, :3])
    if det <= 0:
        raise InputError(f"similarity must have a positive determinant; got {det:.6g}")
    return float(np.cbrt(det))


def sim3_log(S) -> np.ndarray:
    """Tangent ``zeta = (v, w, sigma)`` with ``sim3_exp(zeta) == S``.

    Parameters
    ----------
    S : (4, 4) array_like
        Similarity ``[[s R, t], [0, 1]]`` with ``s > 0`` and ``R`` a rotation.

    Returns
    -------
    (7,) float64
        ``(v, w, sigma)``: translational part, rotation vector (radians) and ``log(s)``.

    Raises
    ------
    InputError
        ``S`` is not a finite 4x4 matrix with last row ``[0, 0, 0, 1]``, has ``det <= 0``, or
        its 3x3 block divided by the scale is not orthonormal (``atol = 1e-6``).
    """
    s = sim3_scale(S)
    S = np.asarray(S, dtype=np.float64)
    R = S[:3, :3] / s
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
        raise InputError("similarity's 3x3 block divided by its scale must be a rotation")
    w = _so3_log(R)
    sigma = float(np.log(s))
    a, b, c = _sim3_coeffs(w, sigma)
    W = hat(w)
    V = a * np.eye(3) + b * W + c * (W @ W)
    v = np.linalg.solve(V, S[:3, 3])
    return np.concatenate([v, w, [sigma]])


def sim3_inverse(S) -> np.ndarray:
    """Inverse of a 4x4 similarity: ``[[R^T / s, -R^T t / s], [0, 1]]``.

    Parameters
    ----------
    S : (4, 4) array_like
        Similarity ``S_a_b = [[s R, t], [0, 1]]``.

    Returns
    -------
    (4, 4) float64
        ``S_b_a``.

    Raises
    ------
    InputError
        ``S`` is not a finite 4x4 matrix with last row ``[0, 0, 0, 1]``, or ``det <= 0``.
    """
    s = sim3_scale(S)
    S = np.asarray(S, dtype=np.float64)
    sRt = S[:3, :3].T / (s * s)
    out = np.eye(4)
    out[:3, :3] = sRt
    out[:3, 3] = -sRt @ S[:3, 3]
    return out


def sim3_adjoint(S) -> np.ndarray:
    """7x7 adjoint of a similarity for tangents ``(v, w, sigma)``:
    ``S exp(zeta) S^-1 = exp(Ad_S zeta)``.

    ``Ad_S = [[s R, hat(t) R, -t], [0, R, 0], [0, 0, 1]]``.

    Parameters
    ----------
    S : (4, 4) array_like
        Similarity ``[[s R, t], [0, 1]]``.

    Returns
    -------
    (7, 7) float64
        ``Ad_S``, acting on tangents ordered ``(v, w, sigma)``.

    Raises
    ------
    InputError
        ``S`` is not a finite 4x4 matrix with last row ``[0, 0, 0, 1]``, or ``det <= 0``.
    """
    s = sim3_scale(S)
    S = np.asarray(S, dtype=np.float64)
    R, t = S[:3, :3] / s, S[:3, 3]
    A = np.zeros((7, 7))
    A[:3, :3] = s * R
    A[:3, 3:6] = hat(t) @ R
    A[:3, 6] = -t
    A[3:6, 3:6] = R
    A[6, 6] = 1.0
    return A

"""Trajectory accuracy: absolute trajectory error after Umeyama alignment, and relative pose error.

Shared by every estimator (direct VO/SLAM, FastSLAM, the demo) and their benchmarks.

Definitions (as evo's ``ape``/``rpe`` with ``translation_part``):

- ATE: positions of the estimate are aligned to the ground truth by the rigid (stereo: no
  scale) least-squares transform of Umeyama (1991); ATE RMSE is the root mean square of the
  remaining position differences, in metres, and also reported as a percentage of the ground
  truth path length.
- RPE over ``delta`` frames: ``E_i = (G_i^-1 G_{i+d})^-1 (P_i^-1 P_{i+d})``; RMSE of the
  translation of ``E_i`` (m) and mean of its rotation angle (deg).

References
----------
.. [1] S. Umeyama, "Least-squares estimation of transformation parameters between two point
   patterns", IEEE Trans. Pattern Analysis and Machine Intelligence 13(4) (1991) 376-380.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import InputError

__all__ = ["umeyama", "align_rigid", "ate_rmse", "TrajectoryMetrics", "trajectory_error"]


def umeyama(src, dst, with_scale: bool = False):
    """Least-squares ``(R, t, s)`` with ``dst ~ s R src + t`` (Umeyama 1991).

    Parameters
    ----------
    src, dst : (N, 3) array_like
        Corresponding points (row ``i`` of ``src`` matches row ``i`` of ``dst``), N >= 3, in any
        one unit.
    with_scale : bool
        Estimate the scale ``s`` too (Sim(3), monocular); False: ``s = 1`` (rigid, stereo).

    Returns
    -------
    R : (3, 3) float64
        Rotation (determinant +1; reflections are excluded).
    t : (3,) float64
        Translation, in the unit of ``dst``.
    s : float
        Scale; exactly 1.0 when ``with_scale`` is False.

    Raises
    ------
    InputError
        The arrays are not both ``(N, 3)`` with the same ``N >= 3``.
    """
    src = np.asarray(src, np.float64)
    dst = np.asarray(dst, np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3 or src.shape[0] < 3:
        raise InputError(f"umeyama needs two (N, 3) arrays with N >= 3; got {src.shape} and {dst.shape}")
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    C = xd.T @ xs / src.shape[0]
    U, D, Vt = np.linalg.svd(C)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    s = float(np.trace(np.diag(D) @ S) / (xs**2).sum(1).mean()) if with_scale else 1.0
    t = mu_d - s * R @ mu_s
    return R, t, s


def align_rigid(est: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rigid ``(R (3,3), t (3,))`` taking ``est (N, 3)`` points onto ``ref (N, 3)`` (least squares,
    no scale): :func:`stereoslam.geometry.trajectory.umeyama`.

    Parameters
    ----------
    est, ref : (N, 3) array_like
        Corresponding positions (metres), N >= 3.

    Returns
    -------
    R : (3, 3) float64
        Rotation with ``ref ~ est @ R.T + t``.
    t : (3,) float64
        Translation, metres.

    Raises
    ------
    InputError
        The arrays are not both ``(N, 3)`` with the same ``N >= 3``.
    """
    R, t, _ = umeyama(est, ref)
    return R, t


def ate_rmse(T_est: np.ndarray, T_ref: np.ndarray, *, align: bool = True) -> float:
    """ATE RMSE (m) of positions of ``(N, 4, 4)`` poses, after rigid alignment when ``align``.

    Parameters
    ----------
    T_est, T_ref : (N, 4, 4) array_like
        Estimated and reference poses ``T_world_cam`` of the same frames (only the translation
        columns, metres, are used); N >= 3 when ``align``. NaN rows are not skipped (see
        :func:`trajectory_error` for that).
    align : bool
        Align the estimated positions onto the reference ones first (rigid, no scale).

    Returns
    -------
    float
        Root mean square position difference, metres.

    Raises
    ------
    InputError
        The arrays are not both ``(N, 4, 4)`` of the same N.
    """
    T_est = np.asarray(T_est, dtype=np.float64)
    T_ref = np.asarray(T_ref, dtype=np.float64)
    if T_est.shape != T_ref.shape or T_est.ndim != 3 or T_est.shape[1:] != (4, 4):
        raise InputError(f"expected two (N, 4, 4) trajectories; got {T_est.shape} and {T_ref.shape}")
    pe, pr = T_est[:, :3, 3], T_ref[:, :3, 3]
    if align:
        R, t = align_rigid(pe, pr)
        pe = pe @ R.T + t
    return float(np.sqrt(np.mean(np.sum((pe - pr) ** 2, axis=1))))



@dataclass
class TrajectoryMetrics:
    """ATE and RPE of a trajectory (see the module docstring)."""

    ate_rmse_m: float
    ate_percent: float
    path_length_m: float
    rpe_trans_rmse_m: float
    rpe_rot_mean_deg: float
    n: int

    def as_dict(self) -> dict:
        return {
            "ate_rmse_cm": round(100 * self.ate_rmse_m, 3),
            "ate_percent": round(self.ate_percent, 4),
            "path_m": round(self.path_length_m, 3),
            "rpe_trans_rmse_cm": round(100 * self.rpe_trans_rmse_m, 3),
            "rpe_rot_mean_deg": round(self.rpe_rot_mean_deg, 4),
            "n": self.n,
        }


def trajectory_error(T_est, T_gt, delta: int = 1) -> TrajectoryMetrics:
    """ATE (aligned, no scale) and RPE of ``T_est`` against ``T_gt``.

    Parameters
    ----------
    T_est, T_gt : (N, 4, 4) float
        Poses ``T_world_cam`` of the same frames; rows with NaN in either are left out of the
        ATE (frames not tracked); RPE uses pairs whose both ends are valid.
    delta : int
        RPE frame distance, >= 1.

    Returns
    -------
    TrajectoryMetrics
        ATE RMSE (m) and as a percentage of the ground-truth path length, the path length (m),
        RPE translation RMSE (m) and mean rotation (degrees; NaN when no valid pair exists),
        and the number of valid poses.

    Raises
    ------
    InputError
        The shapes differ or are not ``(N, 4, 4)``, ``delta < 1``, or fewer than 3 poses are
        valid in both.
    """
    E = np.asarray(T_est, np.float64)
    G = np.asarray(T_gt, np.float64)
    if E.shape != G.shape or E.ndim != 3 or E.shape[1:] != (4, 4):
        raise InputError(f"T_est and T_gt must both be (N, 4, 4); got {E.shape} and {G.shape}")
    if delta < 1:
        raise InputError(f"delta must be >= 1; got {delta}")
    ok = np.isfinite(E).all(axis=(1, 2)) & np.isfinite(G).all(axis=(1, 2))
    if ok.sum() < 3:
        raise InputError(f"need at least 3 valid poses; got {int(ok.sum())}")
    pe, pg = E[ok, :3, 3], G[ok, :3, 3]
    R, t, _ = umeyama(pe, pg)
    d = pe @ R.T + t - pg
    ate = float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
    gpos = G[np.isfinite(G).all(axis=(1, 2)), :3, 3]
    length = float(np.sum(np.linalg.norm(np.diff(gpos, axis=0), axis=1)))
    tr, rot = [], []
    for i in range(len(E) - delta):
        j = i + delta
        if not (ok[i] and ok[j]):
            continue
        dg = np.linalg.inv(G[i]) @ G[j]
        de = np.linalg.inv(E[i]) @ E[j]
        err = np.linalg.inv(dg) @ de
        tr.append(np.sum(err[:3, 3] ** 2))
        rot.append(np.degrees(np.arccos(np.clip(0.5 * (np.trace(err[:3, :3]) - 1), -1, 1))))
    rpe_t = float(np.sqrt(np.mean(tr))) if tr else float("nan")
    rpe_r = float(np.mean(rot)) if rot else float("nan")
    pct = 100.0 * ate / length if length > 0 else float("nan")
    return TrajectoryMetrics(ate, pct, length, rpe_t, rpe_r, int(ok.sum()))

"""Accuracy of a FastSLAM run against ground truth: ATE and map RMSE after rigid alignment.

The ATE helpers are :func:`stereoslam.geometry.trajectory.ate_rmse` and
:func:`~stereoslam.geometry.trajectory.align_rigid`, shared with every estimator.

* **Alignment**: the rigid transform ``(R, t)`` (no scale: stereo is metric) minimising
  ``sum ||R p_est + t - p_ref||^2`` over the trajectory positions (Umeyama 1991 / Horn), the
  definition evo uses with ``align=True, correct_scale=False``.
* **ATE RMSE**: ``sqrt(mean ||R p_est_i + t - p_ref_i||^2)`` over the frames.
* **Map RMSE**: the same alignment applied to the landmarks, then
  ``sqrt(mean ||R m_j + t - m_true(id_j)||^2)`` over the map landmarks whose id is a true
  landmark (with ML association the id is the source id of the observation that started the
  landmark - simulation bookkeeping only; duplicates count once each, clutter is left out and
  counted separately).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import InputError
from stereoslam.geometry.trajectory import align_rigid, ate_rmse


@dataclass
class FastSLAMAccuracy:
    """ATE and map errors of one run (metres)."""

    ate_mean: float
    ate_best: float
    map_rmse: float
    n_map: int
    n_matched: int
    n_unmatched: int
    n_true_seen: int


def evaluate_fastslam(result, log) -> FastSLAMAccuracy:
    """Accuracy of a :class:`~stereoslam.slam.fastslam.filter.FastSLAMResult` against the ground truth
    of its :class:`~stereoslam.slam.fastslam.observations.ObservationLog` (see the module docstring).
    Without true landmarks in the log, ``map_rmse`` is NaN.

    Parameters
    ----------
    result : FastSLAMResult
        The filter's output: ``T_world_cam_mean`` and ``T_world_cam_best`` ``(T, 4, 4)`` camera
        poses (metres) and the best particle's ``landmarks`` (world frame, metres, with ids).
    log : ObservationLog
        The run's input, with ``T_world_base_true`` ``(T, 4, 4)`` and optionally
        ``landmarks_true`` ``(M, 3)`` / ``landmark_ids_true`` ``(M,)``. The true camera poses
        are ``T_world_base_true @ T_base_cam``.

    Returns
    -------
    FastSLAMAccuracy
        ``ate_mean`` / ``ate_best``: ATE RMSE (m) of the mean and best camera trajectories,
        each rigidly aligned to the truth; ``map_rmse`` (m): landmark RMSE after the best
        trajectory's alignment over the ``n_matched`` map landmarks whose id is a true
        landmark (NaN when none, or without true landmarks); ``n_map``: map size;
        ``n_unmatched = n_map - n_matched``; ``n_true_seen``: distinct ids >= 0 observed in
        the log.

    Raises
    ------
    InputError
        If the log has no ground-truth poses, or the trajectories are not ``(T, 4, 4)`` of the
        same ``T >= 3`` (needed for the alignment).
    """
    if log.T_world_base_true is None:
        raise InputError("the log has no ground-truth poses to evaluate against")
    Tbc = log.T_base_cam
    T_ref = log.T_world_base_true @ Tbc
    ate_m = ate_rmse(result.T_world_cam_mean, T_ref)
    ate_b = ate_rmse(result.T_world_cam_best, T_ref)
    R, t = align_rigid(result.T_world_cam_best[:, :3, 3], T_ref[:, :3, 3])
    lm = result.landmarks
    if log.landmarks_true is None:  # e.g. the image chain: no true map
        return FastSLAMAccuracy(ate_m, ate_b, float("nan"), len(lm), 0, len(lm), 0)
    pos = {int(i): k for k, i in enumerate(log.landmark_ids_true)}
    rows = [(j, pos[int(i)]) for j, i in enumerate(lm.ids) if int(i) in pos]
    seen = {int(i) for f in log.frames for i in f.ids if int(i) >= 0}
    if rows:
        j, k = (np.asarray(a) for a in zip(*rows, strict=True))
        err = lm.xyz[j] @ R.T + t - log.landmarks_true[k]
        rmse = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    else:
        rmse = float("nan")
    return FastSLAMAccuracy(ate_m, ate_b, rmse, len(lm), len(rows), len(lm) - len(rows), len(seen))

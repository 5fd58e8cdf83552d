"""Landmark maps as CSV: ``id,x,y,z,cxx,cxy,cxz,cyy,cyz,czz,count``.

One row per landmark: its id, world position ``x, y, z`` (metres), the six distinct entries of
its 3x3 position covariance (m^2) and the number of times it was observed. FastSLAM writes its
best particle's map in this form (``map.csv``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.errors import DatasetError

__all__ = ["write_map_csv", "read_map_csv"]


def write_map_csv(path, landmarks) -> Path:
    """Write a :class:`~stereoslam.slam.fastslam.filter.LandmarkMap` as CSV (see the module docstring).

    Parameters
    ----------
    path : str or Path
        Output file (overwritten); missing parent folders are created.
    landmarks : LandmarkMap
        Any object with ``len()``, ``ids (M,)``, ``xyz (M, 3)`` world metres, ``cov (M, 3, 3)``
        m^2 and ``count (M,)``.

    Returns
    -------
    Path
        ``path``: a header line, then one row per landmark (positions with 6 decimals,
        covariances in ``%.6e``).
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    C = landmarks.cov
    with open(p, "w") as fh:
        fh.write("id,x,y,z,cxx,cxy,cxz,cyy,cyz,czz,count\n")
        for i in range(len(landmarks)):
            x, y, z = landmarks.xyz[i]
            c = C[i]
            fh.write(
                f"{int(landmarks.ids[i])},{x:.6f},{y:.6f},{z:.6f},{c[0, 0]:.6e},{c[0, 1]:.6e},"
                f"{c[0, 2]:.6e},{c[1, 1]:.6e},{c[1, 2]:.6e},{c[2, 2]:.6e},{int(landmarks.count[i])}\n"
            )
    return p


def read_map_csv(path):
    """Read ``map.csv``: returns ``(ids (M,), xyz (M, 3), cov (M, 3, 3), count (M,))``.

    Parameters
    ----------
    path : str or Path
        A file written by :func:`write_map_csv` (one header line, 11 comma-separated columns).

    Returns
    -------
    ids : (M,) int64
    xyz : (M, 3) float64
        World positions, metres.
    cov : (M, 3, 3) float64
        Symmetric position covariances, m^2.
    count : (M,) int32
        Observations per landmark.

    Raises
    ------
    DatasetError
        Missing file, a field that is not a number, or rows without 11 columns.
    """
    p = Path(path)
    if not p.is_file():
        raise DatasetError(f"map CSV not found: {p}")
    try:
        a = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise DatasetError(f"{p}: malformed map CSV ({exc})") from exc
    if a.size == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0, np.int32)
    if a.shape[1] != 11:
        raise DatasetError(f"{p}: map CSV rows must have 11 columns; got {a.shape[1]}")
    cov = np.empty((a.shape[0], 3, 3))
    for k, (i, j) in enumerate([(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]):
        cov[:, i, j] = cov[:, j, i] = a[:, 4 + k]
    return a[:, 0].astype(np.int64), a[:, 1:4].copy(), cov, a[:, 10].astype(np.int32)

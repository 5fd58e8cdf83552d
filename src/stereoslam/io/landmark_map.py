"""Landmark maps as CSV: ``id,x,y,z,cxx,cxy,cxz,cyy,cyz,czz,count``.

One row per landmark: its id, world position ``x, y, z`` (metres), the six distinct entries of
its 3x3 position covariance (m^2) and the number of times it was observed. FastSLAM writes its
best particle's map in this form (``map.csv``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.errors import DatasetError
from stereoslam.io._text import number, read_text

__all__ = ["write_map_csv", "read_map_csv"]

_COLUMNS = ("id", "x", "y", "z", "cxx", "cxy", "cxz", "cyy", "cyz", "czz", "count")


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
        fh.write(",".join(_COLUMNS) + "\n")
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
        Missing, binary or non-UTF-8 file, rows without 11 columns, an id or count that is no
        integer (id >= -1), a position or covariance that is no finite number, or a negative
        variance; the message names the file, the line and the field.
    """
    p = Path(path)
    ids, values, counts = [], [], []
    for k, line in enumerate(read_text(p, "map CSV").splitlines(), 1):
        if k == 1 or not line.strip():  # the header
            continue
        where, parts = f"{p}:{k}", line.split(",")
        if len(parts) != len(_COLUMNS):
            raise DatasetError(f"{where}: map CSV rows must have 11 columns ({','.join(_COLUMNS)}); got {len(parts)}")
        ids.append(number(parts[0], where, "id", integer=True, lo=-1, hi=2**63 - 1))
        values.append([number(x, where, name) for x, name in zip(parts[1:10], _COLUMNS[1:10], strict=True)])
        counts.append(number(parts[10], where, "count", integer=True, lo=-(2**31), hi=2**31 - 1))
        if min(values[-1][3], values[-1][6], values[-1][8]) < 0:
            raise DatasetError(f"{where}: the variances cxx, cyy, czz must be >= 0; "
                               f"got {parts[4]}, {parts[7]}, {parts[9]}")
    a = np.array(values, dtype=np.float64).reshape(-1, 9)
    cov = np.empty((a.shape[0], 3, 3))
    for k, (i, j) in enumerate([(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]):
        cov[:, i, j] = cov[:, j, i] = a[:, 3 + k]
    return np.array(ids, dtype=np.int64), a[:, :3].copy(), cov, np.array(counts, dtype=np.int32)

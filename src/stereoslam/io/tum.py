"""TUM trajectories: one pose per line, ``timestamp tx ty tz qx qy qz qw`` (quaternion w-last).

The pose written is ``T_world_cam`` (camera centre and orientation in the world frame), which is
what evo and the TUM benchmark tools expect.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam._validate import writing
from stereoslam.errors import DatasetError, InputError
from stereoslam.io._streaming import StreamingWriter
from stereoslam.io.commit import committed_size, track


def _to_line(t: float, T: np.ndarray) -> str:
    from scipy.spatial.transform import Rotation

    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"T_world_cam must be a finite 4x4 transform; got shape {T.shape}")
    q = Rotation.from_matrix(T[:3, :3]).as_quat()  # x, y, z, w
    x, y, z = T[:3, 3]
    return f"{t:.9f} {x:.9f} {y:.9f} {z:.9f} {q[0]:.9f} {q[1]:.9f} {q[2]:.9f} {q[3]:.9f}\n"


def write_tum(path, t, T_world_cam) -> Path:
    """Write ``t (N,)`` seconds and ``T_world_cam (N, 4, 4)``.

    Parameters
    ----------
    path : str or Path
        Output file (overwritten); missing parent folders are created.
    t : (N,) array_like
        Timestamps in seconds (written with 9 decimals).
    T_world_cam : (N, 4, 4) array_like
        Camera poses: camera frame into world frame, translation in metres; every pose finite.

    Returns
    -------
    Path
        ``path``, with a ``# timestamp tx ty tz qx qy qz qw`` header line.

    Raises
    ------
    InputError
        Shapes are not ``(N,)`` and ``(N, 4, 4)``, or a pose holds NaN/inf.
    """
    t = np.asarray(t, dtype=np.float64).ravel()
    T = np.asarray(T_world_cam, dtype=np.float64)
    if T.ndim != 3 or T.shape[1:] != (4, 4) or len(T) != len(t):
        raise InputError(f"expected t (N,) and T_world_cam (N, 4, 4); got {t.shape} and {T.shape}")
    p = Path(path)
    lines = [_to_line(ti, Ti) for ti, Ti in zip(t, T, strict=True)]  # a bad pose raises before the file is touched
    with writing(p):
        p.parent.mkdir(parents=True, exist_ok=True)
        with open(p, "w") as fh:
            fh.write("# timestamp tx ty tz qx qy qz qw\n")
            fh.writelines(lines)
    return p


class TumWriter(StreamingWriter):
    """Write poses as they come, one flushed line each: a killed run keeps every written pose.

    Inside a run folder the file is tracked by its commit record (:mod:`stereoslam.io.commit`);
    when the run resumes, the writer appends to the committed poses (:attr:`count` included).
    """

    def __init__(self, path):
        self.path = Path(path)
        self.count = 0
        with writing(self.path):
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if track(self.path):
                self.count = sum(1 for ln in self.path.read_text().splitlines() if ln and not ln.startswith("#"))
                self._fh = open(self.path, "a")
            else:
                self._fh = open(self.path, "w")
                self._fh.write("# timestamp tx ty tz qx qy qz qw\n")
            self._fh.flush()

    def write(self, t: float, T_world_cam) -> None:
        line = _to_line(float(t), T_world_cam)
        with writing(self.path):
            self._fh.write(line)
            self._fh.flush()
        self.count += 1


def read_tum(path):
    """Read a TUM file. Returns ``t (N,)`` and ``T_world_cam (N, 4, 4)``.

    Parameters
    ----------
    path : str or Path
        Text file of ``timestamp tx ty tz qx qy qz qw`` lines (spaces or commas); blank lines
        and ``#`` comments are skipped. In a run folder with a commit record only the committed
        part is read (:func:`stereoslam.io.commit.committed_size`): a run killed in the middle
        of a frame may have written that frame's pose without committing it.

    Returns
    -------
    t : (N,) float64
        Timestamps in seconds.
    T_world_cam : (N, 4, 4) float64
        Poses (translation in metres; the quaternion, w last, is normalised by scipy).

    Raises
    ------
    DatasetError
        Missing file, a line without 8 fields, a field that is not a finite number, or a zero
        quaternion.
    """
    from scipy.spatial.transform import Rotation

    p = Path(path)
    if not p.is_file():
        raise DatasetError(f"trajectory file not found: {p}")
    size = committed_size(p)
    with open(p, "rb") as fh:
        text = fh.read(-1 if size is None else size).decode(errors="replace")
    rows = []
    for k, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.replace(",", " ").split()
        if len(parts) != 8:
            raise DatasetError(f"{p}:{k}: expected 8 numbers 't tx ty tz qx qy qz qw'; got {len(parts)}")
        try:
            rows.append([float(x) for x in parts])
        except ValueError as exc:
            raise DatasetError(f"{p}:{k}: not a number ({exc})") from exc
        if not all(np.isfinite(rows[-1])) or sum(q * q for q in rows[-1][4:]) < 1e-12:
            raise DatasetError(f"{p}:{k}: expected finite numbers and a unit quaternion qx qy qz qw; got "
                               f"{' '.join(parts)[:80]!r}")
    a = np.asarray(rows, dtype=np.float64).reshape(-1, 8)
    T = np.tile(np.eye(4), (len(a), 1, 1))
    if len(a):
        T[:, :3, :3] = Rotation.from_quat(a[:, 4:8]).as_matrix()
        T[:, :3, 3] = a[:, 1:4]
    return a[:, 0], T

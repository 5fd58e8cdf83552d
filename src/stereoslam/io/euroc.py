"""EuRoC MAV folders (ASL format)::

    mav0/cam0|cam1/data.csv                      #timestamp [ns],filename
    mav0/cam0|cam1/data/<ns>.png
    mav0/cam0|cam1/sensor.yaml                   T_BS (camera in the body frame), intrinsics,
                                                 radial-tangential distortion, resolution
    mav0/state_groundtruth_estimate0/data.csv    body pose in the world: p xyz, q wxyz (optional)
    mav0/odometry0/data.csv                      #timestamp [ns],v,omega (optional; ``stereoslam
                                                 sim room`` writes it)

Ground truth is the pose of the body (the IMU), so the left camera's is
``T_world_cam0 = T_world_body @ T_BS(cam0)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam._validate import check_transform
from stereoslam.camera.model import StereoRig
from stereoslam.errors import DatasetError, InputError
from stereoslam.io._text import MAX_CONFIG_BYTES, describe, integer_value, load_yaml, number, read_text
from stereoslam.io.rig_formats import MAX_IMAGE_SIDE, calibrated_camera, matrix_field
from stereoslam.io.sources import ListSource

#: A ground-truth sample this close (ns) to a frame is that frame's pose.
GT_TOLERANCE_NS = 10_000_000


_FIELDS = ("T_BS", "intrinsics", "distortion_coefficients", "resolution")
_NS_MAX = 2**63 - 1


def _read_euroc_yaml(path: Path) -> dict:
    doc = load_yaml(read_text(path, "EuRoC sensor file", max_bytes=MAX_CONFIG_BYTES), path)
    if not isinstance(doc, dict):
        raise DatasetError(f"{path}: expected a map of fields ({', '.join(_FIELDS)}); got {describe(doc)}")
    missing = [k for k in _FIELDS if k not in doc]
    if missing:
        raise DatasetError(f"{path}: missing fields {', '.join(missing)}")
    return doc


def _euroc_camera(path: Path):
    """``(camera, T_BS)`` of a ``sensor.yaml``: intrinsics ``fu fv cu cv``, radial-tangential
    distortion, ``resolution: [W, H]``, ``T_BS`` a 4x4 rigid transform (``rows/cols/data`` or a list)."""
    doc = _read_euroc_yaml(path)
    fu, fv, cu, cv = matrix_field(doc, "intrinsics", path, (4,)).tolist()
    w, h = (integer_value(x, path, f"resolution[{i}]", lo=1, hi=MAX_IMAGE_SIDE)
            for i, x in enumerate(matrix_field(doc, "resolution", path, (2,)).tolist()))
    K = [[fu, 0.0, cu], [0.0, fv, cv], [0.0, 0.0, 1.0]]
    camera = calibrated_camera(K, matrix_field(doc, "distortion_coefficients", path), (w, h), path)
    try:
        T = check_transform(matrix_field(doc, "T_BS", path, (4, 4)), "T_BS")
    except InputError as exc:
        raise DatasetError(f"{path}: {exc}") from None
    return camera, T


def _csv_rows(path: Path, what: str):
    """``(line number, stripped fields)`` of the rows of an EuRoC CSV (``#`` lines are comments)."""
    for k, line in enumerate(read_text(path, what).splitlines(), 1):
        if line.strip() and not line.lstrip().startswith("#"):
            yield k, [s.strip() for s in line.split(",")]


def _timestamp(text: str, where: str, last) -> int:
    t = number(text, where, "the timestamp [ns]", integer=True, lo=0, hi=_NS_MAX)
    if last is not None and t <= last:
        raise DatasetError(f"{where}: timestamps must increase; {t} follows {last}")
    return t


def _read_euroc_csv(path: Path):
    stamps, names = [], []
    for k, parts in _csv_rows(path, "EuRoC list"):
        if len(parts) < 2 or not parts[1]:
            raise DatasetError(f"{path}:{k}: expected 'timestamp [ns],filename'; got {','.join(parts)[:60]!r}")
        stamps.append(_timestamp(parts[0], f"{path}:{k}", stamps[-1] if stamps else None))
        names.append(parts[1])
    if not stamps:
        raise DatasetError(f"{path}: no frames (expected lines 'timestamp [ns],filename')")
    return np.asarray(stamps, dtype=np.int64), names


def read_euroc_groundtruth(path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``mav0/state_groundtruth_estimate0/data.csv``: the body (IMU) poses in the world.

    Parameters
    ----------
    path : str or Path
        The CSV: ``#timestamp [ns], p xyz (m), q wxyz`` and more columns, which are ignored.

    Returns
    -------
    t_ns : (N,) int64
        Timestamps in nanoseconds, increasing.
    T_world_body : (N, 4, 4) float64
        Body poses (the quaternion is normalised). ``T_world_cam0 = T_world_body @ T_BS(cam0)``.

    Raises
    ------
    DatasetError
        Missing or unreadable file, a row with fewer than 8 columns, a field that is not a number,
        timestamps that do not increase, or a zero quaternion; the message names the file and line.
    """
    from scipy.spatial.transform import Rotation

    path = Path(path)
    tg, rows = [], []
    for k, parts in _csv_rows(path, "EuRoC ground truth"):
        where = f"{path}:{k}"
        if len(parts) < 8:
            raise DatasetError(f"{where}: expected timestamp, p xyz, q wxyz columns; got {len(parts)} columns")
        tg.append(_timestamp(parts[0], where, tg[-1] if tg else None))
        rows.append([number(x, where, "each of p xyz, q wxyz") for x in parts[1:8]])
        if np.linalg.norm(rows[-1][3:]) < 1e-6:
            raise DatasetError(f"{where}: the quaternion q wxyz must not be zero; got {parts[4:8]}")
    a = np.asarray(rows, dtype=np.float64).reshape(-1, 7)  # p xyz, q wxyz
    T_world_body = np.tile(np.eye(4), (len(a), 1, 1))
    if len(a):
        T_world_body[:, :3, :3] = Rotation.from_quat(a[:, [4, 5, 6, 3]]).as_matrix()  # file: w, x, y, z
        T_world_body[:, :3, 3] = a[:, :3]
    return np.asarray(tg, dtype=np.int64), T_world_body


def _ground_truth(mav: Path, stamps: np.ndarray, T_B_c0: np.ndarray):
    """Per frame ``T_world_cam0`` from the nearest body pose within 10 ms, None where there is none."""
    path = mav / "state_groundtruth_estimate0" / "data.csv"
    if not path.is_file():
        return None
    tg, T_all = read_euroc_groundtruth(path)
    if not len(tg):
        return None
    j = np.searchsorted(tg, stamps).clip(1, len(tg) - 1) if len(tg) > 1 else np.zeros(len(stamps), int)
    if len(tg) > 1:
        j = np.where(np.abs(tg[j - 1] - stamps) < np.abs(tg[j] - stamps), j - 1, j)
    T_world_body = T_all[j]
    covered = np.abs(tg[j] - stamps) <= GT_TOLERANCE_NS
    if not covered.any():
        return None
    return [T @ T_B_c0 if ok else None for T, ok in zip(T_world_body, covered, strict=True)]


class EurocSource(ListSource):
    """An EuRoC MAV folder (see the module docstring). Not rectified: the rig carries both
    cameras with radial-tangential distortion; rectify it with :mod:`stereoslam.camera.rectify`
    (a distortion-free, row-aligned recording, such as a simulator export, is marked rectified).

    Left and right frames are paired by timestamp (within 1 ms). ``pair.gt.T_world_cam`` is
    ``T_world_body @ T_BS(cam0)`` at the nearest ground-truth time within 10 ms (None for frames
    the ground truth does not cover); ``mav0/odometry0/data.csv``, where present, gives
    ``pair.gt.extra["odometry"] = (v, omega)`` (:func:`stereoslam.io.odometry.odometry_for_frames`).

    Parameters
    ----------
    folder : str or Path
        The folder holding ``mav0/`` (or ``mav0`` itself).
    """

    def __init__(self, folder):
        from stereoslam.io.odometry import odometry_for_frames, read_odometry

        folder = Path(folder)
        mav = folder / "mav0" if (folder / "mav0").is_dir() else folder
        t0, n0 = _read_euroc_csv(mav / "cam0" / "data.csv")
        t1, n1 = _read_euroc_csv(mav / "cam1" / "data.csv")
        # Pair by timestamp: EuRoC cameras are hardware-synchronised; tolerate 1 ms.
        idx = np.searchsorted(t1, t0).clip(0, max(len(t1) - 1, 0))
        left, right, stamps = [], [], []
        for i, t in enumerate(t0):
            j = idx[i]
            cands = [c for c in (j - 1, j) if 0 <= c < len(t1)]
            best = min(cands, key=lambda c: abs(t1[c] - t)) if cands else None
            if best is not None and abs(int(t1[best]) - int(t)) <= 1_000_000:
                left.append(mav / "cam0" / "data" / n0[i])
                right.append(mav / "cam1" / "data" / n1[best])
                stamps.append(t)
        if not left:
            raise DatasetError(f"{mav}: no cam0/cam1 frames with matching timestamps (within 1 ms)")
        sensors = mav / "cam0" / "sensor.yaml", mav / "cam1" / "sensor.yaml"
        (cam0, T_B_c0), (cam1, T_B_c1) = (_euroc_camera(p) for p in sensors)
        stamps = np.asarray(stamps, dtype=np.int64)
        times = stamps * 1e-9
        extra = None
        odo_file = mav / "odometry0" / "data.csv"
        if odo_file.is_file():
            v, w = odometry_for_frames(read_odometry(odo_file), times)
            extra = {"odometry": list(zip(v.tolist(), w.tolist(), strict=True))}
        super().__init__(left, right, times, None, _ground_truth(mav, stamps, T_B_c0), name=str(mav),
                         extra=extra)
        self.timestamps_ns = stamps
        T_c1_c0 = np.linalg.inv(T_B_c1) @ T_B_c0
        # Already-rectified recordings (e.g. simulator exports) are marked so, so that they can go
        # straight to disparity; real EuRoC cameras have distortion and are not.
        t = T_c1_c0[:3, 3]
        rectified = (np.array_equal(cam0.K, cam1.K) and not cam0.has_distortion and not cam1.has_distortion
                     and np.allclose(T_c1_c0[:3, :3], np.eye(3), atol=1e-12) and t[0] < 0
                     and abs(t[1]) <= 1e-9 * abs(t[0]) and abs(t[2]) <= 1e-9 * abs(t[0]))
        try:
            self.rig = StereoRig(cam0, cam1, T_c1_c0, rectified=bool(rectified))
        except InputError as exc:
            raise DatasetError(f"{sensors[0]}, {sensors[1]}: not a stereo pair: {exc}") from None

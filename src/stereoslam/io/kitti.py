"""KITTI: odometry sequences and the stereo 2012/2015 benchmark folders.

Odometry sequence (:class:`KittiSource`)::

    sequences/NN/image_0/000000.png   left, grey    (or image_2/ + image_3/: colour, P2/P3)
    sequences/NN/image_1/000000.png   right, grey
    sequences/NN/calib.txt            P0..P3 (3x4 row-major), Tr
    sequences/NN/times.txt            seconds; absent: KITTI's 10 Hz, with a DatasetWarning
    poses/NN.txt                      T_world_cam0, 12 numbers a line (optional)
    odometry/NN.txt                   wheel odometry t v omega (optional; ``stereoslam sim room``)

Stereo benchmark (:class:`KittiStereoSource`), a ``training/`` or ``testing/`` folder::

    image_2/000046_10.png             left, colour  (2012: colored_0/, or grey image_0/)
    image_3/000046_10.png             right         (2012: colored_1/, or image_1/)
    disp_occ_0/000046_10.png          uint16, d = value / 256, 0 = no ground truth (2012: disp_occ/)
    disp_noc_0/000046_10.png          the same, non-occluded pixels only (2012: disp_noc/)
    calib_cam_to_cam/000046.txt       P_rect_02, P_rect_03 (2012: calib/000046.txt with P0..P3;
                                      or one calib_cam_to_cam.txt beside the images or above)

The pairs are the ``*_10.png`` frames (the ones with ground truth).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import DatasetError, DatasetWarning, InputError
from stereoslam.io._text import number, read_text
from stereoslam.io.images import read_image
from stereoslam.io.sources import _IMAGE_SUFFIXES, ListSource

#: KITTI's camera rate: frame times when a sequence has no times.txt.
KITTI_RATE_HZ = 10.0

# (left dir, right dir, left camera, right camera); the first present wins
_SEQUENCE_CAMERAS = (("image_0", "image_1", "0", "1"), ("image_2", "image_3", "2", "3"))
_STEREO_CAMERAS = (("image_2", "image_3", "2", "3"), ("colored_0", "colored_1", "2", "3"),
                   ("image_0", "image_1", "0", "1"))
# ground-truth folders (all pixels, non-occluded) of the 2015 and 2012 benchmarks
#: Ground-truth folders of a stereo benchmark folder, (all pixels, non-occluded): 2015, then 2012 names.
STEREO_GT_FOLDERS = (("disp_occ_0", "disp_noc_0"), ("disp_occ", "disp_noc"))


def _read_calib(path: Path) -> dict[str, tuple[int, np.ndarray]]:
    """``NAME: numbers`` lines of a KITTI calibration file, name -> (line number, numbers)."""
    out = {}
    for k, line in enumerate(read_text(path, "KITTI calibration").splitlines(), 1):
        if not line.strip():
            continue
        if ":" not in line:
            raise DatasetError(f"{path}:{k}: expected 'NAME: numbers'; got {line[:40]!r}")
        key, val = (s.strip() for s in line.split(":", 1))
        if key == "calib_time":  # calib_cam_to_cam.txt's date
            continue
        out[key] = (k, np.array([number(x, f"{path}:{k}", f"each value of {key[:20]!r}") for x in val.split()]))
    return out


def _projection(calib: dict, cam: str, path: Path) -> np.ndarray:
    """Camera ``cam``'s rectified 3x4 projection: ``P<cam>`` (calib.txt) or ``P_rect_0<cam>``
    (calib_cam_to_cam.txt)."""
    for key in (f"P{cam}", f"P_rect_0{cam}"):
        if key in calib:
            k, nums = calib[key]
            if nums.size != 12:
                raise DatasetError(f"{path}:{k}: {key} must have 12 numbers (3x4, row-major); got {nums.size}")
            P = nums.reshape(3, 4)
            # a rectified projection K [I | t]: K upper triangular, positive focal lengths, last row 0 0 1
            if P[0, 0] < 1 or P[1, 1] < 1 or P[1, 0] != 0 or P[2, :3].tolist() != [0, 0, 1]:
                raise DatasetError(f"{path}:{k}: {key} must be a rectified projection K [I | t] (fx, fy >= 1, "
                                   f"third row 0 0 1 t); got {P.tolist()}")
            return P
    raise DatasetError(f"{path}: missing line 'P{cam}:' (or 'P_rect_0{cam}:')")


def _rig(P_left: np.ndarray, P_right: np.ndarray, size, where: Path) -> StereoRig:
    """The rectified rig of two KITTI projections sharing one rectified frame."""
    f, cx, cy = P_left[0, 0], P_left[0, 2], P_left[1, 2]
    baseline = (P_left[0, 3] - P_right[0, 3]) / f
    if baseline <= 0:
        raise DatasetError(f"{where}: the baseline (P_left[0,3] - P_right[0,3]) / f is {baseline:g} m; it must be "
                           "> 0 (the right camera's P[0,3] is -f B): are the cameras swapped?")
    same = np.allclose([P_right[0, 0], P_right[1, 1], P_right[1, 2]], [f, P_left[1, 1], cy], rtol=1e-9, atol=0)
    if not same or not np.isclose(P_left[1, 1], f, rtol=1e-9, atol=0):
        raise DatasetError(f"{where}: the two projections are not of one rectified pair (f and cy must agree, "
                           f"fx = fy); got {P_left[:2, :3].tolist()} and {P_right[:2, :3].tolist()}")
    try:
        return StereoRig.from_rectified(f, cx, cy, baseline, size, doffs=float(P_right[0, 2] - cx))
    except InputError as exc:
        raise DatasetError(f"{where}: {exc}") from exc


def _T_ref_cam(P: np.ndarray) -> np.ndarray:
    """The camera of projection ``P = K [I | t]`` in the rectified reference camera (cam0)."""
    T = np.eye(4)
    T[:3, 3] = -np.linalg.solve(P[:, :3], P[:, 3])
    return T


def _read_times(path: Path, n: int | None) -> np.ndarray:
    """``times.txt``: one time in seconds a line, increasing, one per frame (``n`` of them; None: any)."""
    times: list[float] = []
    for k, line in enumerate(read_text(path, "KITTI times.txt").splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != 1:
            raise DatasetError(f"{path}:{k}: expected one time (seconds) a line; got {len(parts)} columns: "
                               f"{line[:40]!r}")
        t = number(parts[0], f"{path}:{k}", "the time (s)")
        if times and t <= times[-1]:
            raise DatasetError(f"{path}:{k}: times must increase; {parts[0]!r} follows {times[-1]!r}")
        times.append(t)
    if n is not None and len(times) != n:
        raise DatasetError(f"{path}: {len(times)} timestamps for {n} images")
    return np.asarray(times, dtype=np.float64)


def _read_kitti_poses(path: Path, n: int | None) -> np.ndarray:
    """``T_world_cam (N, 4, 4)`` of a poses file, 12 numbers (3x4 row-major) a line; ``n`` poses (None: any)."""
    rows = []
    for k, line in enumerate(read_text(path, "KITTI poses").splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):  # evo's reader skips "#" lines too
            continue
        nums = [number(x, f"{path}:{k}", "each pose value") for x in line.split()]
        if len(nums) != 12:
            raise DatasetError(f"{path}:{k}: a pose has 12 numbers; got {len(nums)}")
        rows.append(nums)
    if n is not None and len(rows) != n:
        raise DatasetError(f"{path}: {len(rows)} poses for {n} frames")
    T = np.tile(np.eye(4), (len(rows), 1, 1))
    T[:, :3, :] = np.asarray(rows, dtype=np.float64).reshape(len(rows), 3, 4)
    return T


def read_kitti_poses(path) -> np.ndarray:
    """Read a KITTI odometry poses file (``poses/NN.txt``, or an estimate in that format).

    Parameters
    ----------
    path : str or Path
        12 numbers a line: the 3x4 row-major ``[R | t]`` of ``T_world_cam`` (metres); blank
        lines and ``#`` comments are skipped.

    Returns
    -------
    (N, 4, 4) float64
        ``T_world_cam`` per line, as written (the rotation is not checked or re-orthonormalised).

    Raises
    ------
    DatasetError
        Missing or unreadable file, a line without 12 numbers (the message names the file, the
        line and the count), or a value that is not a finite number.
    """
    return _read_kitti_poses(Path(path), None)


def read_kitti_times(path) -> np.ndarray:
    """Read a KITTI ``times.txt``.

    Parameters
    ----------
    path : str or Path
        One time in seconds a line, increasing.

    Returns
    -------
    (N,) float64
        The times, seconds.

    Raises
    ------
    DatasetError
        Missing file, a line with more than one column, a value that is not a number, or times
        that do not increase.
    """
    return _read_times(Path(path), None)


def _first_file(*candidates: Path) -> Path | None:
    return next((c for c in candidates if c.is_file()), None)


class KittiSource(ListSource):
    """A KITTI odometry sequence folder (see the module docstring).

    Grey ``image_0/``/``image_1/`` (``P0``/``P1``) are used where present, else colour
    ``image_2/``/``image_3/`` (``P2``/``P3``). Baseline ``(P_l[0,3] - P_r[0,3]) / f``. Ground
    truth: ``poses/NN.txt`` (``T_world_cam0``; for colour images ``T_world_cam2``, the left colour
    camera, computed from ``P2``) beside the images or in the dataset root; wheel odometry
    ``odometry/NN.txt`` there too, as ``pair.gt.extra["odometry"] = (v, omega)`` per frame
    (:func:`stereoslam.io.odometry.odometry_for_frames`). Without ``times.txt`` the frames are
    0.1 s apart (KITTI's 10 Hz), with a :class:`~stereoslam.errors.DatasetWarning`.

    Parameters
    ----------
    folder : str or Path
        The sequence folder (``.../sequences/NN``).
    """

    def __init__(self, folder):
        from stereoslam.io.odometry import odometry_for_frames, read_odometry

        folder = Path(folder)
        cams = next((c for c in _SEQUENCE_CAMERAS if (folder / c[0]).is_dir()), None)
        if cams is None:
            raise DatasetError(f"{folder}: a KITTI sequence has image_0/ + image_1/ (grey) or image_2/ + image_3/ "
                               "(colour); found neither")
        left_dir, right_dir, cam_l, cam_r = folder / cams[0], folder / cams[1], cams[2], cams[3]
        left = sorted(p for p in left_dir.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES)
        if not right_dir.is_dir():
            raise DatasetError(f"{folder}: KITTI sequence has {cams[0]}/ but no {cams[1]}/ folder")
        right = [right_dir / p.name for p in left]
        missing = [str(p) for p in right if not p.is_file()]
        if missing:
            raise DatasetError(f"{folder}: right images missing for {len(missing)} frames, e.g. {missing[0]}")
        calib_path = folder / "calib.txt"
        calib = _read_calib(calib_path)
        P_l, P_r = _projection(calib, cam_l, calib_path), _projection(calib, cam_r, calib_path)
        tpath = folder / "times.txt"
        if tpath.exists():
            times = _read_times(tpath, len(left))
        else:
            warnings.warn(f"{folder} has no times.txt: frames taken {1 / KITTI_RATE_HZ:g} s apart "
                          f"(KITTI's {KITTI_RATE_HZ:g} Hz)", DatasetWarning, stacklevel=2)
            times = np.arange(len(left)) / KITTI_RATE_HZ
        seq, root = folder.name, folder.parent.parent
        poses = None
        pose_file = _first_file(folder / "poses" / f"{seq}.txt", folder / "poses.txt", root / "poses" / f"{seq}.txt")
        if pose_file is not None:
            poses = _read_kitti_poses(pose_file, len(left)) @ _T_ref_cam(P_l)
        extra = None
        odo_file = _first_file(folder / "odometry" / f"{seq}.txt", root / "odometry" / f"{seq}.txt")
        if odo_file is not None:
            v, w = odometry_for_frames(read_odometry(odo_file), times)
            extra = {"odometry": list(zip(v.tolist(), w.tolist(), strict=True))}
        super().__init__(left, right, times, None, poses, name=str(folder), extra=extra)
        h, w_px = read_image(left[0], mode="gray").shape
        self.rig = _rig(P_l, P_r, (w_px, h), calib_path)


def stereo_benchmark_folder(folder: Path) -> Path | None:
    """The KITTI stereo ``training/``-style folder at or under ``folder`` (itself, then its
    ``training/``, then ``testing/``), or None."""
    for cand in (folder, folder / "training", folder / "testing"):
        for cams in _STEREO_CAMERAS:
            if (cand / cams[0]).is_dir() and (cand / cams[1]).is_dir() and any((cand / cams[0]).glob("*_10.png")):
                return cand
    return None


class KittiStereoSource(ListSource):
    """A KITTI stereo 2012/2015 ``training/`` or ``testing/`` folder (see the module docstring).

    One pair per ``*_10.png`` frame. ``pair.gt.disparity`` is ``disp_occ`` (all pixels with
    ground truth; NaN where none) or, without it, ``disp_noc``; with both,
    ``pair.gt.extra["mask_nonocc"]`` is the MiddEval3-style ``(H, W)`` uint8 mask (255
    non-occluded, 128 occluded with ground truth, 0 none). Each pair has the rig of its own
    calibration file; :attr:`rig` is the first pair's, or None (with :attr:`rig_note`) when
    the folder has no calibration.

    Parameters
    ----------
    folder : str or Path
        The ``training/`` or ``testing/`` folder, or the dataset root holding one.
    """

    def __init__(self, folder):
        given = Path(folder)
        folder = stereo_benchmark_folder(given)
        if folder is None:
            raise DatasetError(f"{given}: not a KITTI stereo folder (expected image_2/ + image_3/, colored_0/ + "
                               "colored_1/ or image_0/ + image_1/ holding *_10.png, here or in training/)")
        cams = next(c for c in _STEREO_CAMERAS if (folder / c[0]).is_dir() and (folder / c[1]).is_dir())
        left = sorted((folder / cams[0]).glob("*_10.png"))
        right = [folder / cams[1] / p.name for p in left]
        frames = [p.name[: -len("_10.png")] for p in left]
        occ_dir, noc_dir = next(((folder / o, folder / n) for o, n in STEREO_GT_FOLDERS
                                 if (folder / o).is_dir() or (folder / n).is_dir()), (None, None))
        gt_dir = occ_dir if occ_dir is not None and occ_dir.is_dir() else noc_dir
        gt_files = None
        if gt_dir is not None:
            gt_files = [gt_dir / p.name for p in left]
            missing = [str(p) for p in gt_files if not p.is_file()]
            if missing:
                raise DatasetError(f"{gt_dir}: ground truth missing for {len(missing)} frames, e.g. {missing[0]}")
        self.noc_files = None
        if gt_dir is occ_dir and noc_dir is not None and noc_dir.is_dir():
            self.noc_files = [noc_dir / p.name for p in left]
        super().__init__(left, right, name=str(folder), gt_disparity_files=gt_files)
        self._projections = self._calibrations(folder, frames, cams[2], cams[3])
        if self._projections is None:
            self.rig_note = (f"{folder} has no KITTI calibration (calib_cam_to_cam/, calib/ or "
                             "calib_cam_to_cam.txt): disparity only, no depth or 3-D")
        else:
            h, w = read_image(left[0], mode="gray").shape
            self.rig = self._frame_rig(0, (w, h))

    @staticmethod
    def _calibrations(folder: Path, frames, cam_l: str, cam_r: str):
        """Per frame ``(P_left, P_right, file)``, or None without calibration files."""
        single = _first_file(folder / "calib_cam_to_cam.txt", folder.parent / "calib_cam_to_cam.txt")
        files = None
        for sub in ("calib_cam_to_cam", "calib"):
            if (folder / sub).is_dir():
                files = [folder / sub / f"{fr}.txt" for fr in frames]
                break
        if files is None and single is None:
            return None
        files = files or [single] * len(frames)
        parsed = {}
        for f in dict.fromkeys(files):
            calib = _read_calib(f)
            parsed[f] = (_projection(calib, cam_l, f), _projection(calib, cam_r, f), f)
        return [parsed[f] for f in files]

    def _frame_rig(self, i: int, size) -> StereoRig:
        P_l, P_r, path = self._projections[i]
        return _rig(P_l, P_r, size, path)

    def __getitem__(self, i):
        pair = super().__getitem__(i)
        i %= len(self)
        if self._projections is not None:
            h, w = pair.shape
            pair.rig = self._frame_rig(i, (w, h))
        if self.noc_files is not None:
            from stereoslam.io.disparity_file import read_disparity_file

            noc = np.isfinite(read_disparity_file(self.noc_files[i]))
            occ = np.isfinite(pair.gt.disparity)
            pair.gt.extra["mask_nonocc"] = np.where(noc, 255, np.where(occ, 128, 0)).astype(np.uint8)
        return pair

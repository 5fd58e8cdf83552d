"""Frame sources: everything that yields :class:`stereoslam.types.StereoPair`.

:func:`open_source` takes one spec string (or path) and returns a :class:`FrameSource`:

=====================================  ==================================================
spec                                   source
=====================================  ==================================================
``middlebury:motorcycle``              the Middlebury 2014 pair shipped in scikit-image
``DIR`` with ``im0.png``/``im1.png``   a Middlebury 2014 scene folder (``calib.txt``, ``disp0GT.pfm``)
``DIR`` with ``image_0/``/``image_1/`` a KITTI odometry sequence (``calib.txt``, ``times.txt``, poses)
``DIR`` with ``sequences/NN``          a KITTI odometry root holding one sequence (or ``DIR#NN``)
``DIR`` with ``mav0/``                 an EuRoC MAV folder (``sensor.yaml``, ground truth)
``DIR`` with ``left/``/``right/``      two image folders (also ``cam0/``/``cam1/``)
``LEFT_GLOB,RIGHT_GLOB``               a glob pair, e.g. ``"L/*.png,R/*.png"``
``video:FILE`` / ``FILE.mp4``          a side-by-side video; ``video:LEFT,RIGHT`` two videos
``sim:...``                            the simulator (:mod:`stereoslam.sim.source`)
``camera:0,1`` / ``camera:0?sbs``      live cameras through OpenCV VideoCapture
``rosbag:PATH?left=T&right=T``         ROS 1/2 bag with two image topics (extra ``ros``)
=====================================  ==================================================
"""

from __future__ import annotations

import glob
import importlib
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import DatasetError, InputError
from stereoslam.io.images import read_image
from stereoslam.types import GroundTruth, StereoPair

_IMAGE_SUFFIXES = {".png", ".pgm", ".ppm", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp"}
_VIDEO_SUFFIXES = {".mp4", ".avi", ".mkv", ".mov", ".webm", ".mpg"}


class FrameSource:
    """An iterable of :class:`StereoPair`. ``len()`` works where the length is known.

    Attributes
    ----------
    name : str
        What the source reads, for messages and reports.
    rig : StereoRig or None
        The calibration, where the source knows it.
    """

    name = "source"
    rig: StereoRig | None = None

    def __iter__(self) -> Iterator[StereoPair]:  # pragma: no cover - abstract
        raise NotImplementedError

    def close(self) -> None:
        """Release devices or files (no-op for most sources)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _check_pair(left: np.ndarray, right: np.ndarray, where: str) -> None:
    if left.shape != right.shape:
        raise DatasetError(
            f"{where}: left and right images must have the same shape; got {left.shape} and {right.shape}"
        )


class ListSource(FrameSource):
    """Pairs of image files read lazily, with optional timestamps, rig and ground-truth poses."""

    def __init__(self, left_files, right_files, timestamps=None, rig=None, poses=None, name="images",
                 gt_disparity_files=None):
        left_files, right_files = [Path(f) for f in left_files], [Path(f) for f in right_files]
        if not left_files:
            raise DatasetError(f"{name}: no images found")
        if len(left_files) != len(right_files):
            raise DatasetError(
                f"{name}: {len(left_files)} left images but {len(right_files)} right images"
            )
        for f in left_files + right_files:
            if not f.is_file():
                raise DatasetError(f"{name}: image file missing: {f}")
        self.left_files, self.right_files = left_files, right_files
        n = len(left_files)
        self.timestamps = np.arange(n, dtype=np.float64) if timestamps is None else np.asarray(timestamps, float)
        if len(self.timestamps) != n:
            raise DatasetError(f"{name}: {len(self.timestamps)} timestamps for {n} frames")
        if poses is not None and len(poses) != n:
            raise DatasetError(f"{name}: {len(poses)} ground-truth poses for {n} frames")
        self.poses = poses
        self.rig = rig
        self.name = name
        self.gt_disparity_files = gt_disparity_files

    def __len__(self) -> int:
        return len(self.left_files)

    def __getitem__(self, i: int) -> StereoPair:
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        i %= len(self)
        left = read_image(self.left_files[i])
        right = read_image(self.right_files[i])
        _check_pair(left, right, f"{self.left_files[i]} / {self.right_files[i]}")
        gt = None
        if self.poses is not None or self.gt_disparity_files is not None:
            from stereoslam.io.pfm import read_disparity

            gt = GroundTruth(
                T_world_cam=None if self.poses is None else self.poses[i],
                disparity=None if self.gt_disparity_files is None else read_disparity(self.gt_disparity_files[i]),
            )
        return StereoPair(left, right, float(self.timestamps[i]), self.rig, gt, i, self.left_files[i].name)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]


# ----------------------------------------------------------------------------------------------
# Middlebury

# Middlebury 2014 Motorcycle calibration (full size 2964x2000); scikit-image ships it at 1/4 size.
_MOTORCYCLE_CALIB = {"f": 3979.911, "cx": 1244.772, "cy": 1019.507, "doffs": 124.343, "baseline_mm": 193.001}


def _parse_middlebury_calib(path: Path) -> dict:
    if not path.is_file():
        raise DatasetError(f"Middlebury calib.txt not found: {path}")
    out = {}
    for k, line in enumerate(path.read_text().splitlines(), 1):
        if "=" not in line:
            continue
        key, val = (s.strip() for s in line.split("=", 1))
        if key in ("cam0", "cam1"):
            nums = re.findall(r"[-+0-9.eE]+", val)
            if len(nums) != 9:
                raise DatasetError(f"{path}:{k}: {key} must hold a 3x3 matrix; got {val!r}")
            out[key] = np.array([float(x) for x in nums]).reshape(3, 3)
        else:
            try:
                out[key] = float(val)
            except ValueError as exc:
                raise DatasetError(f"{path}:{k}: {key} is not a number: {val!r}") from exc
    for need in ("cam0", "baseline"):
        if need not in out:
            raise DatasetError(f"{path}: missing '{need}='")
    return out


def _middlebury_rig(f, cx, cy, baseline_m, size):
    return StereoRig.from_rectified(f, cx, cy, baseline_m, size)


class MiddleburySource(ListSource):
    """A Middlebury 2014 scene folder: ``im0.png``, ``im1.png``, ``calib.txt``, ``disp0GT.pfm``.

    The rig uses cam0's intrinsics; ``doffs`` (cx1 - cx0) is kept in ``pair.gt.extra['doffs']``
    because Middlebury depth is ``Z = f B / (d + doffs)``.
    """

    def __init__(self, folder):
        folder = Path(folder)
        calib = _parse_middlebury_calib(folder / "calib.txt")
        left, right = folder / "im0.png", folder / "im1.png"
        gt = folder / "disp0GT.pfm"
        if not gt.is_file():
            gt = folder / "disp0.pfm"
        super().__init__([left], [right], name=str(folder),
                         gt_disparity_files=[gt] if gt.is_file() else None)
        K = calib["cam0"]
        img = read_image(left, mode="gray")
        self.rig = _middlebury_rig(K[0, 0], K[0, 2], K[1, 2], calib["baseline"] / 1000.0,
                                   (img.shape[1], img.shape[0]))
        self.doffs = calib.get("doffs", 0.0)
        self.ndisp = int(calib.get("ndisp", 0)) or None

    def __getitem__(self, i):
        pair = super().__getitem__(i)
        if pair.gt is None:
            pair.gt = GroundTruth()
        pair.gt.extra["doffs"] = self.doffs
        return pair


class MotorcycleSource(FrameSource):
    """``middlebury:motorcycle``: the quarter-size (741x500) Motorcycle pair from scikit-image,
    with its ground-truth disparity (NaN where unknown)."""

    name = "middlebury:motorcycle"

    def __init__(self):
        c, s = _MOTORCYCLE_CALIB, 0.25
        self.rig = _middlebury_rig(c["f"] * s, c["cx"] * s, c["cy"] * s, c["baseline_mm"] / 1000.0, (741, 500))
        self.doffs = c["doffs"] * s

    def __len__(self):
        return 1

    def __iter__(self):
        from skimage import data

        left, right, disp = data.stereo_motorcycle()
        gt = GroundTruth(disparity=np.where(np.isfinite(disp), disp, np.nan).astype(np.float32),
                         extra={"doffs": self.doffs})
        yield StereoPair(np.ascontiguousarray(left), np.ascontiguousarray(right), 0.0, self.rig, gt, 0,
                         "motorcycle")


# ----------------------------------------------------------------------------------------------
# KITTI odometry

def _parse_kitti_calib(path: Path) -> dict:
    if not path.is_file():
        raise DatasetError(f"KITTI calib.txt not found: {path}")
    out = {}
    for k, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        if ":" not in line:
            raise DatasetError(f"{path}:{k}: expected 'NAME: 12 numbers'; got {line[:40]!r}")
        key, val = line.split(":", 1)
        try:
            nums = [float(x) for x in val.split()]
        except ValueError as exc:
            raise DatasetError(f"{path}:{k}: {key.strip()} holds a non-number ({exc})") from exc
        if len(nums) != 12:
            raise DatasetError(f"{path}:{k}: {key.strip()} must have 12 numbers (3x4, row-major); got {len(nums)}")
        out[key.strip()] = np.array(nums).reshape(3, 4)
    for need in ("P0", "P1"):
        if need not in out:
            raise DatasetError(f"{path}: missing line '{need}:'")
    return out


def _read_kitti_poses(path: Path, n: int) -> np.ndarray:
    rows = []
    for k, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            nums = [float(x) for x in line.split()]
        except ValueError as exc:
            raise DatasetError(f"{path}:{k}: non-number in pose ({exc})") from exc
        if len(nums) != 12:
            raise DatasetError(f"{path}:{k}: a pose has 12 numbers; got {len(nums)}")
        rows.append(nums)
    if len(rows) != n:
        raise DatasetError(f"{path}: {len(rows)} poses for {n} frames")
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :] = np.asarray(rows).reshape(n, 3, 4)
    return T


class KittiSource(ListSource):
    """A KITTI odometry sequence folder: ``image_0/`` (left), ``image_1/`` (right), ``calib.txt``,
    ``times.txt``, and poses (``T_world_cam0``, 12 numbers a line) from ``poses/NN.txt`` beside
    the images or in the dataset root, where present. Baseline = ``-P1[0,3] / P1[0,0]``."""

    def __init__(self, folder):
        folder = Path(folder)
        left = sorted(p for p in (folder / "image_0").glob("*") if p.suffix.lower() in _IMAGE_SUFFIXES)
        right_dir = folder / "image_1"
        if not right_dir.is_dir():
            raise DatasetError(f"{folder}: KITTI sequence has no image_1/ folder")
        right = [right_dir / p.name for p in left]
        missing = [str(p) for p in right if not p.is_file()]
        if missing:
            raise DatasetError(f"{folder}: right images missing for {len(missing)} frames, e.g. {missing[0]}")
        calib = _parse_kitti_calib(folder / "calib.txt")
        P0, P1 = calib["P0"], calib["P1"]
        f, cx, cy = P0[0, 0], P0[0, 2], P0[1, 2]
        baseline = -P1[0, 3] / P1[0, 0]
        times = None
        tpath = folder / "times.txt"
        if tpath.is_file():
            try:
                times = np.loadtxt(tpath, ndmin=1)
            except ValueError as exc:
                raise DatasetError(f"{tpath}: not a column of numbers ({exc})") from exc
            if len(times) != len(left):
                raise DatasetError(f"{tpath}: {len(times)} timestamps for {len(left)} images")
        seq = folder.name
        poses = None
        candidates = (folder / "poses" / f"{seq}.txt", folder / "poses.txt",
                      folder.parent.parent / "poses" / f"{seq}.txt")
        for cand in candidates:
            if cand.is_file():
                poses = _read_kitti_poses(cand, len(left))
                break
        super().__init__(left, right, times, None, poses, name=str(folder))
        img = read_image(left[0], mode="gray")
        try:
            self.rig = StereoRig.from_rectified(f, cx, cy, baseline, (img.shape[1], img.shape[0]))
        except InputError as exc:
            raise DatasetError(f"{folder / 'calib.txt'}: {exc}") from exc


# ----------------------------------------------------------------------------------------------
# EuRoC MAV

def _read_euroc_yaml(path: Path) -> dict:
    import yaml

    if not path.is_file():
        raise DatasetError(f"EuRoC sensor file not found: {path}")
    text = path.read_text()
    text = "\n".join(line for line in text.splitlines() if not line.startswith("%YAML"))
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise DatasetError(f"{path}: not valid YAML ({exc})") from exc
    missing = [k for k in ("T_BS", "intrinsics", "distortion_coefficients", "resolution") if k not in (doc or {})]
    if missing:
        raise DatasetError(f"{path}: missing fields {', '.join(missing)}")
    return doc


def _euroc_camera(doc: dict, path: Path):
    fu, fv, cu, cv = (float(x) for x in doc["intrinsics"])
    dist = [float(x) for x in doc["distortion_coefficients"]]
    w, h = (int(x) for x in doc["resolution"])
    T = np.asarray(doc["T_BS"]["data"] if isinstance(doc["T_BS"], dict) else doc["T_BS"], dtype=np.float64)
    if T.size != 16:
        raise DatasetError(f"{path}: T_BS must have 16 numbers; got {T.size}")
    return Camera.from_intrinsics(fu, fv, cu, cv, (w, h), dist), T.reshape(4, 4)


def _read_euroc_csv(path: Path):
    if not path.is_file():
        raise DatasetError(f"EuRoC list not found: {path}")
    stamps, names = [], []
    for k, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        parts = [s.strip() for s in line.split(",")]
        if len(parts) < 2:
            raise DatasetError(f"{path}:{k}: expected 'timestamp,filename'")
        stamps.append(int(parts[0]))
        names.append(parts[1])
    return np.asarray(stamps, dtype=np.int64), names


class EurocSource(ListSource):
    """An EuRoC MAV folder (``mav0/cam0``, ``mav0/cam1``). Not rectified: the rig carries both
    cameras with radial-tangential distortion; rectify it with :mod:`stereoslam.camera.rectify`.
    Ground truth is the body pose from ``state_groundtruth_estimate0``, turned into
    ``T_world_cam0 = T_world_body @ T_BS(cam0)`` at the nearest ground-truth time (within 10 ms)."""

    def __init__(self, folder):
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
        cam0, T_B_c0 = _euroc_camera(_read_euroc_yaml(mav / "cam0" / "sensor.yaml"), mav / "cam0" / "sensor.yaml")
        cam1, T_B_c1 = _euroc_camera(_read_euroc_yaml(mav / "cam1" / "sensor.yaml"), mav / "cam1" / "sensor.yaml")
        stamps = np.asarray(stamps, dtype=np.int64)
        poses = self._ground_truth(mav, stamps, T_B_c0)
        super().__init__(left, right, stamps * 1e-9, None, poses, name=str(mav))
        self.timestamps_ns = stamps
        T_c1_c0 = np.linalg.inv(T_B_c1) @ T_B_c0
        # Already-rectified recordings (e.g. simulator exports) are marked so, so that they can go
        # straight to disparity; real EuRoC cameras have distortion and are not.
        t = T_c1_c0[:3, 3]
        rectified = (np.array_equal(cam0.K, cam1.K) and not cam0.has_distortion and not cam1.has_distortion
                     and np.allclose(T_c1_c0[:3, :3], np.eye(3), atol=1e-12) and t[0] < 0
                     and abs(t[1]) <= 1e-9 * abs(t[0]) and abs(t[2]) <= 1e-9 * abs(t[0]))
        self.rig = StereoRig(cam0, cam1, T_c1_c0, rectified=bool(rectified))

    @staticmethod
    def _ground_truth(mav: Path, stamps: np.ndarray, T_B_c0: np.ndarray):
        from scipy.spatial.transform import Rotation

        path = mav / "state_groundtruth_estimate0" / "data.csv"
        if not path.is_file():
            return None
        try:
            a = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
        except ValueError as exc:
            raise DatasetError(f"{path}: malformed ground truth ({exc})") from exc
        if a.shape[1] < 8:
            raise DatasetError(f"{path}: expected timestamp, p xyz, q wxyz columns; got {a.shape[1]} columns")
        tg = a[:, 0].astype(np.int64)
        j = np.searchsorted(tg, stamps).clip(1, len(tg) - 1) if len(tg) > 1 else np.zeros(len(stamps), int)
        j = np.where(np.abs(tg[j - 1] - stamps) < np.abs(tg[j] - stamps), j - 1, j) if len(tg) > 1 else j
        if np.any(np.abs(tg[j] - stamps) > 10_000_000):
            return None  # ground truth does not cover the images
        T = np.tile(np.eye(4), (len(stamps), 1, 1))
        q_wxyz = a[j, 4:8]
        T[:, :3, :3] = Rotation.from_quat(q_wxyz[:, [1, 2, 3, 0]]).as_matrix()
        T[:, :3, 3] = a[j, 1:4]
        return T @ T_B_c0


# ----------------------------------------------------------------------------------------------
# Folders, globs, video

def _images_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES)


def _glob_sorted(pattern: str) -> list[Path]:
    return sorted(Path(p) for p in glob.glob(pattern))


class VideoSource(FrameSource):
    """A side-by-side stereo video (left half, right half) or two synchronised videos."""

    def __init__(self, left: str, right: str | None = None):
        import cv2

        self.name = left if right is None else f"{left},{right}"
        for f in (left, right):
            if f is not None and not Path(f).is_file():
                raise DatasetError(f"video file not found: {f}")
        self._caps = [cv2.VideoCapture(left)] + ([cv2.VideoCapture(right)] if right else [])
        for cap, f in zip(self._caps, [left, right], strict=False):
            if not cap.isOpened():
                raise DatasetError(f"cannot open video {f}")
        self.fps = self._caps[0].get(cv2.CAP_PROP_FPS) or 30.0
        n = int(self._caps[0].get(cv2.CAP_PROP_FRAME_COUNT))
        self._len = n if n > 0 else None

    def __len__(self):
        if self._len is None:
            raise TypeError("this video's length is unknown")
        return self._len

    def __iter__(self):
        import cv2

        i = 0
        while True:
            frames = []
            for cap in self._caps:
                ok, fr = cap.read()
                if not ok:
                    return
                frames.append(cv2.cvtColor(fr, cv2.COLOR_BGR2RGB))
            if len(frames) == 1:
                w = frames[0].shape[1]
                if w % 2:
                    raise DatasetError(f"{self.name}: side-by-side frame width {w} is odd")
                left, right = frames[0][:, : w // 2], frames[0][:, w // 2:]
            else:
                left, right = frames
            _check_pair(left, right, f"{self.name} frame {i}")
            yield StereoPair(np.ascontiguousarray(left), np.ascontiguousarray(right), i / self.fps, None, None, i)
            i += 1

    def close(self):
        for cap in self._caps:
            cap.release()


# ----------------------------------------------------------------------------------------------
# Dispatch

_SCHEMES = {
    # scheme -> "module:function" taking the full spec; resolved lazily so heavy/optional
    # dependencies (simulator, rosbags, cameras) load only when asked for.
    "sim": "stereoslam.sim.source:open_sim",
    "camera": "stereoslam.io.live:open_camera",
    "rosbag": "stereoslam.io.rosbag:open_rosbag",
}


def _open_scheme(scheme: str, spec: str) -> FrameSource:
    mod_name, fn_name = _SCHEMES[scheme].split(":")
    try:
        module = importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        if exc.name == mod_name:
            raise InputError(f"source scheme '{scheme}:' is not available in this build") from exc
        raise
    return getattr(module, fn_name)(spec)


def _open_folder(folder: Path) -> FrameSource:
    if (folder / "im0.png").is_file() and (folder / "im1.png").is_file():
        return MiddleburySource(folder)
    if (folder / "image_0").is_dir():
        return KittiSource(folder)
    if (folder / "sequences").is_dir():
        seqs = sorted(p for p in (folder / "sequences").iterdir() if p.is_dir())
        if len(seqs) != 1:
            raise InputError(
                f"{folder} holds {len(seqs)} KITTI sequences; name one as '{folder}#NN' "
                f"(found: {', '.join(p.name for p in seqs[:10])})"
            )
        return KittiSource(seqs[0])
    if (folder / "mav0").is_dir() or (folder / "cam0" / "data.csv").is_file():
        return EurocSource(folder)
    for a, b in (("left", "right"), ("cam0", "cam1"), ("image_left", "image_right")):
        if (folder / a).is_dir() and (folder / b).is_dir():
            return ListSource(_images_in(folder / a), _images_in(folder / b), name=str(folder))
    raise DatasetError(
        f"{folder}: not a known dataset layout (expected im0.png/im1.png, image_0/ + image_1/, "
        "sequences/, mav0/, or left/ + right/)"
    )


def open_source(spec, right=None) -> FrameSource:
    """Open a stereo frame source from a spec (see the module docstring for the forms).

    Parameters
    ----------
    spec : str or Path
        The source. With ``right`` given, ``spec`` is the left folder or glob.
    right : str or Path, optional
        Right folder or glob.

    Returns
    -------
    FrameSource
        An iterable of :class:`~stereoslam.types.StereoPair` (left/right uint8 images, timestamp
        in seconds, optional rig and ground truth), of the class the spec names
        (:class:`ListSource`, :class:`KittiSource`, :class:`EurocSource`, :class:`VideoSource`,
        a ``sim:``, ``camera:`` or ``rosbag:`` source, ...).

    Raises
    ------
    InputError
        The spec matches no known form.
    DatasetError
        The files are missing or malformed (the message names the file).
    """
    if right is not None:
        lf = _images_in(Path(spec)) if Path(spec).is_dir() else _glob_sorted(str(spec))
        rf = _images_in(Path(right)) if Path(right).is_dir() else _glob_sorted(str(right))
        return ListSource(lf, rf, name=f"{spec},{right}")
    spec = str(spec)
    if spec.lower() in ("middlebury:motorcycle", "motorcycle"):
        return MotorcycleSource()
    m = re.match(r"^([a-z]+):(.*)$", spec)
    if m and m.group(1) in _SCHEMES:
        return _open_scheme(m.group(1), spec)
    if m and m.group(1) == "video":
        parts = m.group(2).split(",")
        return VideoSource(parts[0], parts[1] if len(parts) > 1 else None)
    if "#" in spec:
        root, seq = spec.rsplit("#", 1)
        folder = Path(root) / "sequences" / seq
        if not folder.is_dir():
            raise DatasetError(f"KITTI sequence folder not found: {folder}")
        return KittiSource(folder)
    p = Path(spec)
    if p.is_dir():
        return _open_folder(p)
    if p.is_file() and p.suffix.lower() in _VIDEO_SUFFIXES:
        return VideoSource(str(p))
    if "," in spec:
        lg, rg = spec.split(",", 1)
        return ListSource(_glob_sorted(lg), _glob_sorted(rg), name=spec)
    if p.exists():
        raise InputError(f"cannot open {spec!r} as a stereo source: not a folder or a video")
    known = ", ".join(["middlebury:motorcycle", "DIR", "L_GLOB,R_GLOB", "video:FILE"] + [f"{s}:..." for s in _SCHEMES])
    raise InputError(f"no such stereo source {spec!r}; expected one of: {known}")

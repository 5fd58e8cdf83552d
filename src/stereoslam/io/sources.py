"""Frame sources: everything that yields :class:`stereoslam.types.StereoPair`.

:func:`open_source` takes one spec string (or path) and returns a :class:`FrameSource`:

==========================================  ========================================================
spec                                        source
==========================================  ========================================================
``middlebury:motorcycle``                   the Middlebury 2014 pair shipped in scikit-image (rig
                                            with ``doffs``)
``DIR`` with ``im0.png``/``im1.png``        a Middlebury scene (:mod:`~stereoslam.io.middlebury`):
                                            2014 with ``calib.txt`` (rig, ``doffs``); 2001-2006
                                            without it: disparity only, ``rig`` None; ground truth
                                            ``disp0GT.pfm``, mask ``mask0nocc.png``
``DIR`` with ``image_2/``/``image_3/`` of   a KITTI stereo 2012/2015 ``training/`` or ``testing/``
``*_10.png`` (2012: ``colored_0/``,         folder (:mod:`~stereoslam.io.kitti`): ground truth
``image_0/``), or ``DIR/training/`` so      ``disp_occ_0``/``disp_noc_0`` (2012 ``disp_occ``/
                                            ``disp_noc``), rig from ``calib_cam_to_cam`` or None
``DIR`` with ``image_0/``/``image_1/``      a KITTI odometry sequence (``calib.txt``, ``times.txt``
(or colour ``image_2/``/``image_3/``)       or 10 Hz, ``poses/NN.txt``, ``odometry/NN.txt``)
``DIR`` with ``sequences/NN``               a KITTI odometry root holding one sequence (or ``DIR#NN``)
``DIR`` with ``mav0/``                      an EuRoC MAV folder (:mod:`~stereoslam.io.euroc`:
                                            ``sensor.yaml``, body ground truth, ``odometry0/``)
``DIR`` with ``left/``/``right/``           two image folders (also ``cam0/``/``cam1/``)
``LEFT_GLOB,RIGHT_GLOB``                    a glob pair, e.g. ``"L/*.png,R/*.png"``
``video:FILE`` / ``FILE.mp4``               a side-by-side video; ``video:LEFT,RIGHT`` two videos
``sim:...``                                 the simulator (:mod:`stereoslam.sim.source`)
``camera:0,1`` / ``camera:0?sbs``           live cameras through OpenCV VideoCapture
``rosbag:PATH?left=T&right=T``              ROS 1/2 bag with two image topics (extra ``ros``)
==========================================  ========================================================

Wheel odometry files (KITTI ``odometry/NN.txt``, EuRoC ``odometry0/data.csv``) become
``pair.gt.extra["odometry"] = (v, omega)`` per frame (:mod:`stereoslam.io.odometry`). The dataset
classes live in :mod:`~stereoslam.io.middlebury`, :mod:`~stereoslam.io.kitti` and
:mod:`~stereoslam.io.euroc` and stay importable from here.
"""

from __future__ import annotations

import glob
import importlib
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import DatasetError, InputError
from stereoslam.io._text import one_line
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
    rig_note : str
        Where ``rig`` is None although the source is a dataset: why (e.g. a Middlebury 2001
        folder has no ``calib.txt``), for messages; otherwise empty.
    """

    name = "source"
    rig: StereoRig | None = None
    rig_note = ""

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
    """Pairs of image files read lazily, with optional timestamps, rig and ground truth.

    Parameters
    ----------
    left_files, right_files : sequence of str or Path
        One image file per frame and side.
    timestamps : (N,) array_like, optional
        Seconds; default 0, 1, 2, ...
    rig : StereoRig, optional
    poses : sequence of (4, 4) array or None, optional
        ``T_world_cam`` per frame (None for a frame without one).
    name : str
    gt_disparity_files : sequence of Path, optional
        Ground-truth disparity per frame, any :func:`~stereoslam.io.disparity_file.read_disparity_file`
        format (PFM, KITTI 16-bit PNG, ``.npy``).
    extra : dict of str to sequence, optional
        Per-frame values for ``pair.gt.extra`` (e.g. ``{"odometry": [(v, omega), ...]}``).
    """

    def __init__(self, left_files, right_files, timestamps=None, rig=None, poses=None, name="images",
                 gt_disparity_files=None, extra=None):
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
        for key, values in (extra or {}).items():
            if len(values) != n:
                raise DatasetError(f"{name}: {len(values)} values of {key!r} for {n} frames")
        self.poses = poses
        self.rig = rig
        self.name = name
        self.gt_disparity_files = gt_disparity_files
        self.extra = extra or {}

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
        if self.poses is not None or self.gt_disparity_files is not None or self.extra:
            from stereoslam.io.disparity_file import read_disparity_file

            gt = GroundTruth(
                T_world_cam=None if self.poses is None else self.poses[i],
                disparity=None if self.gt_disparity_files is None else read_disparity_file(self.gt_disparity_files[i]),
                extra={key: values[i] for key, values in self.extra.items()},
            )
        return StereoPair(left, right, float(self.timestamps[i]), self.rig, gt, i, self.left_files[i].name)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]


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


#: The dataset readers, in modules of their own (they build on ListSource); reachable from here too.
_READERS = {"MiddleburySource": "middlebury", "MotorcycleSource": "middlebury", "KittiSource": "kitti",
            "KittiStereoSource": "kitti", "EurocSource": "euroc"}


def __getattr__(name: str):
    if name in _READERS:
        return getattr(importlib.import_module(f"stereoslam.io.{_READERS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _open_folder(folder: Path) -> FrameSource:
    from stereoslam.io.euroc import EurocSource
    from stereoslam.io.kitti import KittiSource, KittiStereoSource, stereo_benchmark_folder
    from stereoslam.io.middlebury import MiddleburySource

    if (folder / "im0.png").is_file() and (folder / "im1.png").is_file():
        return MiddleburySource(folder)
    stereo = stereo_benchmark_folder(folder)
    if stereo is not None:
        return KittiStereoSource(stereo)
    if (folder / "image_0").is_dir() or (folder / "image_2").is_dir():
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
        f"{folder}: not a known dataset layout (expected im0.png/im1.png, KITTI image_2/ + image_3/ "
        "(or training/), image_0/ + image_1/, sequences/, mav0/, or left/ + right/)"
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
        (:class:`ListSource`, :class:`~stereoslam.io.middlebury.MiddleburySource`,
        :class:`~stereoslam.io.kitti.KittiSource`, :class:`~stereoslam.io.kitti.KittiStereoSource`,
        :class:`~stereoslam.io.euroc.EurocSource`, :class:`VideoSource`, a ``sim:``, ``camera:``
        or ``rosbag:`` source, ...).

    Raises
    ------
    InputError
        The spec matches no known form.
    DatasetError
        The files are missing or malformed (the message names the file), or the operating
        system refuses the name (too long, ...) or the file.
    """
    try:
        return _open_source(spec, right)
    except OSError as exc:  # e.g. a name longer than the OS allows, tested by is_dir() on the way
        what = f"{spec},{right}" if right is not None else str(spec)
        raise DatasetError(f"cannot open the stereo source {one_line(repr(what), 100)}: "
                           f"{exc.strerror or exc}") from None


def _open_source(spec, right=None) -> FrameSource:
    if right is not None:
        lf = _images_in(Path(spec)) if Path(spec).is_dir() else _glob_sorted(str(spec))
        rf = _images_in(Path(right)) if Path(right).is_dir() else _glob_sorted(str(right))
        return ListSource(lf, rf, name=f"{spec},{right}")
    spec = str(spec)
    if spec.lower() in ("middlebury:motorcycle", "motorcycle"):
        from stereoslam.io.middlebury import MotorcycleSource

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
        from stereoslam.io.kitti import KittiSource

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

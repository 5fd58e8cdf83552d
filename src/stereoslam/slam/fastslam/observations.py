"""Inputs of FastSLAM: per-frame stereo landmark observations and the odometry log.

An observation is the stereo pixel triple ``z = (u, v, d)`` of a point feature: ``(u, v)`` its
left-image pixel (column, row, 0-based, centres at integers) and ``d = u_left - u_right`` its
left-referenced disparity in pixels, as streamed by Kalomiros and Lygouras's sensor. ``ids`` are the known
landmark identities (``-1`` where unknown); descriptors (``(K, W) uint8`` bit strings, e.g. census
descriptors) are optional and only used for descriptor gating in maximum-likelihood association.

CSV format (:func:`write_observation_csv` / :func:`read_observation_csv`)
--------------------------------------------------------------------------
One header line ``kind,t,a,b,c,id`` then one row per record, in time order:

* ``odom,t,v,omega,,`` - the odometry driving the robot from the previous frame to time ``t``
  (m/s, rad/s), one per frame, written before that frame's observations;
* ``obs,t,u,v,d,id`` - one observation of the frame at time ``t`` (``id`` -1 when unknown).

A frame with no observations still has its ``odom`` row. Lines starting with ``#`` are comments;
``# rig f cx cy baseline width height doffs`` (``doffs``, the rig's disparity offset in pixels, is
optional and 0 when absent, as in files written before it), ``# T_base_cam r00 ... r23`` (12
numbers, the top 3x4) and optionally ``# T_world_base0 ...`` (the start pose) give the rig,
camera mount and start.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stereoslam._validate import check_int, check_transform
from stereoslam.camera.model import StereoRig
from stereoslam.errors import DatasetError, InputError
from stereoslam.io._text import number, read_text


@dataclass(frozen=True)
class LandmarkObservations:
    """The stereo point observations of one frame.

    Attributes
    ----------
    z : (K, 3) float64
        ``(u, v, d)`` in pixels: left-image column, row and left-referenced disparity (> 0).
    ids : (K,) int64
        Landmark identities, ``-1`` where unknown (required, unique and >= 0 for known
        association).
    descriptors : (K, W) uint8 or None
        Optional binary descriptors for descriptor gating (Hamming distance).
    """

    z: np.ndarray
    ids: np.ndarray | None = None
    descriptors: np.ndarray | None = None

    def __post_init__(self):
        z, ids, desc = check_observations(self.z, self.ids, self.descriptors)
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "ids", ids)
        object.__setattr__(self, "descriptors", desc)

    def __len__(self) -> int:
        return int(self.z.shape[0])


def check_observations(z, ids=None, descriptors=None):
    """Validate one frame of observations; returns ``(z float64 (K,3), ids int64 (K,), desc)``.

    Parameters
    ----------
    z : (K, 3) array_like of float
        Stereo observations ``(u, v, d)`` in pixels: left-image column and row (0-based, pixel
        centres at integers) and left-referenced disparity ``d = u_left - u_right >= 0``. All
        finite. An empty 1-D array is taken as ``(0, 3)``.
    ids : (K,) array_like of int, optional
        Landmark identities, ``-1`` where unknown; default all ``-1``. Their values are not
        checked here (known association needs them unique and >= 0).
    descriptors : (K, W) uint8 array_like, optional
        Binary descriptors (``W`` bytes per observation) for descriptor gating.

    Returns
    -------
    z : (K, 3) float64
        C-contiguous copy or view of ``z``.
    ids : (K,) int64
        The ids, or ``-1`` everywhere when ``ids`` is None.
    descriptors : (K, W) uint8 or None
        C-contiguous descriptors, or None when none were given.

    Raises
    ------
    InputError
        Wrong shape, NaN/inf, negative disparity, ids of the wrong length or descriptors that are
        not ``(K, W) uint8``.
    """
    z = np.asarray(z, dtype=np.float64)
    if z.ndim == 1 and z.size == 0:
        z = z.reshape(0, 3)
    if z.ndim != 2 or z.shape[1] != 3:
        raise InputError(f"observations must have shape (K, 3) holding (u, v, d); got {z.shape}")
    if not np.all(np.isfinite(z)):
        n = int(np.count_nonzero(~np.isfinite(z).all(axis=1)))
        raise InputError(f"observations hold {n} rows with NaN or inf; expected finite (u, v, d)")
    if np.any(z[:, 2] < 0):
        bad = float(z[:, 2].min())
        raise InputError(
            f"observation disparities must be >= 0 (left-referenced, x_right = x_left - d); got {bad}"
        )
    K = z.shape[0]
    if ids is None:
        ids = np.full(K, -1, dtype=np.int64)
    else:
        ids_arr = np.asarray(ids)
        if ids_arr.shape != (K,) or (K and ids_arr.dtype.kind not in "iu"):
            raise InputError(f"observation ids must be ({K},) integers; got {ids_arr.shape} {ids_arr.dtype}")
        ids = ids_arr.astype(np.int64)
    if descriptors is not None:
        d = np.asarray(descriptors)
        if d.dtype != np.uint8 or d.ndim != 2 or d.shape[0] != K:
            raise InputError(f"descriptors must be ({K}, W) uint8; got {d.shape} {d.dtype}")
        descriptors = np.ascontiguousarray(d)
    return np.ascontiguousarray(z), ids, descriptors


@dataclass
class ObservationLog:
    """A run's input: frame times, odometry and observations, plus optional ground truth.

    Attributes
    ----------
    t : (T,) float64
        Frame times in seconds.
    v, omega : (T,) float64
        Odometry driving the robot over ``(t[i-1], t[i]]`` (m/s, rad/s); ``v[0]``, ``omega[0]``
        are ignored (the convention of :mod:`stereoslam.sim.odometry`).
    frames : list of LandmarkObservations
        One per frame.
    rig : StereoRig
        The rectified rig that measured ``(u, v, d)``.
    T_base_cam : (4, 4) float64
        Left-camera mount on the robot base.
    T_world_base_true : (T, 4, 4) float64 or None
        Ground-truth base poses (simulation), used for the start pose and for evaluation.
    landmarks_true : (M, 3) float64 or None
        Ground-truth landmark positions, row ``i`` has id ``landmark_ids_true[i]``.
    landmark_ids_true : (M,) int64 or None
    meta : dict
        Free-form facts (scenario parameters).
    """

    t: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    frames: list
    rig: StereoRig
    T_base_cam: np.ndarray
    T_world_base_true: np.ndarray | None = None
    landmarks_true: np.ndarray | None = None
    landmark_ids_true: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=np.float64)
        n = self.t.shape[0] if self.t.ndim == 1 else -1
        if n < 1:
            raise InputError(f"log times must be a non-empty (T,) array; got {np.shape(self.t)}")
        if np.any(np.diff(self.t) <= 0):
            raise InputError("log times must be strictly increasing")
        self.v = np.asarray(self.v, dtype=np.float64)
        self.omega = np.asarray(self.omega, dtype=np.float64)
        for name in ("v", "omega"):
            a = getattr(self, name)
            if a.shape != (n,) or not np.all(np.isfinite(a)):
                raise InputError(f"odometry {name} must be a finite ({n},) array; got {a.shape}")
        if len(self.frames) != n:
            raise InputError(f"expected {n} observation frames (one per time); got {len(self.frames)}")
        for i, f in enumerate(self.frames):
            if not isinstance(f, LandmarkObservations):
                raise InputError(f"frame {i} must be LandmarkObservations; got {type(f).__name__}")
        if not isinstance(self.rig, StereoRig) or not self.rig.rectified:
            raise InputError("the log needs a rectified StereoRig")
        self.T_base_cam = np.asarray(self.T_base_cam, dtype=np.float64)
        if self.T_base_cam.shape != (4, 4):
            raise InputError(f"T_base_cam must be 4x4; got {self.T_base_cam.shape}")
        if self.T_world_base_true is not None:
            self.T_world_base_true = np.asarray(self.T_world_base_true, dtype=np.float64)
            if self.T_world_base_true.shape != (n, 4, 4):
                raise InputError(f"T_world_base_true must be ({n}, 4, 4); got {self.T_world_base_true.shape}")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def head(self, n: int) -> ObservationLog:
        """The log of the first ``n`` frames (what an interrupted run processed).

        Parameters
        ----------
        n : int
            Frames to keep, ``1 <= n <= len(self)``.

        Returns
        -------
        ObservationLog
        """
        from dataclasses import replace

        n = check_int("n", n, 1, len(self))
        T = None if self.T_world_base_true is None else self.T_world_base_true[:n]
        return replace(self, t=self.t[:n], v=self.v[:n], omega=self.omega[:n], frames=self.frames[:n],
                       T_world_base_true=T)

    def start_pose(self) -> np.ndarray | None:
        """``T_world_base`` of the first frame: the true one, else ``meta["T_world_base0"]``."""
        if self.T_world_base_true is not None:
            return self.T_world_base_true[0]
        T0 = self.meta.get("T_world_base0")
        return None if T0 is None else np.asarray(T0, dtype=np.float64)

    @property
    def n_observations(self) -> int:
        return int(sum(len(f) for f in self.frames))


def write_observation_csv(path, log: ObservationLog) -> Path:
    """Write ``log`` (odometry, observations, rig and mount; no ground truth) as CSV.

    The format is the one in the module docstring; floats are written with ``repr`` so that
    :func:`read_observation_csv` reads back exactly the same values. Descriptors, true poses
    (except the start pose, as ``# T_world_base0``), true landmarks and ``meta`` are not written.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; missing parent folders are created and an existing file is overwritten.
    log : ObservationLog
        The run input to write: times (s), odometry ``v`` (m/s) and ``omega`` (rad/s), per-frame
        ``(u, v, d)`` observations (pixels) with ids, the rectified rig and ``T_base_cam``.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    rig = log.rig
    with open(p, "w") as fh:
        fh.write(f"# rig {rig.f!r} {rig.cx!r} {rig.cy!r} {rig.baseline!r} {rig.size[0]} {rig.size[1]} "
                 f"{rig.doffs!r}\n")
        fh.write("# T_base_cam " + " ".join(repr(float(x)) for x in log.T_base_cam[:3].ravel()) + "\n")
        T0 = log.start_pose()
        if T0 is not None:
            fh.write("# T_world_base0 " + " ".join(repr(float(x)) for x in T0[:3].ravel()) + "\n")
        fh.write("kind,t,a,b,c,id\n")
        for i, frame in enumerate(log.frames):
            ti = float(log.t[i])
            fh.write(f"odom,{ti!r},{float(log.v[i])!r},{float(log.omega[i])!r},,\n")
            for zk, idk in zip(frame.z, frame.ids, strict=True):
                fh.write(f"obs,{ti!r},{float(zk[0])!r},{float(zk[1])!r},{float(zk[2])!r},{int(idk)}\n")
    return p


#: Pixel noise may put an observation slightly outside its image; farther out it is no observation.
PIXEL_MARGIN = 16.0


def _header_rig(vals, where) -> StereoRig:
    """``# rig f cx cy baseline width height [doffs]``."""
    if len(vals) not in (6, 7):
        raise DatasetError(f"{where}: '# rig' is f cx cy baseline width height [doffs]; got {len(vals)} values")
    f, cx, cy, B = (number(x, where, name) for x, name in zip(vals[:4], ("f", "cx", "cy", "baseline"), strict=True))
    w, h = (number(x, where, name, integer=True, lo=1, hi=1 << 15) for x, name in zip(vals[4:6], ("width", "height"),
                                                                                         strict=True))
    doffs = number(vals[6], where, "doffs") if len(vals) == 7 else 0.0
    if f <= 0 or B <= 0:
        raise DatasetError(f"{where}: '# rig' needs f > 0 pixels and baseline > 0 metres; got f {f:g}, baseline {B:g}")
    try:
        return StereoRig.from_rectified(f, cx, cy, B, (w, h), doffs=doffs)
    except InputError as exc:
        raise DatasetError(f"{where}: '# rig' is no rectified rig: {exc}") from None


def _header_transform(parts, where) -> np.ndarray:
    """``# T_base_cam r00 ... r23`` (the top 3x4 of a rigid transform; also ``# T_world_base0``)."""
    if len(parts) != 13:
        raise DatasetError(f"{where}: '# {parts[0]}' needs 12 numbers (the top 3x4, row-major); got {len(parts) - 1}")
    T = np.vstack([np.array([number(x, where, parts[0]) for x in parts[1:]]).reshape(3, 4), [0, 0, 0, 1]])
    try:
        return check_transform(T, parts[0])
    except InputError as exc:
        raise DatasetError(f"{where}: {exc}") from None


def _frame(rows, rig: StereoRig, path) -> LandmarkObservations:
    """One frame's observations, each checked against the rig's image (the message names its line)."""
    w, h = rig.size
    for n, u, v, d, _ in rows:
        if not (-PIXEL_MARGIN <= u <= w - 1 + PIXEL_MARGIN and -PIXEL_MARGIN <= v <= h - 1 + PIXEL_MARGIN) or d > w:
            raise DatasetError(f"{path}:{n}: observation (u, v, d) = ({u:g}, {v:g}, {d:g}) is not of a {w}x{h} image "
                               f"(u, v inside it up to {PIXEL_MARGIN:g} pixels, 0 < d <= {w})")
    z = np.array([r[1:4] for r in rows], dtype=np.float64).reshape(-1, 3)
    return LandmarkObservations(z, np.array([r[4] for r in rows], dtype=np.int64))


def read_observation_csv(path, rig: StereoRig | None = None, T_base_cam=None) -> ObservationLog:
    """Read a CSV written by :func:`write_observation_csv` (see the module docstring).

    ``rig`` / ``T_base_cam`` override (or supply, when the file has no ``# rig`` line) the rig and
    mount.

    Parameters
    ----------
    path : str or os.PathLike
        The observation CSV.
    rig : StereoRig, optional
        Rectified rig of the observations; default the file's ``# rig f cx cy baseline width
        height [doffs]`` header (pixels, metres).
    T_base_cam : (4, 4) array_like, optional
        Left-camera mount ``T_base_cam`` (metres); default the file's ``# T_base_cam`` header,
        else :func:`stereoslam.geometry.mount.T_base_cam`.

    Returns
    -------
    ObservationLog
        One frame per ``odom`` row, with its ``obs`` rows as :class:`LandmarkObservations`
        (no descriptors). No ground truth (``T_world_base_true``, ``landmarks_true`` are None);
        ``meta["T_world_base0"]`` holds the ``(4, 4)`` start pose when the file has one.

    Raises
    ------
    DatasetError
        If the file does not exist or is binary or not UTF-8, a header or row is malformed (the
        message names the file, the line and the field), a row has an unknown kind, an ``obs``
        row has no ``odom`` row at its time before it, the times do not increase, an observation
        is absurd (``d <= 0``, ``d`` above the image width, or ``(u, v)`` more than
        ``PIXEL_MARGIN`` pixels outside the image), there is no ``odom`` row, or no rig is given
        and the file has no ``# rig`` header.
    InputError
        If the log itself is inconsistent (e.g. a rig that is not rectified), as
        :class:`ObservationLog` checks.
    """
    p = Path(path)
    file_rig, file_T, file_T0 = None, None, None
    t, v, om = [], [], []
    rows: list[list] = []  # per frame: (line, u, v, d, id) of its observations
    for n, line in enumerate(read_text(p, "observation CSV").splitlines(), 1):
        s = line.strip()
        where = f"{p}:{n}"
        if s.startswith("#"):
            parts = s[1:].split()
            if parts and parts[0] == "rig":
                file_rig = _header_rig(parts[1:], where)
            elif parts and parts[0] in ("T_base_cam", "T_world_base0"):
                T = _header_transform(parts, where)
                file_T, file_T0 = (T, file_T0) if parts[0] == "T_base_cam" else (file_T, T)
            continue
        cols = [c.strip() for c in s.split(",")]
        if not s or cols[0] == "kind":
            continue
        if cols[0] not in ("odom", "obs"):
            raise DatasetError(f"{where}: unknown record kind {cols[0][:20]!r}; expected odom or obs")
        if not 4 <= len(cols) <= 6 or (cols[0] == "obs" and len(cols) < 5):
            raise DatasetError(f"{where}: a row is 'kind,t,a,b,c,id' (odom: t,v,omega; obs: t,u,v,d,id); "
                               f"got {len(cols)} columns: {s[:60]!r}")
        ti = number(cols[1], where, "t (s)")
        if cols[0] == "odom":
            if t and ti <= t[-1]:
                raise DatasetError(f"{where}: odom times must increase; {cols[1][:30]!r} follows {t[-1]!r}")
            t.append(ti)
            v.append(number(cols[2], where, "v (m/s)"))
            om.append(number(cols[3], where, "omega (rad/s)"))
            rows.append([])
            continue
        if not t or ti != t[-1]:
            raise DatasetError(f"{where}: observation without a preceding odom row at its time")
        u_, v_, d_ = (number(c, where, name) for c, name in zip(cols[2:5], ("u", "v", "d"), strict=True))
        if d_ <= 0:
            raise DatasetError(f"{where}: the disparity d must be > 0 pixels (a point in front of the rig); "
                               f"got {cols[4]!r}")
        ident = number(cols[5], where, "id", integer=True, lo=-1, hi=2**63 - 1) if len(cols) > 5 and cols[5] else -1
        rows[-1].append((n, u_, v_, d_, ident))
    if not t:
        raise DatasetError(f"{p}: no odom rows")
    rig = rig or file_rig
    if rig is None:
        raise DatasetError(f"{p}: no '# rig' header; pass the rig explicitly")
    if not isinstance(rig, StereoRig):
        raise InputError(f"rig must be a StereoRig; got {type(rig).__name__}")
    frames = [_frame(r, rig, p) for r in rows]
    if T_base_cam is None:
        T_base_cam = file_T
    if T_base_cam is None:
        from stereoslam.geometry.mount import T_base_cam as default_mount

        T_base_cam = default_mount()
    meta = {} if file_T0 is None else {"T_world_base0": file_T0}
    return ObservationLog(np.asarray(t), np.asarray(v), np.asarray(om), frames, rig, T_base_cam, meta=meta)

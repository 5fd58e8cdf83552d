"""The per-frame feature stream (u, v, d, X, Y, Z, score, descriptor) and its CSV / NPZ files.

What Kalomiros and Lygouras's sensor streams to the FastSLAM host: for every frame, the feature positions
``(u, v)`` with their disparities ``d`` and, given a rectified rig, the triangulated left-camera
points ``(X, Y, Z)``.

CSV layout: one header line, then one line per feature, columns in this order and present only
when the frames carry them: ``frame, timestamp, u, v, d, X, Y, Z, score, descriptor``. Floats are
written with enough digits to read back exactly (float32: 9, float64: 17 significant digits);
the descriptor is the uint64 census code in decimal. NPZ layout: the same columns concatenated
over frames plus ``frame_index (F,)``, ``timestamps (F,)`` and ``offsets (F + 1,)``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stereoslam._validate import writing
from stereoslam.errors import DatasetError, InputError

OPTIONAL = ("d", "X", "Y", "Z", "descriptor")
ORDER = ("frame", "timestamp", "u", "v", "d", "X", "Y", "Z", "score", "descriptor")
_F32 = ("u", "v", "d", "score")
_F64 = ("X", "Y", "Z")


@dataclass(frozen=True)
class FeatureFrame:
    """The features of one frame.

    Attributes
    ----------
    frame : int
        Frame index in its source.
    timestamp : float
        Seconds.
    u, v : (N,) float32
        Left-image pixel coordinates.
    score : (N,) float32
        Detector score.
    d : (N,) float32 or None
        Disparity, pixels (``x_right = u - d``).
    X, Y, Z : (N,) float64 or None
        Left-camera-frame point, metres (all three or none).
    descriptor : (N,) uint64 or None
        Census code.
    """

    frame: int
    timestamp: float
    u: np.ndarray
    v: np.ndarray
    score: np.ndarray
    d: np.ndarray | None = None
    X: np.ndarray | None = None
    Y: np.ndarray | None = None
    Z: np.ndarray | None = None
    descriptor: np.ndarray | None = None

    def __post_init__(self):
        u = np.ascontiguousarray(self.u, dtype=np.float32).reshape(-1)
        n = u.shape[0]

        def col(name, dtype):
            val = getattr(self, name)
            if val is None:
                return None
            arr = np.ascontiguousarray(val, dtype=dtype).reshape(-1)
            if arr.shape[0] != n:
                raise InputError(f"FeatureFrame.{name} must have {n} values like u; got {arr.shape[0]}")
            return arr

        object.__setattr__(self, "u", u)
        for name in ("v", "score", "d"):
            object.__setattr__(self, name, col(name, np.float32))
        if self.v is None or self.score is None:
            raise InputError("FeatureFrame needs u, v and score")
        xyz = [getattr(self, k) is None for k in ("X", "Y", "Z")]
        if any(xyz) and not all(xyz):
            raise InputError("FeatureFrame needs all of X, Y, Z or none")
        for name in ("X", "Y", "Z"):
            object.__setattr__(self, name, col(name, np.float64))
        object.__setattr__(self, "descriptor", col("descriptor", np.uint64))
        object.__setattr__(self, "frame", int(self.frame))
        object.__setattr__(self, "timestamp", float(self.timestamp))

    def __len__(self) -> int:
        return int(self.u.shape[0])

    @property
    def columns(self) -> tuple[str, ...]:
        """The columns this frame carries, in file order."""
        return tuple(c for c in ORDER if c in ("frame", "timestamp") or getattr(self, c) is not None)

    @property
    def xyz(self) -> np.ndarray | None:
        """(N, 3) float64 points or None."""
        return None if self.X is None else np.stack([self.X, self.Y, self.Z], axis=1)

    @classmethod
    def from_features(cls, features, frame: int = 0, timestamp: float = 0.0) -> FeatureFrame:
        """From a :class:`stereoslam.features.Features` (no disparity)."""
        return cls(frame, timestamp, features.uv[:, 0], features.uv[:, 1], features.score,
                   descriptor=features.descriptor)

    @classmethod
    def from_matches(cls, matches, rig=None, frame: int = 0, timestamp: float = 0.0) -> FeatureFrame:
        """From :class:`stereoslam.stereo.sparse.SparseMatches`; triangulated when ``rig`` is
        given (a rectified :class:`StereoRig`)."""
        X = Y = Z = None
        if rig is not None:
            from stereoslam.geometry.triangulation import triangulate

            xyz = triangulate(matches.uv, matches.disparity, rig)
            X, Y, Z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
        return cls(frame, timestamp, matches.uv[:, 0], matches.uv[:, 1], matches.score,
                   d=matches.disparity, X=X, Y=Y, Z=Z, descriptor=matches.descriptor)

    def __eq__(self, other) -> bool:
        if not isinstance(other, FeatureFrame) or self.columns != other.columns:
            return False
        if (self.frame, self.timestamp) != (other.frame, other.timestamp):
            return False
        return all(
            np.array_equal(getattr(self, c), getattr(other, c), equal_nan=c != "descriptor")
            for c in self.columns[2:]
        )

    __hash__ = None


def _fmt(name: str, arr: np.ndarray) -> list[str]:
    if name == "descriptor":
        return [str(int(x)) for x in arr]
    if name in _F64:
        return [format(float(x), ".17g") for x in arr]
    return [format(float(x), ".9g") for x in arr]


class FeatureCsvWriter:
    """Streams frames to a CSV file, one flush per frame (an interrupted run keeps every frame
    written so far). The first frame fixes the columns.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "f.csv")
    >>> with FeatureCsvWriter(p) as w:
    ...     w.write(FeatureFrame(0, 0.0, [1.0], [2.0], [0.5]))
    >>> from pathlib import Path
    >>> Path(p).read_text().splitlines()
    ['frame,timestamp,u,v,score', '0,0,1,2,0.5']
    """

    def __init__(self, path):
        self.path = Path(path)
        with writing(self.path):
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "w", newline="")  # noqa: SIM115 - closed in close()
        self._writer = csv.writer(self._fh)
        self.columns: tuple[str, ...] | None = None
        self.n_frames = 0

    def write(self, frame: FeatureFrame) -> None:
        if not isinstance(frame, FeatureFrame):
            raise InputError(f"expected a FeatureFrame; got {type(frame).__name__}")
        if self.columns is None:
            self.columns = frame.columns
            self._writer.writerow(self.columns)
        elif frame.columns != self.columns:
            raise InputError(f"frame columns {frame.columns} differ from the file's {self.columns}")
        n = len(frame)
        cols = [[str(frame.frame)] * n, [format(frame.timestamp, ".17g")] * n]
        cols += [_fmt(c, getattr(frame, c)) for c in self.columns[2:]]
        with writing(self.path):
            self._writer.writerows(zip(*cols, strict=True))
            self._fh.flush()
        self.n_frames += 1

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()

    def __enter__(self) -> FeatureCsvWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _as_frames(frames) -> list[FeatureFrame]:
    if isinstance(frames, FeatureFrame):
        return [frames]
    frames = list(frames)
    for f in frames:
        if not isinstance(f, FeatureFrame):
            raise InputError(f"expected FeatureFrame objects; got {type(f).__name__}")
    return frames


def write_features_csv(path, frames) -> Path:
    """Write one FeatureFrame or a sequence of them to ``path`` (CSV layout of the module).

    Parameters
    ----------
    path : str or Path
        Output file (overwritten); missing parent folders are created.
    frames : FeatureFrame or iterable of FeatureFrame
        At least one frame; the first fixes the columns.

    Returns
    -------
    Path
        The CSV file written: a header line of the frames' columns, then one row per feature,
        frame after frame.

    Raises
    ------
    InputError
        ``frames`` is empty or holds a non-:class:`FeatureFrame` item, or a later frame's columns
        are not the first frame's.
    """
    frames = _as_frames(frames)
    if not frames:
        raise InputError("no frames to write")
    with FeatureCsvWriter(path) as w:
        for f in frames:
            w.write(f)
    return Path(path)


def read_features_csv(path) -> list[FeatureFrame]:
    """Read a feature CSV back into frames (in file order).

    Parameters
    ----------
    path : str or Path
        A file in the CSV layout of the module docstring (rows of one frame are consecutive).

    Returns
    -------
    list of FeatureFrame
        One per run of equal ``frame`` values; empty when the file has only its header. Values
        read back exactly as written (``u, v, d, score`` float32, ``X, Y, Z`` float64,
        ``descriptor`` uint64).

    Raises
    ------
    DatasetError
        Missing or empty file, a header that is not a feature CSV, or a malformed value.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"feature file not found: {path}")
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise DatasetError(f"{path} is empty; expected a header line")
    header = tuple(rows[0])
    required = ("frame", "timestamp", "u", "v", "score")
    if any(c not in header for c in required) or any(c not in ORDER for c in header):
        raise DatasetError(f"{path}: header {header} is not a feature CSV (expected columns of {ORDER})")
    body = rows[1:]
    cols = {c: [r[i] for r in body] for i, c in enumerate(header)}
    try:
        frame_ids = np.array([int(x) for x in cols["frame"]], dtype=np.int64)
        data = {}
        for c in header[2:]:
            if c == "descriptor":
                data[c] = np.array([int(x) for x in cols[c]], dtype=np.uint64)
            else:
                data[c] = np.array([float(x) for x in cols[c]], dtype=np.float64)
        stamps = np.array([float(x) for x in cols["timestamp"]])
    except (ValueError, IndexError) as exc:
        raise DatasetError(f"{path}: malformed value ({exc})") from None
    out = []
    if len(frame_ids) == 0:
        return out
    starts = np.flatnonzero(np.r_[True, frame_ids[1:] != frame_ids[:-1]])
    ends = np.r_[starts[1:], len(frame_ids)]
    for a, b in zip(starts, ends, strict=True):
        kw = {c: data[c][a:b] for c in header[2:]}
        out.append(FeatureFrame(int(frame_ids[a]), float(stamps[a]), **kw))
    return out


def write_features_npz(path, frames) -> Path:
    """Write frames to one compressed NPZ (layout in the module docstring).

    Parameters
    ----------
    path : str or Path
        Output file, written under exactly this name (no ``.npz`` is appended); missing parent
        folders are created.
    frames : FeatureFrame or iterable of FeatureFrame
        At least one frame, all with the same columns.

    Returns
    -------
    Path
        ``path``: a compressed NPZ of the concatenated columns plus ``frame_index``,
        ``timestamps`` and ``offsets``.

    Raises
    ------
    InputError
        Nothing to write, a non-:class:`FeatureFrame` item, frames that carry different column
        sets, or a ``path`` that cannot be written (a folder, under a file, no permission).
    """
    frames = _as_frames(frames)
    if not frames:
        raise InputError("no frames to write")
    columns = frames[0].columns
    for f in frames:
        if f.columns != columns:
            raise InputError(f"all frames must carry the same columns; got {f.columns} and {columns}")
    arrays = {c: np.concatenate([getattr(f, c) for f in frames]) for c in columns[2:]}
    arrays["frame_index"] = np.array([f.frame for f in frames], np.int64)
    arrays["timestamps"] = np.array([f.timestamp for f in frames], np.float64)
    arrays["offsets"] = np.r_[0, np.cumsum([len(f) for f in frames])].astype(np.int64)
    path = Path(path)
    with writing(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as fh:  # a file, not a name: NumPy turns a name "x" (a folder's too) into "x.npz"
            np.savez_compressed(fh, **arrays)
    return path


def read_features_npz(path) -> list[FeatureFrame]:
    """Read frames written by :func:`write_features_npz`.

    Parameters
    ----------
    path : str or Path
        An NPZ with ``frame_index``, ``timestamps``, ``offsets``, ``u``, ``v``, ``score`` and any
        of the optional columns.

    Returns
    -------
    list of FeatureFrame
        In the stored order.

    Raises
    ------
    DatasetError
        Missing or unreadable file, or required arrays absent.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"feature file not found: {path}")
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise DatasetError(f"{path} is not a readable NPZ file ({exc})") from None
    with z:
        need = {"frame_index", "timestamps", "offsets", "u", "v", "score"}
        if not need <= set(z.files):
            raise DatasetError(f"{path} lacks {sorted(need - set(z.files))}; not a feature NPZ")
        cols = [c for c in ORDER[2:] if c in z.files]
        data = {c: z[c] for c in cols}
        off = z["offsets"]
        fi = z["frame_index"]
        ts = z["timestamps"]
    return [
        FeatureFrame(int(fi[k]), float(ts[k]), **{c: data[c][off[k] : off[k + 1]] for c in cols})
        for k in range(len(fi))
    ]

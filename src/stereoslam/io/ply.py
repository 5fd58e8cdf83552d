"""PLY point clouds: binary little-endian, ``x y z`` float32 with optional ``red green blue`` uchar.

Readable by Open3D, MeshLab, CloudCompare and ``plyfile``. :class:`PlyWriter` appends points and
rewrites the vertex count after every append, so an interrupted run leaves a valid file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam._validate import writing
from stereoslam.errors import DatasetError, InputError
from stereoslam.io._streaming import StreamingWriter
from stereoslam.io.commit import track

_COUNT_WIDTH = 12  # room for the vertex count, padded with spaces, so it can be patched in place


def _check_points(xyz, rgb):
    xyz = np.asarray(xyz, dtype=np.float32)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise InputError(f"points must be (N, 3); got {xyz.shape}")
    if rgb is not None:
        rgb = np.asarray(rgb)
        if rgb.shape != xyz.shape:
            raise InputError(f"rgb must be (N, 3) like the points {xyz.shape}; got {rgb.shape}")
        if rgb.dtype != np.uint8:
            if rgb.dtype.kind == "f" and rgb.size and rgb.max() <= 1.0:
                rgb = rgb * 255.0
            rgb = np.clip(np.round(rgb), 0, 255).astype(np.uint8)
    return xyz, rgb


def _vertex_dtype(with_rgb: bool) -> np.dtype:
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if with_rgb:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    return np.dtype(fields)


def _header(n: int, with_rgb: bool) -> bytes:
    lines = [
        "ply",
        "format binary_little_endian 1.0",
        "comment written by stereoslam",
        f"element vertex {str(n).ljust(_COUNT_WIDTH)}",
        "property float x",
        "property float y",
        "property float z",
    ]
    if with_rgb:
        lines += ["property uchar red", "property uchar green", "property uchar blue"]
    lines.append("end_header")
    return ("\n".join(lines) + "\n").encode("ascii")


def _records(xyz, rgb) -> bytes:
    rec = np.empty(len(xyz), dtype=_vertex_dtype(rgb is not None))
    rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    if rgb is not None:
        rec["red"], rec["green"], rec["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    return rec.tobytes()


def write_ply(path, xyz, rgb=None) -> Path:
    """Write ``(N, 3)`` points (metres) and optional ``(N, 3)`` uint8 colours.

    Parameters
    ----------
    path : str or Path
        Output file (binary little-endian PLY); missing parent folders are created.
    xyz : (N, 3) array_like
        Points in metres (any frame; stored as float32).
    rgb : (N, 3) array_like, optional
        Colours R, G, B: uint8, or floats in ``[0, 1]`` (scaled by 255) or ``[0, 255]``
        (rounded and clipped).

    Returns
    -------
    Path
        The binary little-endian PLY written: one ``vertex`` element of N float32 ``x, y, z``,
        plus uchar ``red, green, blue`` when ``rgb`` is given.

    Raises
    ------
    InputError
        ``xyz`` is not ``(N, 3)`` or ``rgb`` does not have its shape.
    """
    xyz, rgb = _check_points(xyz, rgb)
    p = Path(path)
    with writing(p):
        p.parent.mkdir(parents=True, exist_ok=True)
        with open(p, "wb") as fh:
            fh.write(_header(len(xyz), rgb is not None))
            fh.write(_records(xyz, rgb))
    return p


class PlyWriter(StreamingWriter):
    """Append points frame by frame; the file is a valid PLY after every :meth:`append`.

    Inside a run folder the file is tracked by its commit record (:mod:`stereoslam.io.commit`);
    when the run resumes, the writer appends to the committed points.

    Parameters
    ----------
    path : str or Path
    with_rgb : bool
        Whether vertices carry colour (fixed for the whole file).
    """

    def __init__(self, path, with_rgb: bool = False):
        self.path = Path(path)
        self.with_rgb = with_rgb
        self.count = 0
        header = _header(0, with_rgb)
        self._count_offset = header.index(b"element vertex ") + len(b"element vertex ")
        with writing(self.path):
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if track(self.path):  # a resumed run: keep the committed points, count them
                self.count = (self.path.stat().st_size - len(header)) // _vertex_dtype(with_rgb).itemsize
                self._fh = open(self.path, "r+b")
                self._fh.seek(self._count_offset)
                self._fh.write(str(self.count).ljust(_COUNT_WIDTH).encode("ascii"))
            else:
                self._fh = open(self.path, "wb")
                self._fh.write(header)
            self._fh.flush()

    def append(self, xyz, rgb=None) -> None:
        """Add ``(N, 3)`` points; ``rgb`` is required iff the writer was opened ``with_rgb``."""
        if (rgb is None) == self.with_rgb:
            raise InputError(
                f"this PLY writer was opened with_rgb={self.with_rgb}; got rgb={'None' if rgb is None else 'array'}"
            )
        xyz, rgb = _check_points(xyz, rgb)
        if len(xyz) == 0:
            return
        with writing(self.path):
            self._fh.seek(0, 2)
            self._fh.write(_records(xyz, rgb))
            self.count += len(xyz)
            self._fh.seek(self._count_offset)
            self._fh.write(str(self.count).ljust(_COUNT_WIDTH).encode("ascii"))
            self._fh.flush()


def read_ply(path):
    """Read a PLY written by stereoslam (or any binary-LE/ASCII vertex-only x y z [rgb] file).

    Parameters
    ----------
    path : str or Path
        A ``binary_little_endian`` or ``ascii`` PLY whose vertex element has ``x``, ``y``,
        ``z`` and optionally ``red``, ``green``, ``blue``.

    Returns
    -------
    xyz : (N, 3) float32
    rgb : (N, 3) uint8 or None
        None when the file has no colour properties.

    Raises
    ------
    DatasetError
        Missing file, no ``ply`` magic, no ``end_header`` or vertex element, an unsupported
        property type or format, or truncated data.
    """
    p = Path(path)
    if not p.is_file():
        raise DatasetError(f"PLY file not found: {p}")
    with open(p, "rb") as fh:
        if fh.readline().strip() != b"ply":
            raise DatasetError(f"{p} is not a PLY file (no 'ply' magic)")
        fmt, n, props, in_vertex = None, None, [], False
        while True:
            line = fh.readline()
            if not line:
                raise DatasetError(f"{p}: PLY header has no end_header")
            tok = line.split()
            if not tok:
                continue
            if tok[0] == b"format":
                fmt = tok[1].decode()
            elif tok[0] == b"element":
                in_vertex = tok[1] == b"vertex"
                if in_vertex:
                    n = int(tok[2])
            elif tok[0] == b"property" and in_vertex:
                props.append((tok[2].decode(), tok[1].decode()))
            elif tok[0] == b"end_header":
                break
        if n is None:
            raise DatasetError(f"{p}: PLY has no vertex element")
        types = {"float": "f4", "float32": "f4", "double": "f8", "uchar": "u1", "uint8": "u1",
                 "int": "i4", "uint": "u4", "short": "i2", "ushort": "u2", "char": "i1"}
        try:
            dt_fields = [(name, types[t]) for name, t in props]
        except KeyError as exc:
            raise DatasetError(f"{p}: unsupported PLY property type {exc}") from exc
        if fmt == "binary_little_endian":
            dt = np.dtype([(k, "<" + v) for k, v in dt_fields])
            buf = fh.read(n * dt.itemsize)
            if len(buf) != n * dt.itemsize:
                raise DatasetError(f"{p} is truncated: expected {n} vertices")
            rec = np.frombuffer(buf, dtype=dt)
        elif fmt == "ascii":
            rows = np.loadtxt(fh, max_rows=n, ndmin=2)
            rec = {name: rows[:, i] for i, (name, _) in enumerate(dt_fields)}
        else:
            raise DatasetError(f"{p}: PLY format {fmt!r} is not supported (binary_little_endian, ascii)")
    xyz = np.stack([rec["x"], rec["y"], rec["z"]], axis=1).astype(np.float32)
    names = [k for k, _ in dt_fields]
    rgb = None
    if all(c in names for c in ("red", "green", "blue")):
        rgb = np.stack([rec["red"], rec["green"], rec["blue"]], axis=1).astype(np.uint8)
    return xyz, rgb

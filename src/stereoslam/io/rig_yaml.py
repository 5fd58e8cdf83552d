"""Rig files: the package's own FileStorage YAML, and :func:`read_rig`/:func:`write_rig` for every format.

:func:`read_rig` recognises by content

- the package's own format (below; ``stereoslam calibrate`` writes it);
- an OpenCV stereo calibration (``M1, D1, M2, D2, R, T[, R1, R2, P1, P2, Q]``; one file, or
  ``intrinsics.yml`` + ``extrinsics.yml`` as ``A,B`` or their folder);
- a ROS ``camera_info`` pair, given as ``LEFT.yaml,RIGHT.yaml`` or a folder holding ``left.yaml``
  and ``right.yaml``;

and names what is wrong with anything else in one line, in particular one camera's calibration
(what ``stereoslam calibrate`` writes for a single camera). :func:`write_rig` writes each
(``format="stereoslam" | "opencv" | "ros"``). The OpenCV and ROS layouts and their conventions
are in :mod:`stereoslam.io.rig_formats`.

The package's FileStorage layout (all matrices ``opencv-matrix`` nodes, float64)::

    image_width, image_height   int
    K1, D1, K2, D2              3x3 and 1x5
    R, T                        3x3 and 3x1: T_right_left, i.e. x_right = R x_left + T (metres)
    rectified                   0/1
    f, cx, cy, baseline, Q      only for rectified rigs (derived; checked on read)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import DatasetError, InputError
from stereoslam.io._text import integer_value, one_line
from stereoslam.io.rig_formats import (
    _writable_filestorage,
    camera_info_from_fields,
    image_size_fields,
    load_fields,
    matrix_field,
    read_camera_info,
    read_ros_rig,
    rig_from_camera_info,
    rig_from_opencv_fields,
    ros_pair_paths,
    write_camera_info,
    write_opencv_rig,
    write_ros_rig,
)

__all__ = ["read_rig", "write_rig", "read_camera_info", "write_camera_info", "FORMATS"]

_REQUIRED = ("image_width", "image_height", "K1", "D1", "K2", "D2", "R", "T")
#: What :func:`write_rig` writes.
FORMATS = ("stereoslam", "opencv", "ros")
_OPENCV_SAMPLE = ("intrinsics.yml", "extrinsics.yml")  # what OpenCV's stereo_calib sample saves


def write_rig(path, rig: StereoRig, format: str = "stereoslam", *, rectification=None) -> Path:
    """Write ``rig`` in the package's format, OpenCV's or ROS's.

    Parameters
    ----------
    path : str or Path
        Output file (``"stereoslam"``, ``"opencv"``; ``.xml``/``.json`` suffixes give XML/JSON
        for ``"opencv"``) or folder (``"ros"``: ``left.yaml`` and ``right.yaml``); missing parent
        folders are created.
    rig : StereoRig
        Intrinsics, distortion and ``T_right_left`` (stored as ``R``, ``T`` in metres); a
        rectified rig also gets ``f``, ``cx``, ``cy``, ``baseline`` and ``Q`` (``"stereoslam"``)
        or ``R1, R2, P1, P2, Q`` (``"opencv"``).
    format : {"stereoslam", "opencv", "ros"}
        The package's layout (module docstring), an OpenCV stereo calibration
        (:func:`~stereoslam.io.rig_formats.write_opencv_rig`) or a ROS camera_info pair
        (:func:`~stereoslam.io.rig_formats.write_ros_rig`).
    rectification : object with ``R1, R2, P1, P2, Q``, optional
        ``"opencv"`` and ``"ros"`` only: the rectification to store (e.g.
        :func:`stereoslam.camera.rectify.rectify_stereo`'s result).

    Returns
    -------
    Path
        ``path``; :func:`read_rig` reads it back to an equal rig.

    Raises
    ------
    InputError
        ``rig`` is not a :class:`~stereoslam.camera.model.StereoRig`, an unknown ``format``, or
        a ``rectification`` with ``format="stereoslam"``.
    """
    if not isinstance(rig, StereoRig):
        raise InputError(f"write_rig expects a StereoRig; got {type(rig).__name__}")
    if format == "opencv":
        return write_opencv_rig(path, rig, rectification)
    if format == "ros":
        return write_ros_rig(path, rig, rectification)
    if format != "stereoslam":
        raise InputError(f"rig format must be one of {', '.join(FORMATS)}; got {format!r}")
    if rectification is not None:
        raise InputError("the stereoslam rig format stores no rectification; use format='opencv' or 'ros'")
    p, fs = _writable_filestorage(path)
    try:
        fs.write("image_width", int(rig.size[0]))
        fs.write("image_height", int(rig.size[1]))
        fs.write("K1", rig.left.K)
        fs.write("D1", rig.left.dist.reshape(1, 5))
        fs.write("K2", rig.right.K)
        fs.write("D2", rig.right.dist.reshape(1, 5))
        fs.write("R", rig.T_right_left[:3, :3].copy())
        fs.write("T", rig.T_right_left[:3, 3].reshape(3, 1).copy())
        fs.write("rectified", int(rig.rectified))
        if rig.rectified:
            fs.write("f", rig.f)
            fs.write("cx", rig.cx)
            fs.write("cy", rig.cy)
            fs.write("baseline", rig.baseline)
            fs.write("Q", rig.Q)
    finally:
        fs.release()
    return p


def _field_names(doc: dict) -> str:
    return one_line(", ".join(str(k) for k in list(doc)[:8]), 120)


def _one_camera(doc: dict) -> bool:
    return "camera_matrix" in doc  # ROS camera_info, or OpenCV's single-camera calibration


def _rig_from_fields(doc: dict, where) -> StereoRig:
    """The package's own layout (module docstring)."""
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise DatasetError(f"{where}: rig file is missing fields {', '.join(missing)}")
    w, h = image_size_fields(doc, "image_width", "image_height", where)
    rectified = doc.get("rectified", 0)
    if not isinstance(rectified, bool):
        rectified = bool(integer_value(rectified, where, "rectified", lo=0, hi=1))
    T = np.eye(4)
    T[:3, :3] = matrix_field(doc, "R", where, (3, 3))
    T[:3, 3] = matrix_field(doc, "T", where, (3,))
    try:
        left = Camera(K=matrix_field(doc, "K1", where, (3, 3)), dist=matrix_field(doc, "D1", where).ravel(),
                      size=(w, h))
        right = Camera(K=matrix_field(doc, "K2", where, (3, 3)), dist=matrix_field(doc, "D2", where).ravel(),
                       size=(w, h))
        return StereoRig(left=left, right=right, T_right_left=T, rectified=rectified)
    except (ValueError, InputError) as exc:
        raise DatasetError(f"{where}: invalid rig: {exc}") from exc


def read_rig(path, *, size=None, rectified: bool | None = None) -> StereoRig:
    """Read a stereo rig from any of the formats of the module docstring, recognised by content.

    Parameters
    ----------
    path : str or Path
        A rig file (the package's, or an OpenCV stereo calibration: ``cv2.FileStorage`` YAML,
        XML or JSON); two files joined by a comma (``LEFT.yaml,RIGHT.yaml`` ROS camera_info, or
        OpenCV's ``intrinsics.yml,extrinsics.yml``); or a folder holding ``left.yaml`` and
        ``right.yaml`` (or ``intrinsics.yml`` and ``extrinsics.yml``).
    size : (int, int), optional
        Image ``(width, height)`` for an OpenCV calibration that records none.
    rectified : bool, optional
        OpenCV and ROS formats (the package's records it): True when the images are already
        rectified, False for the raw rig, None to decide from the calibration
        (:mod:`stereoslam.io.rig_formats`).

    Returns
    -------
    StereoRig
        Both cameras at the file's image size, ``T_right_left`` (metres).

    Raises
    ------
    DatasetError
        Missing, empty, binary or unparsable files; missing or malformed fields (listed); one
        camera's calibration where a rig is needed; anything that is no rig file.
    """
    p = Path(path)
    if p.is_dir():
        files = [p / n for n in _OPENCV_SAMPLE]
        if not all(f.is_file() for f in files):
            return read_ros_rig(p, rectified=rectified)
    elif "," in str(path) and not p.is_file():
        files = list(ros_pair_paths(path))
    else:
        files = [p]
    docs = [load_fields(f) for f in files]
    where = ", ".join(str(f) for f in files)
    if len(docs) == 2 and all(_one_camera(d) for d in docs):
        left, right = (camera_info_from_fields(d, f) for d, f in zip(docs, files, strict=True))
        return rig_from_camera_info(left, right, rectified=rectified, where=where)
    doc = {k: v for d in docs for k, v in d.items()}
    if "M1" in doc or "M2" in doc:
        return rig_from_opencv_fields(doc, where, size=size, rectified=rectified)
    if _one_camera(doc):
        raise DatasetError(
            f"{where} holds one camera's calibration; a stereo rig needs both cameras: a stereo "
            "calibration (stereoslam calibrate --left L --right R), an OpenCV stereo calibration "
            "(M1, D1, M2, D2, R, T) or a ROS camera_info pair (LEFT.yaml,RIGHT.yaml or a folder "
            "holding left.yaml and right.yaml)"
        )
    if not any(k in doc for k in _REQUIRED):
        raise DatasetError(
            f"{where} is no stereo rig file (its fields: {_field_names(doc) or 'none'}); expected "
            "a stereoslam rig (K1, D1, K2, D2, R, T), an OpenCV stereo calibration (M1, D1, M2, D2, R, T) "
            "or a ROS camera_info pair (LEFT.yaml,RIGHT.yaml or a folder holding left.yaml and right.yaml)"
        )
    return _rig_from_fields(doc, where)

"""Rig files other tools write: OpenCV's stereo calibration and ROS ``camera_info`` pairs.

:func:`stereoslam.io.rig_yaml.read_rig` recognises these by content; this module holds their
readers and writers.

OpenCV stereo calibration
-------------------------
What OpenCV's ``stereo_calib`` sample and most OpenCV scripts save with ``cv2.FileStorage``
(YAML, XML or JSON, one file or ``intrinsics.yml`` + ``extrinsics.yml``)::

    M1, D1, M2, D2      3x3 intrinsics, distortion (k1, k2, p1, p2[, k3]; more only if zero)
    R, T                3x3, 3x1: x_right = R x_left + T, i.e. T_right_left (T read as metres)
    R1, R2, P1, P2, Q   optional: OpenCV's rectification; not needed to build the rig
    image size          image_width + image_height, width + height, or image_size, imageSize or
                        cameraResolution = [W, H]; when absent the caller passes ``size``

A rig whose cameras have no distortion, ``R = I``, ``T = (-B, 0, 0)`` and the same ``K`` (the
right ``cx`` may differ by the disparity offset) is read as a rectified rig.

ROS camera_info pair
--------------------
One ``camera_calibration_parsers`` YAML per camera (``image_width``, ``image_height``,
``camera_name``, ``camera_matrix`` K, ``distortion_model``, ``distortion_coefficients`` D,
``rectification_matrix`` R, ``projection_matrix`` P), or two ``sensor_msgs/CameraInfo``
messages. With ``Tx = P_right[0, 3] / P_right[0, 0]`` (``-B``):

- rectified images (the caller says so, or on both sides ``R = I``, ``D = 0`` and
  ``K = P[:, :3]``): the rig of the two ``P``, i.e. ``StereoRig.from_rectified(P[0, 0], P[0, 2],
  P[1, 2], B, size, doffs=P_right[0, 2] - P_left[0, 2])`` with ``B = -Tx``;
- otherwise the raw rig: each camera's ``K``, ``D`` and ``T_right_left = [R_r^T R_l | R_r^T
  (Tx, 0, 0)]``, because ``R_l`` and ``R_r`` rotate each camera into the common rectified
  orientation and the rectified right camera sits at ``(-Tx, 0, 0)`` in the rectified left frame:
  ``x_r = R_r^T (R_l x_l + (Tx, 0, 0))``.

Writing a raw rig as a ROS pair needs ``R`` and ``P``: a given rectification
(:func:`stereoslam.camera.rectify.rectify_stereo`'s result), else ``cv2.stereoRectify`` with
``CALIB_ZERO_DISPARITY`` and ``alpha = 0``, as ROS ``camera_calibration`` does.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from stereoslam._validate import check_output_file, writing
from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import DatasetError, InputError
from stereoslam.io._text import (
    MAX_CONFIG_BYTES,
    MAX_MAGNITUDE,
    check_yaml_tags,
    describe,
    integer_value,
    one_line,
    read_text,
    yaml_loader,
)

OPENCV_FIELDS = ("M1", "D1", "M2", "D2", "R", "T")
#: Baselines above this (metres) are almost surely millimetres or board squares.
_MAX_PLAUSIBLE_BASELINE_M = 5.0
_TOL = 1e-9
#: Image sides above this are no camera's (and OpenCV's remap maps stop at 32767).
MAX_IMAGE_SIDE = 32767
#: A calibration matrix or distortion vector holds a few numbers; more is no calibration (and a
#: YAML alias bomb would otherwise expand to millions).
_MAX_MATRIX_VALUES = 1024
_OPENCV_TAGS = ("!!opencv-matrix", "!opencv-matrix", "!!opencv-nd-matrix", "!opencv-nd-matrix")


# ----------------------------------------------------------------------------- reading fields

def _cv2_reason(exc) -> str:
    # cv2.FileStorage reports parse errors as a SystemError whose cause is the cv2.error, and
    # puts a parse error's "FILE(LINE): what" where other errors have the function name
    err = exc if hasattr(exc, "err") else exc.__cause__
    where = re.search(r"\((\d+)\): (.*)", str(getattr(err, "func", "")))
    if where:
        return one_line(f"line {where.group(1)}: {where.group(2)}")
    return one_line(getattr(err, "err", None) or err or exc)


def _node_value(node):
    """A ``cv2.FileNode`` as Python: maps (``opencv-matrix`` nodes too, as ``rows/cols/dt/data``,
    so that :func:`matrix_field` checks the size before anything is allocated) as dicts,
    sequences as lists."""
    if node.isMap():
        return {k: _node_value(node.getNode(k)) for k in node.keys()}
    if node.isSeq():
        return [_node_value(node.at(i)) for i in range(node.size())]
    if node.isInt():
        return int(node.real())
    if node.isReal():
        return float(node.real())
    if node.isString():
        return node.string()
    return None


def _load_filestorage(p: Path) -> dict:
    import cv2

    try:
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:
        raise DatasetError(f"{p}: not a readable YAML, XML or JSON rig file ({_cv2_reason(exc)})") from exc
    try:
        if not fs.isOpened():
            raise DatasetError(f"{p}: not a readable YAML, XML or JSON rig file")
        root = fs.root()
        if not root.isMap():
            raise DatasetError(f"{p}: not a rig file: expected named calibration fields")
        return {k: _node_value(root.getNode(k)) for k in root.keys()}
    except (cv2.error, SystemError) as exc:
        raise DatasetError(f"{p}: unreadable OpenCV FileStorage node ({_cv2_reason(exc)})") from exc
    except RecursionError:
        raise DatasetError(f"{p}: nested too deeply to be a rig file") from None
    finally:
        fs.release()


def load_fields(path) -> dict:
    """The top-level fields of a calibration file, whichever tool wrote it.

    OpenCV FileStorage files (``%YAML:1.0`` header, XML) are read with ``cv2.FileStorage``,
    other YAML and JSON with PyYAML (``cv2.FileStorage`` rejects the block lists that ROS's
    YAML writer produces); a YAML file PyYAML cannot read (OpenCV YAML without its header) is
    tried with ``cv2.FileStorage``.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    dict
        Field name to value: ``opencv-matrix`` nodes as float arrays, ROS ``rows/cols/data``
        matrices as dicts (see :func:`matrix_field`), numbers, strings, lists.

    Raises
    ------
    DatasetError
        Missing, empty, binary, non-UTF-8 or huge file, a YAML tag other than OpenCV's (named,
        with its line), nesting too deep, or a file neither reader can parse (the message names it).
    """
    import yaml

    p = Path(path)
    text = read_text(p, "rig file (YAML, XML or JSON)", max_bytes=MAX_CONFIG_BYTES)
    if not text.strip():
        raise DatasetError(f"{p} is empty; expected a rig file (YAML, XML or JSON)")
    if not text.lstrip().startswith("<"):
        check_yaml_tags(text, p, allowed=_OPENCV_TAGS)
    if not text.lstrip().startswith(("%YAML:", "<")):
        try:
            doc = yaml.load(text, Loader=yaml_loader())  # noqa: S506 - a safe loader
        except yaml.YAMLError:
            doc = None  # OpenCV YAML without its header, or not YAML: cv2 decides
        except RecursionError:
            raise DatasetError(f"{p}: nested too deeply to be a rig file") from None
        if isinstance(doc, dict):
            return doc
        if doc is not None:
            raise DatasetError(f"{p}: not a rig file: expected named calibration fields; got a {type(doc).__name__}")
    return _load_filestorage(p)


def matrix_field(doc: dict, key: str, where, shape: tuple | None = None) -> np.ndarray:
    """A matrix field as float64, from an ``opencv-matrix`` node or a ``rows/cols/data`` map.

    Parameters
    ----------
    doc : dict
        Fields from :func:`load_fields`.
    key : str
        Field name.
    where : str or Path
        File (or message) named in errors.
    shape : tuple of int, optional
        Required shape; the values are reshaped to it (a 3x1 ``T`` reads as ``(3,)``).

    Returns
    -------
    ndarray of float64
        ``shape`` when given, else the stored ``(rows, cols)`` (or flat without them).

    Raises
    ------
    DatasetError
        Missing field, a map without ``data``, values that are not finite numbers, too many
        values, ``rows``/``cols`` that are not positive integers or the wrong number of values.
    """
    if key not in doc:
        raise DatasetError(f"{where}: missing field {key}")
    value = doc[key]
    rows = cols = None
    if isinstance(value, dict):
        if "data" not in value:
            raise DatasetError(f"{where}: {key} is a map without 'data'; expected a matrix (rows, cols, data)")
        rows, cols, value = value.get("rows"), value.get("cols"), value["data"]
        if rows is not None or cols is not None:
            rows = integer_value(rows, where, f"{key}.rows", lo=1, hi=_MAX_MATRIX_VALUES)
            cols = integer_value(cols, where, f"{key}.cols", lo=1, hi=_MAX_MATRIX_VALUES)
    _check_numbers(value, where, key)
    try:
        m = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"{where}: {key} must be a matrix of numbers; got {describe(value)}") from exc
    if m.ndim == 0:
        raise DatasetError(f"{where}: {key} must be a matrix; got the number {m}")
    if not np.all(np.isfinite(m)):
        raise DatasetError(f"{where}: {key} holds NaN or infinite values; expected finite numbers")
    if np.any(np.abs(m) > MAX_MAGNITUDE):
        raise DatasetError(f"{where}: {key} holds values beyond +-{MAX_MAGNITUDE:g}; no calibration does")
    if rows is not None:
        if m.size != rows * cols:
            raise DatasetError(f"{where}: {key} says {rows}x{cols} but holds {m.size} values")
        m = m.reshape(rows, cols)
    if shape is not None:
        if m.size != int(np.prod(shape)):
            raise DatasetError(f"{where}: {key} must have {int(np.prod(shape))} values; got {m.size}")
        m = m.reshape(shape)
    return m


def _check_numbers(value, where, key: str) -> None:
    """Every leaf of ``value`` (nested lists) is a number and there are few: checked before numpy
    sees it, so that neither a string nor a YAML alias bomb of millions of values (or a list that
    holds itself, ``&a [*a]``) gets converted. Lists count as values too."""
    todo, n = [value], 0
    while todo:
        v = todo.pop()
        n += 1
        if n > _MAX_MATRIX_VALUES:
            raise DatasetError(f"{where}: {key} holds more than {_MAX_MATRIX_VALUES} values; "
                               "expected a calibration matrix")
        if isinstance(v, list | tuple):
            todo.extend(v)
        elif not isinstance(v, int | float) or isinstance(v, bool):
            raise DatasetError(f"{where}: {key} must be a matrix of numbers; got {describe(v)} in it")


def image_size_fields(doc: dict, width: str, height: str, where) -> tuple[int, int]:
    """``(width, height)`` from two integer fields of a calibration file.

    Parameters
    ----------
    doc : dict
        Fields from :func:`load_fields`.
    width, height : str
        The two field names.
    where : str or Path
        Named in errors.

    Returns
    -------
    (int, int)

    Raises
    ------
    DatasetError
        A value that is not an integer in ``[1, MAX_IMAGE_SIDE]`` (named with what came).
    """
    return (integer_value(doc[width], where, width, lo=1, hi=MAX_IMAGE_SIDE),
            integer_value(doc[height], where, height, lo=1, hi=MAX_IMAGE_SIDE))


def calibrated_camera(K, dist, size, where, distortion_model: str = "plumb_bob") -> Camera:
    """A :class:`Camera` from calibration values as files and messages store them.

    Parameters
    ----------
    K : (3, 3) or (9,) array_like
        Intrinsics in pixels.
    dist : array_like
        Distortion ``k1, k2, p1, p2[, k3, k4, k5, k6, ...]`` (OpenCV's order); fewer than 5 are
        zero-padded (an empty list is no distortion), more are allowed only when zero.
    size : (int, int)
        Image ``(width, height)``.
    where : str or Path
        File or topic named in errors.
    distortion_model : str
        ROS ``distortion_model``: ``plumb_bob`` and ``rational_polynomial`` are read (the
        latter's k4..k6 must be zero); ``equidistant`` (fisheye) is refused.

    Returns
    -------
    Camera

    Raises
    ------
    DatasetError
        An unsupported distortion model, non-zero coefficients beyond k3, or invalid intrinsics
        (e.g. the all-zero ``K`` of an uncalibrated camera).
    """
    if distortion_model and distortion_model.lower() in ("equidistant", "fisheye", "kannala_brandt"):
        raise DatasetError(f"{where}: distortion model {distortion_model!r} (fisheye) is not supported; "
                           "stereoslam models plumb_bob (k1, k2, p1, p2, k3)")
    d = np.asarray(dist, dtype=np.float64).ravel()
    if d.size > 5 and np.any(d[5:] != 0):
        raise DatasetError(f"{where}: {d.size} distortion coefficients with k4.. not zero; stereoslam "
                           "models plumb_bob (k1, k2, p1, p2, k3) only")
    d = np.pad(d, (0, max(0, 5 - d.size)))[:5]
    try:
        return Camera(K=np.asarray(K, dtype=np.float64).reshape(3, 3), dist=d,
                      size=(int(size[0]), int(size[1])))
    except (InputError, ValueError) as exc:
        raise DatasetError(f"{where}: invalid camera calibration: {exc}") from exc


def _identity(R) -> bool:
    return bool(np.allclose(R, np.eye(3), rtol=0, atol=_TOL))


def _build_rig(left: Camera, right: Camera, T: np.ndarray, rectified: bool, where) -> StereoRig:
    try:
        return StereoRig(left, right, T, rectified=rectified)
    except InputError as exc:
        raise DatasetError(f"{where}: invalid stereo rig: {exc}") from exc


# ----------------------------------------------------------------------------- OpenCV

def _image_size(doc: dict, where, size) -> tuple[int, int]:
    wh = None
    for wk, hk in (("image_width", "image_height"), ("width", "height")):
        if wk in doc and hk in doc:
            wh = image_size_fields(doc, wk, hk, where)
            break
    else:
        for key in ("image_size", "imageSize", "cameraResolution"):
            if key in doc:
                found = matrix_field(doc, key, where, (2,)).tolist()
                wh = image_size_fields({"width": found[0], "height": found[1]}, "width", "height", f"{where}: {key}")
                break
    if wh is None:
        if size is None:
            raise DatasetError(
                f"{where}: no image size (image_width and image_height, or image_size: [W, H]); "
                "add it to the file or pass size=(W, H) to read_rig"
            )
        return int(size[0]), int(size[1])
    if size is not None and tuple(int(s) for s in size) != wh:
        raise DatasetError(f"{where}: the file says {wh[0]}x{wh[1]} but size={tuple(size)} was passed")
    return wh


def rig_from_opencv_fields(doc: dict, where, *, size=None, rectified: bool | None = None) -> StereoRig:
    """The rig of an OpenCV stereo calibration's fields (module docstring).

    Parameters
    ----------
    doc : dict
        Fields from :func:`load_fields` (several files merged are fine).
    where : str or Path
        Named in errors.
    size : (int, int), optional
        Image ``(width, height)`` when the file has none.
    rectified : bool, optional
        Force the rectified flag; None: rectified when the geometry is (module docstring).

    Returns
    -------
    StereoRig

    Raises
    ------
    DatasetError
        Missing fields (all listed), no image size, or an invalid calibration.
    """
    missing = [k for k in OPENCV_FIELDS if k not in doc]
    if missing:
        raise DatasetError(f"{where}: OpenCV stereo calibration is missing fields {', '.join(missing)}")
    wh = _image_size(doc, where, size)
    left = calibrated_camera(matrix_field(doc, "M1", where, (3, 3)), matrix_field(doc, "D1", where), wh, where)
    right = calibrated_camera(matrix_field(doc, "M2", where, (3, 3)), matrix_field(doc, "D2", where), wh, where)
    T = np.eye(4)
    T[:3, :3] = matrix_field(doc, "R", where, (3, 3))
    T[:3, 3] = matrix_field(doc, "T", where, (3,))
    baseline = float(np.linalg.norm(T[:3, 3]))
    if baseline > _MAX_PLAUSIBLE_BASELINE_M:
        warnings.warn(f"{where}: the baseline |T| is {baseline:.4g}, read as metres; OpenCV's T is in the "
                      "calibration board's unit (divide millimetres by 1000)", stacklevel=2)
    if rectified is None:
        K_r = right.K.copy()
        K_r[0, 2] = left.K[0, 2]  # the disparity offset may move the right principal point
        rectified = (not left.has_distortion and not right.has_distortion and _identity(T[:3, :3])
                     and np.allclose(T[1:3, 3], 0, rtol=0, atol=_TOL * baseline) and T[0, 3] < 0
                     and np.allclose(K_r, left.K, rtol=_TOL, atol=0))
    return _build_rig(left, right, T, bool(rectified), where)


def read_opencv_rig(path, *, size=None, rectified: bool | None = None) -> StereoRig:
    """Read an OpenCV stereo calibration (``M1, D1, M2, D2, R, T``; module docstring).

    Parameters
    ----------
    path : str or Path
        ``cv2.FileStorage`` YAML, XML or JSON file.
    size : (int, int), optional
        Image ``(width, height)`` when the file has none.
    rectified : bool, optional
        Force the rectified flag (default: from the geometry).

    Returns
    -------
    StereoRig
        ``T_right_left`` from ``R`` and ``T``.

    Raises
    ------
    DatasetError
        Unreadable file, missing fields, no image size or an invalid calibration.
    """
    return rig_from_opencv_fields(load_fields(path), path, size=size, rectified=rectified)


def _writable_filestorage(path):
    """``(Path, cv2.FileStorage)`` for writing; the format follows the suffix (YAML by default)."""
    import cv2

    p = check_output_file(path, "rig file")  # OpenCV would log its own failure to stderr
    fmt = {".xml": cv2.FILE_STORAGE_FORMAT_XML, ".json": cv2.FILE_STORAGE_FORMAT_JSON}.get(
        p.suffix.lower(), cv2.FILE_STORAGE_FORMAT_YAML)
    with writing(p):
        p.parent.mkdir(parents=True, exist_ok=True)
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE | fmt)
        if not fs.isOpened():
            raise OSError(None, "OpenCV could not open it for writing")
    return p, fs


def _check_rig(rig) -> None:
    if not isinstance(rig, StereoRig):
        raise InputError(f"expected a StereoRig; got {type(rig).__name__}")


def rectification_matrices(rig: StereoRig, rectification=None) -> dict:
    """OpenCV's ``R1, R2, P1, P2, Q`` of a rig.

    Parameters
    ----------
    rig : StereoRig
    rectification : object with ``R1, R2, P1, P2, Q``, optional
        E.g. :func:`stereoslam.camera.rectify.rectify_stereo`'s result. Default: the identity
        for a rectified rig, else ``cv2.stereoRectify`` (``CALIB_ZERO_DISPARITY``, ``alpha=0``).

    Returns
    -------
    dict
        ``R1, R2`` (3, 3) rotations of each camera into the rectified orientation; ``P1 = [K'|0]``,
        ``P2 = [K'_2 | (-f B, 0, 0)]`` (3, 4) in pixels; ``Q`` (4, 4) with
        ``[X Y Z W] = Q [u v d 1]``.

    Raises
    ------
    InputError
        ``rectification`` lacks a matrix or has one of the wrong shape.
    """
    _check_rig(rig)
    if rectification is not None:
        shapes = {"R1": (3, 3), "R2": (3, 3), "P1": (3, 4), "P2": (3, 4), "Q": (4, 4)}
        out = {k: np.asarray(getattr(rectification, k, np.zeros(0)), dtype=np.float64) for k in shapes}
        bad = [f"{k} {out[k].shape}" for k, s in shapes.items() if out[k].shape != s]
        if bad:
            raise InputError(f"rectification must carry R1, R2 (3x3), P1, P2 (3x4) and Q (4x4); got {', '.join(bad)}")
        return out
    if rig.rectified:
        f, B = rig.left.fx, rig.baseline
        return {"R1": np.eye(3), "R2": np.eye(3), "P1": np.hstack([rig.left.K, np.zeros((3, 1))]),
                "P2": np.hstack([rig.right.K, np.array([[-f * B], [0.0], [0.0]])]), "Q": rig.Q}
    import cv2

    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(
        rig.left.K, rig.left.dist, rig.right.K, rig.right.dist, rig.size, rig.T_right_left[:3, :3].copy(),
        rig.T_right_left[:3, 3].reshape(3, 1).copy(), flags=cv2.CALIB_ZERO_DISPARITY, alpha=0.0)
    return {"R1": R1, "R2": R2, "P1": P1, "P2": P2, "Q": Q}


def write_opencv_rig(path, rig: StereoRig, rectification=None) -> Path:
    """Write ``rig`` as an OpenCV stereo calibration (``M1, D1, M2, D2, R, T``).

    Parameters
    ----------
    path : str or Path
        Output file: ``.xml`` gives XML, ``.json`` JSON, anything else YAML; parent folders are
        created. ``image_width`` and ``image_height`` are written too.
    rig : StereoRig
    rectification : object with ``R1, R2, P1, P2, Q``, optional
        Also written (as :func:`rectification_matrices` gives them); a rectified rig always
        gets its own (identity ``R1, R2``), a raw rig none without this.

    Returns
    -------
    Path
        ``path``; :func:`read_opencv_rig` reads it back to an equal rig.

    Raises
    ------
    InputError
        ``rig`` is not a StereoRig, or a bad ``rectification``.
    """
    _check_rig(rig)
    rect = rectification_matrices(rig, rectification) if (rig.rectified or rectification is not None) else {}
    p, fs = _writable_filestorage(path)
    try:
        fs.write("image_width", int(rig.size[0]))
        fs.write("image_height", int(rig.size[1]))
        fs.write("M1", rig.left.K)
        fs.write("D1", rig.left.dist.reshape(1, 5))
        fs.write("M2", rig.right.K)
        fs.write("D2", rig.right.dist.reshape(1, 5))
        fs.write("R", rig.T_right_left[:3, :3].copy())
        fs.write("T", rig.T_right_left[:3, 3].reshape(3, 1).copy())
        for k, m in rect.items():
            fs.write(k, np.ascontiguousarray(m))
    finally:
        fs.release()
    return p


# ----------------------------------------------------------------------------- ROS camera_info

CAMERA_INFO_FIELDS = ("image_width", "image_height", "camera_matrix", "distortion_coefficients")


def camera_info_from_fields(doc: dict, where):
    """``(camera, R, P)`` of a ROS ``camera_info`` YAML's fields.

    Parameters
    ----------
    doc : dict
        Fields from :func:`load_fields`.
    where : str or Path
        Named in errors.

    Returns
    -------
    camera : Camera
    R : (3, 3) float64
        Rectification rotation (identity when absent).
    P : (3, 4) float64
        Projection matrix (``[K | 0]`` when absent).

    Raises
    ------
    DatasetError
        Missing fields (all listed) or matrices of the wrong size.
    """
    missing = [k for k in CAMERA_INFO_FIELDS if k not in doc]
    if missing:
        raise DatasetError(f"{where}: camera_info is missing fields {', '.join(missing)}")
    K = matrix_field(doc, "camera_matrix", where, (3, 3))
    model = doc.get("distortion_model") or "plumb_bob"
    if not isinstance(model, str):
        raise DatasetError(f"{where}: distortion_model must be a name such as 'plumb_bob'; got {describe(model)}")
    cam = calibrated_camera(K, matrix_field(doc, "distortion_coefficients", where),
                            image_size_fields(doc, "image_width", "image_height", where), where, model)
    R = matrix_field(doc, "rectification_matrix", where, (3, 3)) if "rectification_matrix" in doc else np.eye(3)
    P = (matrix_field(doc, "projection_matrix", where, (3, 4)) if "projection_matrix" in doc
         else np.hstack([K, np.zeros((3, 1))]))
    return cam, R, P


def read_camera_info(path):
    """Read a ROS ``camera_info`` YAML. Returns ``(camera, R (3,3), P (3,4))``.

    Parameters
    ----------
    path : str or Path
        YAML with ``image_width``, ``image_height``, ``camera_matrix`` and
        ``distortion_coefficients`` (fewer than 5 are zero-padded; more only when zero);
        ``rectification_matrix`` and ``projection_matrix`` are optional.

    Returns
    -------
    camera : Camera
    R : (3, 3) float64
        Rectification rotation (identity when absent).
    P : (3, 4) float64
        Projection matrix (``[K | 0]`` when absent).

    Raises
    ------
    DatasetError
        Missing file, invalid YAML, missing fields or a matrix with the wrong number of values.
    """
    return camera_info_from_fields(load_fields(path), path)


def write_camera_info(path, camera: Camera, R=None, P=None, name: str = "camera") -> Path:
    """Write a ROS ``camera_info`` YAML (plumb_bob distortion).

    Parameters
    ----------
    path : str or Path
        Output file; missing parent folders are created.
    camera : Camera
        Intrinsics ``K``, the 5 distortion coefficients and the image size.
    R : (3, 3) array_like, optional
        Rectification rotation; identity when None.
    P : (3, 4) array_like, optional
        Projection matrix (pixels; ``P[0, 3] = -f B`` for a rectified right camera);
        ``[K | 0]`` when None.
    name : str
        ``camera_name`` field.

    Returns
    -------
    Path
        The YAML file written, with the ROS ``camera_info`` keys (``image_width``, ``camera_matrix``,
        ``distortion_coefficients``, ``rectification_matrix``, ``projection_matrix``, ...).

    Raises
    ------
    InputError
        ``R`` is not 3x3 or ``P`` is not 3x4.
    """
    import yaml

    R = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
    P = np.hstack([camera.K, np.zeros((3, 1))]) if P is None else np.asarray(P, dtype=np.float64)
    if R.shape != (3, 3) or P.shape != (3, 4):
        raise InputError(f"R must be 3x3 and P 3x4; got {R.shape} and {P.shape}")
    doc = {
        "image_width": int(camera.width),
        "image_height": int(camera.height),
        "camera_name": name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": camera.K.ravel().tolist()},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": camera.dist.tolist()},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": R.ravel().tolist()},
        "projection_matrix": {"rows": 3, "cols": 4, "data": P.ravel().tolist()},
    }
    p = Path(path)
    text = yaml.safe_dump(doc, sort_keys=False)
    with writing(p):
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return p


def rig_from_camera_info(left, right, *, rectified: bool | None = None, where="camera_info") -> StereoRig:
    """The stereo rig of a left and a right ``camera_info`` (module docstring).

    Parameters
    ----------
    left, right : (Camera, (3, 3) R, (3, 4) P)
        As :func:`read_camera_info` returns them (or built from ``sensor_msgs/CameraInfo``).
    rectified : bool, optional
        True: the images are rectified (``image_rect`` topics), so the rig is that of the two
        ``P``; False: the raw rig; None: rectified when ``R = I``, ``D = 0`` and ``K = P[:, :3]``
        on both sides.
    where : str
        Files or topics named in errors.

    Returns
    -------
    StereoRig
        Rectified (from ``P``) or raw (``K``, ``D``, ``T_right_left`` from ``R`` and ``P``).

    Raises
    ------
    DatasetError
        Different image sizes, a left ``P`` with ``P[0, 3] != 0`` or a right one with
        ``P[0, 3] >= 0`` (swapped cameras, or not a stereo pair), a vertical rig, or an invalid
        calibration.
    """
    (cl, Rl, Pl), (cr, Rr, Pr) = left, right
    if cl.size != cr.size:
        raise DatasetError(f"{where}: the left camera is {cl.size[0]}x{cl.size[1]}, the right "
                           f"{cr.size[0]}x{cr.size[1]}; a stereo pair needs one size")
    if abs(Pl[0, 3]) > _TOL * Pl[0, 0]:
        raise DatasetError(f"{where}: the left camera's P[0, 3] is {Pl[0, 3]:g}, not 0; give the left "
                           "camera first (the right one has P[0, 3] = -f B)")
    if Pl[0, 0] < 1 or Pr[0, 0] < 1:
        raise DatasetError(f"{where}: P[0, 0] (the focal length) must be >= 1 pixel; got {Pl[0, 0]:g} and "
                           f"{Pr[0, 0]:g}")
    if Pr[0, 3] >= 0 or abs(Pr[1, 3]) > _TOL * Pr[1, 1]:
        raise DatasetError(f"{where}: the right camera's P[0, 3] must be -f B < 0 and P[1, 3] 0 "
                           f"(a horizontal pair, left first); got {Pr[0, 3]:g} and {Pr[1, 3]:g}")
    Tx = Pr[0, 3] / Pr[0, 0]
    if rectified is None:
        rectified = all(_identity(R) and not c.has_distortion and np.allclose(c.K, P[:, :3], rtol=_TOL, atol=0)
                        for c, R, P in ((cl, Rl, Pl), (cr, Rr, Pr)))
    T = np.eye(4)
    if rectified:
        T[0, 3] = Tx
        left_cam = calibrated_camera(Pl[:, :3], (), cl.size, where)
        right_cam = calibrated_camera(Pr[:, :3], (), cr.size, where)
        return _build_rig(left_cam, right_cam, T, True, where)
    T[:3, :3] = Rr.T @ Rl
    T[:3, 3] = Rr.T @ np.array([Tx, 0.0, 0.0])
    return _build_rig(cl, cr, T, False, where)


def ros_pair_paths(path) -> tuple[Path, Path]:
    """``(left.yaml, right.yaml)`` of a folder, or the two files of ``"LEFT.yaml,RIGHT.yaml"``.

    Parameters
    ----------
    path : str or Path
        A folder holding ``left.yaml`` and ``right.yaml`` (or ``.yml``), or two files joined by
        a comma, left first.

    Returns
    -------
    (Path, Path)

    Raises
    ------
    DatasetError
        A folder without both files, or not two comma-separated names.
    """
    p = Path(path)
    if p.is_dir():
        for ext in (".yaml", ".yml"):
            pair = (p / f"left{ext}", p / f"right{ext}")
            if all(f.is_file() for f in pair):
                return pair
        raise DatasetError(f"{p} is a folder without left.yaml and right.yaml (a ROS camera_info pair)")
    parts = [s.strip() for s in str(path).split(",")]
    if len(parts) != 2 or not all(parts):
        raise DatasetError(f"a ROS camera_info pair is LEFT.yaml,RIGHT.yaml or a folder; got {str(path)!r}")
    return Path(parts[0]), Path(parts[1])


def read_ros_rig(path, *, rectified: bool | None = None) -> StereoRig:
    """Read a ROS ``camera_info`` pair as a stereo rig (module docstring).

    Parameters
    ----------
    path : str or Path
        ``"LEFT.yaml,RIGHT.yaml"`` or a folder holding ``left.yaml`` and ``right.yaml``.
    rectified : bool, optional
        As for :func:`rig_from_camera_info`.

    Returns
    -------
    StereoRig

    Raises
    ------
    DatasetError
        Missing or invalid files, or an inconsistent pair.
    """
    lp, rp = ros_pair_paths(path)
    return rig_from_camera_info(read_camera_info(lp), read_camera_info(rp), rectified=rectified,
                                where=f"{lp}, {rp}")


def write_ros_rig(folder, rig: StereoRig, rectification=None) -> Path:
    """Write ``rig`` as ``left.yaml`` and ``right.yaml`` ROS ``camera_info`` files.

    Parameters
    ----------
    folder : str or Path
        Output folder, created if needed.
    rig : StereoRig
    rectification : object with ``R1, R2, P1, P2, Q``, optional
        The ``R`` and ``P`` of each file; default as in :func:`rectification_matrices`. Its
        images must have the rig's size (camera_info holds one size).

    Returns
    -------
    Path
        ``folder``; :func:`read_ros_rig` reads it back to an equal rig (``T_right_left`` to
        rounding).

    Raises
    ------
    InputError
        ``rig`` is not a StereoRig, or a bad ``rectification``.
    """
    m = rectification_matrices(rig, rectification)
    rect_size = tuple(getattr(rectification, "size", rig.size))
    if rect_size != tuple(rig.size):
        raise InputError(f"camera_info holds one image size; the rectification is {rect_size}, the rig {rig.size}")
    out = Path(folder)
    write_camera_info(out / "left.yaml", rig.left, m["R1"], m["P1"], name="left")
    write_camera_info(out / "right.yaml", rig.right, m["R2"], m["P2"], name="right")
    return out

"""Rig files: OpenCV FileStorage YAML (``cv2.FileStorage`` reads them back) and ROS ``camera_info``.

FileStorage layout (all matrices ``opencv-matrix`` nodes, float64)::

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

_REQUIRED = ("image_width", "image_height", "K1", "D1", "K2", "D2", "R", "T")


def write_rig(path, rig: StereoRig) -> Path:
    """Write ``rig`` as OpenCV FileStorage YAML.

    Parameters
    ----------
    path : str or Path
        Output file; missing parent folders are created.
    rig : StereoRig
        Intrinsics, distortion and ``T_right_left`` (stored as ``R``, ``T`` in metres); a
        rectified rig also gets ``f``, ``cx``, ``cy``, ``baseline`` and ``Q``.

    Returns
    -------
    Path
        ``path`` (the layout of the module docstring).

    Raises
    ------
    InputError
        ``rig`` is not a :class:`~stereoslam.camera.model.StereoRig`.
    """
    import cv2

    if not isinstance(rig, StereoRig):
        raise InputError(f"write_rig expects a StereoRig; got {type(rig).__name__}")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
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


def read_rig(path) -> StereoRig:
    """Read a rig written by :func:`write_rig` (or any FileStorage file with the same keys).

    Parameters
    ----------
    path : str or Path
        OpenCV FileStorage YAML with ``image_width``, ``image_height``, ``K1``, ``D1``, ``K2``,
        ``D2``, ``R``, ``T`` and optionally ``rectified`` (the derived keys are not read).

    Returns
    -------
    StereoRig
        Both cameras at ``(image_width, image_height)``, ``T_right_left`` from ``R`` and ``T``.

    Raises
    ------
    DatasetError
        Missing file, or missing/malformed fields (the message lists them).
    """
    import cv2

    p = Path(path)
    if not p.is_file():
        raise DatasetError(f"rig file not found: {p}")
    try:
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    except cv2.error as exc:
        raise DatasetError(f"{p}: not a readable OpenCV FileStorage YAML file ({exc.err})") from exc
    try:
        if not fs.isOpened():
            raise DatasetError(f"{p}: not a readable OpenCV FileStorage YAML file")
        missing = [k for k in _REQUIRED if fs.getNode(k).empty()]
        if missing:
            raise DatasetError(f"{p}: rig file is missing fields {', '.join(missing)}")
        w = int(fs.getNode("image_width").real())
        h = int(fs.getNode("image_height").real())
        mats = {k: fs.getNode(k).mat() for k in ("K1", "D1", "K2", "D2", "R", "T")}
        bad = [k for k, m in mats.items() if m is None]
        if bad:
            raise DatasetError(f"{p}: fields {', '.join(bad)} must be opencv-matrix nodes")
        rect_node = fs.getNode("rectified")
        rectified = bool(int(rect_node.real())) if not rect_node.empty() else False
    finally:
        fs.release()
    T = np.eye(4)
    try:
        T[:3, :3] = np.asarray(mats["R"], dtype=np.float64).reshape(3, 3)
        T[:3, 3] = np.asarray(mats["T"], dtype=np.float64).reshape(3)
        left = Camera(K=np.asarray(mats["K1"], np.float64).reshape(3, 3), dist=mats["D1"].ravel(), size=(w, h))
        right = Camera(K=np.asarray(mats["K2"], np.float64).reshape(3, 3), dist=mats["D2"].ravel(), size=(w, h))
        return StereoRig(left=left, right=right, T_right_left=T, rectified=rectified)
    except (ValueError, InputError) as exc:
        raise DatasetError(f"{p}: invalid rig: {exc}") from exc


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
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def read_camera_info(path):
    """Read a ROS ``camera_info`` YAML. Returns ``(camera, R (3,3), P (3,4))``.

    Parameters
    ----------
    path : str or Path
        YAML with ``image_width``, ``image_height``, ``camera_matrix`` and
        ``distortion_coefficients`` (fewer than 5 are zero-padded, more are cut);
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
    import yaml

    p = Path(path)
    if not p.is_file():
        raise DatasetError(f"camera_info file not found: {p}")
    try:
        doc = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise DatasetError(f"{p}: not valid YAML ({exc})") from exc
    need = ("image_width", "image_height", "camera_matrix", "distortion_coefficients")
    missing = [k for k in need if not isinstance(doc, dict) or k not in doc]
    if missing:
        raise DatasetError(f"{p}: camera_info is missing fields {', '.join(missing)}")

    def mat(key, shape, default):
        if key not in doc:
            return default
        data = np.asarray(doc[key]["data"], dtype=np.float64)
        if data.size != int(np.prod(shape)):
            raise DatasetError(f"{p}: {key} must have {int(np.prod(shape))} values; got {data.size}")
        return data.reshape(shape)

    K = mat("camera_matrix", (3, 3), None)
    dist = np.asarray(doc["distortion_coefficients"]["data"], dtype=np.float64)
    if dist.size < 5:
        dist = np.pad(dist, (0, 5 - dist.size))
    cam = Camera(K=K, dist=dist[:5], size=(int(doc["image_width"]), int(doc["image_height"])))
    R = mat("rectification_matrix", (3, 3), np.eye(3))
    P = mat("projection_matrix", (3, 4), np.hstack([K, np.zeros((3, 1))]))
    return cam, R, P

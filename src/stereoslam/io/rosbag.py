"""ROS 1 and ROS 2 bags with two image topics, through ``rosbags`` (extra ``ros``).

Spec: ``rosbag:PATH?left=TOPIC&right=TOPIC&left_info=TOPIC&right_info=TOPIC&rectified=0|1&max_skew_ms=5``.

- Images: ``sensor_msgs/Image`` (mono8, mono16, rgb8, bgr8, rgba8, bgra8) or
  ``sensor_msgs/CompressedImage`` (JPEG or PNG, decoded with ``cv2.imdecode``; colour comes out
  RGB, grey stays grey). Without ``left``/``right`` the bag must hold exactly two image topics;
  the one whose name sorts first (``left``, ``cam0``, ``image_0`` ...) is taken as left.
- Calibration: the first ``sensor_msgs/CameraInfo`` of ``left_info``/``right_info``, by default
  the ``camera_info`` topic beside each image topic (``/cam0/image_raw[/compressed]`` ->
  ``/cam0/camera_info``), gives the source's rig as for a ROS camera_info pair
  (:func:`stereoslam.io.rig_formats.rig_from_camera_info`): rectified (from the ``P`` matrices)
  when the images are (``image_rect*`` topics, ``rectified=1``, or ``R = I`` and ``D = 0``), else
  the raw rig (``rig.rectified`` False: rectify before stereo). No camera_info: ``rig`` is None.
- Messages are paired by header stamp; a left image without a right one within ``max_skew_ms``
  is dropped and counted in ``source.unpaired``.
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import parse_qsl

import numpy as np

from stereoslam._validate import check_float
from stereoslam.errors import ConfigError, DatasetError, require_extra
from stereoslam.io.rig_formats import calibrated_camera, rig_from_camera_info
from stereoslam.io.sources import FrameSource
from stereoslam.types import StereoPair

_KEYS = ("left", "right", "left_info", "right_info", "rectified", "max_skew_ms")
_RAW_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/Image")
_COMPRESSED_TYPES = ("sensor_msgs/msg/CompressedImage", "sensor_msgs/CompressedImage")
_IMAGE_TYPES = _RAW_TYPES + _COMPRESSED_TYPES
_INFO_TYPES = ("sensor_msgs/msg/CameraInfo", "sensor_msgs/CameraInfo")


def image_from_msg(msg) -> np.ndarray:
    """A ``sensor_msgs/Image`` as ``(H, W)`` or ``(H, W, 3)`` RGB uint8."""
    enc = msg.encoding.lower()
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    buf = np.frombuffer(bytes(msg.data), np.uint8)
    ch = {"mono8": 1, "8uc1": 1, "rgb8": 3, "bgr8": 3, "8uc3": 3, "rgba8": 4, "bgra8": 4, "mono16": 2}.get(enc)
    if ch is None:
        raise DatasetError(
            f"image encoding {msg.encoding!r} is not supported (mono8, mono16, rgb8, bgr8, rgba8, bgra8)"
        )
    if buf.size < h * step:
        raise DatasetError(f"image message is truncated: {buf.size} bytes for {h} rows of {step}")
    rows = buf[: h * step].reshape(h, step)
    if enc == "mono16":
        big = bool(getattr(msg, "is_bigendian", 0))
        img = rows[:, : 2 * w].view(">u2" if big else "<u2").reshape(h, w)
        return (img >> 8).astype(np.uint8)
    img = rows[:, : w * ch].reshape(h, w, ch) if ch > 1 else rows[:, :w]
    if enc in ("bgr8", "bgra8"):
        img = img[:, :, 2::-1]
    elif ch == 4:
        img = img[:, :, :3]
    return np.ascontiguousarray(img)


def image_from_compressed(msg) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` (JPEG or PNG) as ``(H, W)`` grey or ``(H, W, 3)`` RGB uint8.

    Parameters
    ----------
    msg : sensor_msgs/CompressedImage
        ``format`` (e.g. ``"bgr8; jpeg compressed bgr8"``, ``"png"``) and ``data`` bytes.

    Returns
    -------
    ndarray of uint8
        Grey images stay grey; colour is turned into RGB (the codec's BGR, unless ``format``
        says the payload was ``rgb8``); 16-bit PNGs keep their high byte; alpha is dropped.

    Raises
    ------
    DatasetError
        Data that ``cv2.imdecode`` cannot decode.
    """
    import cv2

    buf = np.frombuffer(bytes(msg.data), np.uint8)
    img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
    if img is None:
        raise DatasetError(f"compressed image (format {msg.format!r}, {buf.size} bytes) is not a decodable "
                           "JPEG or PNG")
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    elif img.ndim == 3:
        payload_rgb = "compressed rgb" in str(msg.format).lower()
        img = img[:, :, :3] if payload_rgb else cv2.cvtColor(img[:, :, :3], cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(img)


def _msg_field(msg, name: str):
    # ROS 2 spells CameraInfo's matrices k, d, r, p; ROS 1 K, D, R, P
    value = getattr(msg, name, None)
    return getattr(msg, name.upper()) if value is None else value


def camera_info_from_msg(msg, where: str):
    """``(camera, R, P)`` of a ``sensor_msgs/CameraInfo`` message (ROS 1 or ROS 2).

    Parameters
    ----------
    msg : sensor_msgs/CameraInfo
    where : str
        Topic named in errors.

    Returns
    -------
    camera : Camera
    R : (3, 3) float64
    P : (3, 4) float64

    Raises
    ------
    DatasetError
        An uncalibrated camera (all-zero ``K``), a fisheye model, or non-zero k4.. coefficients.
    """
    cam = calibrated_camera(_msg_field(msg, "k"), _msg_field(msg, "d"), (msg.width, msg.height), where,
                            str(msg.distortion_model))
    R = np.asarray(_msg_field(msg, "r"), np.float64).reshape(3, 3)
    P = np.asarray(_msg_field(msg, "p"), np.float64).reshape(3, 4)
    return cam, R, P


def _image_name(topic: str) -> list[str]:
    """``topic`` split at ``/``, without image_transport's ``compressed`` suffix."""
    parts = topic.rstrip("/").split("/")
    return parts[:-1] if parts[-1] == "compressed" else parts


def _info_topic(image_topic: str) -> str:
    return "/".join(_image_name(image_topic)[:-1] + ["camera_info"])


def _topic_list(types: dict) -> str:
    return ", ".join(f"{t} ({ty})" for t, ty in sorted(types.items())) or "none"


class RosbagSource(FrameSource):
    """Stereo pairs from a ROS 1 (``.bag``) or ROS 2 (folder with ``metadata.yaml``) bag."""

    def __init__(self, spec: str):
        require_extra("rosbags", "ros")
        body = spec.split(":", 1)[1]
        path, _, query = body.partition("?")
        opts = dict(parse_qsl(query))
        bad = [k for k in opts if k not in _KEYS]
        if bad:
            raise ConfigError(f"unknown rosbag option {bad[0]!r}; allowed: {', '.join(_KEYS)}")
        self.path = Path(path)
        if not self.path.exists():
            raise DatasetError(f"bag not found: {self.path}")
        raw = opts.get("max_skew_ms", 5.0)
        try:
            skew_ms = float(raw)
        except ValueError as exc:
            raise ConfigError(f"rosbag option max_skew_ms must be a number; got {raw!r}") from exc
        self.max_skew_ns = int(check_float("rosbag option max_skew_ms", skew_ms, 0.0) * 1e6)
        self.name = f"rosbag:{self.path}"
        self.unpaired = 0
        from rosbags.highlevel import AnyReader

        with AnyReader([self.path]) as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
        images = {t: ty for t, ty in types.items() if ty in _IMAGE_TYPES}
        if "left" in opts and "right" in opts:
            self.left_topic, self.right_topic = opts["left"], opts["right"]
            for t in (self.left_topic, self.right_topic):
                if t not in images:
                    raise DatasetError(f"{self.path}: no image topic {t!r}; the bag's topics: {_topic_list(types)}")
        elif len(images) == 2:
            self.left_topic, self.right_topic = sorted(images)
        else:
            raise ConfigError(
                f"{self.path} has {len(images)} image topics (sensor_msgs Image or CompressedImage); name "
                f"two: rosbag:PATH?left=TOPIC&right=TOPIC. The bag's topics: {_topic_list(types)}"
            )
        self._compressed = {t: images[t] in _COMPRESSED_TYPES for t in (self.left_topic, self.right_topic)}
        self.rig = self._read_rig(opts, types)

    def _read_rig(self, opts: dict, types: dict):
        """The rig of the two camera_info topics (module docstring), or None without them."""
        from rosbags.highlevel import AnyReader

        named = "left_info" in opts or "right_info" in opts
        topics = (opts.get("left_info", _info_topic(self.left_topic)),
                  opts.get("right_info", _info_topic(self.right_topic)))
        present = [t for t in topics if types.get(t) in _INFO_TYPES]
        if not present and not named:
            return None
        if len(present) < 2:
            missing = ", ".join(t for t in topics if t not in present)
            raise DatasetError(f"{self.path}: no CameraInfo topic {missing}; name them with left_info= and "
                               f"right_info= (the bag's topics: {_topic_list(types)})")
        raw = opts.get("rectified")
        if raw is not None and raw not in ("0", "1"):
            raise ConfigError(f"rosbag option rectified must be 0 or 1; got {raw!r}")
        if raw is not None:
            rectified = raw == "1"
        elif all(_image_name(t)[-1].startswith("image_rect") for t in (self.left_topic, self.right_topic)):
            rectified = True
        else:
            rectified = None  # rectified when R = I and D = 0 (rig_from_camera_info)
        first: dict[str, object] = {}
        with AnyReader([self.path]) as reader:
            conns = [c for c in reader.connections if c.topic in topics]
            for conn, _t, data in reader.messages(connections=conns):
                if conn.topic not in first:
                    first[conn.topic] = camera_info_from_msg(reader.deserialize(data, conn.msgtype),
                                                             f"{self.path} {conn.topic}")
                if len(first) == 2:
                    break
        if len(first) < 2:
            raise DatasetError(f"{self.path}: CameraInfo topic {', '.join(t for t in topics if t not in first)} "
                               "holds no message")
        return rig_from_camera_info(first[topics[0]], first[topics[1]], rectified=rectified,
                                    where=f"{self.path} {topics[0]}, {topics[1]}")

    def _image(self, msg, topic: str) -> np.ndarray:
        return image_from_compressed(msg) if self._compressed[topic] else image_from_msg(msg)

    def __iter__(self):
        from rosbags.highlevel import AnyReader

        pending: dict[str, list] = {"l": [], "r": []}
        i = 0
        with AnyReader([self.path]) as reader:
            conns = [c for c in reader.connections if c.topic in (self.left_topic, self.right_topic)]
            for conn, t_rx, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(getattr(msg.header.stamp, "nanosec", 0) or
                                                                        getattr(msg.header.stamp, "nsec", 0))
                side = "l" if conn.topic == self.left_topic else "r"
                pending[side].append((stamp or t_rx, msg))
                while pending["l"] and pending["r"]:
                    (tl, ml), (tr, mr) = pending["l"][0], pending["r"][0]
                    if abs(tl - tr) <= self.max_skew_ns:
                        pending["l"].pop(0)
                        pending["r"].pop(0)
                        left, right = self._image(ml, self.left_topic), self._image(mr, self.right_topic)
                        if left.shape != right.shape:
                            raise DatasetError(
                                f"{self.path}: left/right images at t={tl} ns differ in size: "
                                f"{left.shape} vs {right.shape}"
                            )
                        if self.rig is not None and (left.shape[1], left.shape[0]) != self.rig.size:
                            raise DatasetError(
                                f"{self.path}: images are {left.shape[1]}x{left.shape[0]} but the camera_info "
                                f"says {self.rig.size[0]}x{self.rig.size[1]}"
                            )
                        yield StereoPair(left, right, tl * 1e-9, self.rig, None, i, f"{tl}")
                        i += 1
                    elif tl < tr:
                        pending["l"].pop(0)
                        self.unpaired += 1
                    else:
                        pending["r"].pop(0)
                        self.unpaired += 1
        self.unpaired += len(pending["l"]) + len(pending["r"])


def open_rosbag(spec: str) -> RosbagSource:
    """``open_source("rosbag:...")`` lands here.

    Parameters
    ----------
    spec : str
        ``rosbag:PATH[?left=TOPIC&right=TOPIC&left_info=TOPIC&right_info=TOPIC&rectified=0|1&max_skew_ms=MS]``
        (module docstring).

    Returns
    -------
    RosbagSource
        Stereo pairs paired by header stamp (timestamps in seconds); ``rig`` from the bag's
        camera_info topics, or None.

    Raises
    ------
    MissingExtraError
        ``rosbags`` is not installed (extra ``ros``).
    ConfigError
        An unknown option, a bad ``max_skew_ms`` or ``rectified``, or no topics named while the
        bag does not hold exactly two image topics (the message lists the bag's topics and types).
    DatasetError
        The bag is missing, lacks a named topic, or has an unusable camera_info.
    """
    return RosbagSource(spec)

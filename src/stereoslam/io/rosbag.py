"""ROS 1 and ROS 2 bags with two ``sensor_msgs/Image`` topics, through ``rosbags`` (extra ``ros``).

Spec: ``rosbag:PATH?left=/cam0/image_raw&right=/cam1/image_raw&max_skew_ms=5``. Without topics,
the bag must hold exactly two image topics; the one whose name sorts first (``left``, ``cam0``,
``image_0`` ...) is taken as left. Messages are paired by header stamp; a left image without a
right one within ``max_skew_ms`` is dropped and counted in ``source.unpaired``.
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import parse_qsl

import numpy as np

from stereoslam._validate import check_float
from stereoslam.errors import ConfigError, DatasetError, require_extra
from stereoslam.io.sources import FrameSource
from stereoslam.types import StereoPair

_KEYS = ("left", "right", "max_skew_ms")
_IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/Image")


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
            topics = {c.topic for c in reader.connections if c.msgtype in _IMAGE_TYPES}
        if "left" in opts and "right" in opts:
            self.left_topic, self.right_topic = opts["left"], opts["right"]
            for t in (self.left_topic, self.right_topic):
                if t not in topics:
                    raise DatasetError(f"{self.path}: no image topic {t!r}; image topics: {', '.join(sorted(topics))}")
        elif len(topics) == 2:
            self.left_topic, self.right_topic = sorted(topics)
        else:
            raise ConfigError(
                f"{self.path} has {len(topics)} image topics ({', '.join(sorted(topics)) or 'none'}); "
                "name them: rosbag:PATH?left=TOPIC&right=TOPIC"
            )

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
                        left, right = image_from_msg(ml), image_from_msg(mr)
                        if left.shape != right.shape:
                            raise DatasetError(
                                f"{self.path}: left/right images at t={tl} ns differ in size: "
                                f"{left.shape} vs {right.shape}"
                            )
                        yield StereoPair(left, right, tl * 1e-9, None, None, i, f"{tl}")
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
        ``rosbag:PATH[?left=TOPIC&right=TOPIC&max_skew_ms=MS]`` (module docstring).

    Returns
    -------
    RosbagSource
        Stereo pairs paired by header stamp (timestamps in seconds).

    Raises
    ------
    MissingExtraError
        ``rosbags`` is not installed (extra ``ros``).
    ConfigError
        An unknown option, a bad ``max_skew_ms``, or no topics named while the bag does not
        hold exactly two image topics.
    DatasetError
        The bag is missing or lacks a named topic.
    """
    return RosbagSource(spec)

"""Live cameras through OpenCV VideoCapture: two devices (``camera:0,1``) or one side-by-side
device (``camera:0?sbs``). Options: ``width``, ``height``, ``fps``, ``max_skew_ms`` (the largest
left/right capture-time difference accepted, default 20 ms)."""

from __future__ import annotations

import time
from urllib.parse import parse_qsl

import numpy as np

from stereoslam._validate import check_float, check_int
from stereoslam.errors import ConfigError, DatasetError
from stereoslam.io.sources import FrameSource
from stereoslam.types import StereoPair

_KEYS = ("sbs", "width", "height", "fps", "max_skew_ms", "frames")


def _parse(spec: str):
    body = spec.split(":", 1)[1]
    devs, _, query = body.partition("?")
    opts = {}
    for item in query.split("&") if query else []:
        k, _, v = item.partition("=")
        if k not in _KEYS:
            raise ConfigError(f"unknown camera option {k!r} in {spec!r}; allowed: {', '.join(_KEYS)}")
        opts[k] = v if v else "1"
    try:
        ids = [int(x) if x.strip().isdigit() else x.strip() for x in devs.split(",") if x.strip()]
    except ValueError as exc:  # pragma: no cover - isdigit guards it
        raise ConfigError(f"camera ids must be integers or device paths; got {devs!r}") from exc
    if not ids or len(ids) > 2:
        raise ConfigError(f"camera spec needs one (side-by-side) or two devices; got {devs!r}")
    return ids, {k: v for k, v in parse_qsl(query)} | opts


def _number(spec: str, opts: dict, key: str) -> float:
    """The numeric camera option ``key`` of ``spec`` as a float; ConfigError for text."""
    try:
        return float(opts[key])
    except ValueError as exc:
        raise ConfigError(f"camera option {key} must be a number; got {opts[key]!r} in {spec!r}") from exc


class CameraSource(FrameSource):
    """Frames from one side-by-side or two OpenCV capture devices, checked for size and skew."""

    def __init__(self, spec: str):
        import cv2

        ids, opts = _parse(spec)
        self.name = spec
        self.sbs = len(ids) == 1 or opts.get("sbs") in ("1", "true")
        skew_ms = 20.0
        if "max_skew_ms" in opts:
            skew_ms = check_float("camera option max_skew_ms", _number(spec, opts, "max_skew_ms"), 0.0, lo_open=True)
        self.max_skew = skew_ms / 1e3
        self.max_frames = None
        if "frames" in opts:
            self.max_frames = check_int("camera option frames", _number(spec, opts, "frames"), 0)
        sizes = {key: check_float(f"camera option {key}", _number(spec, opts, key), 0.0, lo_open=True)
                 for key in ("width", "height", "fps") if key in opts}
        self._caps = []
        for dev in ids:
            cap = cv2.VideoCapture(dev)
            if not cap.isOpened():
                self.close()
                raise DatasetError(f"cannot open camera {dev!r} ({spec}); is it connected and free?")
            for key, prop in (("width", cv2.CAP_PROP_FRAME_WIDTH), ("height", cv2.CAP_PROP_FRAME_HEIGHT),
                              ("fps", cv2.CAP_PROP_FPS)):
                if key in sizes:
                    cap.set(prop, sizes[key])
            self._caps.append(cap)

    def __iter__(self):
        import cv2

        i, t0 = 0, time.monotonic()
        while self.max_frames is None or i < self.max_frames:
            # grab both first, retrieve after: keeps the two exposures as close as the driver allows
            stamps = []
            for cap in self._caps:
                if not cap.grab():
                    return
                stamps.append(time.monotonic())
            frames = []
            for cap in self._caps:
                ok, fr = cap.retrieve()
                if not ok:
                    return
                frames.append(cv2.cvtColor(fr, cv2.COLOR_BGR2RGB))
            if len(frames) == 1:
                w = frames[0].shape[1]
                left, right = frames[0][:, : w // 2], frames[0][:, w // 2: 2 * (w // 2)]
            else:
                left, right = frames
                skew = abs(stamps[1] - stamps[0])
                if skew > self.max_skew:
                    raise DatasetError(
                        f"{self.name}: left/right capture times differ by {skew * 1e3:.1f} ms "
                        f"(> max_skew_ms={self.max_skew * 1e3:.0f}); the cameras are not synchronised"
                    )
            if left.shape != right.shape:
                raise DatasetError(f"{self.name}: left and right frames differ in size: {left.shape} vs {right.shape}")
            yield StereoPair(np.ascontiguousarray(left), np.ascontiguousarray(right), stamps[0] - t0, None, None, i)
            i += 1

    def close(self):
        for cap in self._caps:
            cap.release()
        self._caps = []


def open_camera(spec: str) -> CameraSource:
    """``open_source("camera:...")`` lands here.

    Parameters
    ----------
    spec : str
        ``camera:ID[,ID][?sbs&width=W&height=H&fps=F&max_skew_ms=MS&frames=N]``: one
        side-by-side device or two devices (integer ids or device paths).

    Returns
    -------
    CameraSource
        Live stereo pairs (RGB uint8; timestamps in seconds since the source started).

    Raises
    ------
    ConfigError
        An unknown option, a non-numeric or non-positive value, or not one or two devices.
    DatasetError
        A device cannot be opened.
    """
    return CameraSource(spec)

"""Live-camera source (driven here by two video files, which OpenCV opens like devices) and the
Rerun sink."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import DatasetError, InputError
from stereoslam.io.sources import open_source
from stereoslam.pipeline.config import PipelineConfig
from stereoslam.pipeline.programs import Program
from stereoslam.pipeline.runner import Pipeline


def _video(path, n, value, size=(40, 24)):
    import cv2

    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, size)
    for k in range(n):
        vw.write(np.full((size[1], size[0], 3), value + 10 * k, np.uint8))
    vw.release()
    return path


def test_two_capture_devices(tmp_path):
    a = _video(tmp_path / "a.avi", 3, 50)
    b = _video(tmp_path / "b.avi", 3, 150)
    src = open_source(f"camera:{a},{b}?max_skew_ms=1000")
    pairs = list(src)
    src.close()
    assert len(pairs) == 3 and pairs[0].left.shape == (24, 40, 3)
    assert abs(int(pairs[2].left.mean()) - 70) <= 3 and abs(int(pairs[2].right.mean()) - 170) <= 3
    assert pairs[1].timestamp >= pairs[0].timestamp


def test_camera_errors(tmp_path):
    with pytest.raises(DatasetError, match="cannot open camera"):
        open_source(f"camera:{tmp_path / 'none.avi'}")
    with pytest.raises(InputError, match="unknown camera option 'fsp'"):
        open_source("camera:0?fsp=30")
    c = _video(tmp_path / "c.avi", 2, 10, size=(40, 24))
    d = _video(tmp_path / "d.avi", 2, 10, size=(42, 24))
    with pytest.raises(DatasetError, match="differ in size"):
        list(open_source(f"camera:{c},{d}?max_skew_ms=1000"))


def test_rerun_recording(tmp_path):
    pytest.importorskip("rerun")
    from stereoslam.types import StereoPair

    class Src:
        name, rig = "s", None

        def __len__(self):
            return 3

        def __iter__(self):
            for i in range(3):
                img = np.full((16, 20), 40 * i, np.uint8)
                yield StereoPair(img, img, 0.1 * i, index=i)

    cfg = PipelineConfig(program="p", programs={"p": Program("p", "", (("rerun", {}),))})
    summary = Pipeline(cfg).run(Src(), tmp_path)
    assert summary.frames == 3
    data = (tmp_path / "recording.rrd").read_bytes()
    assert len(data) > 500 and data[:4] == b"RRF2"

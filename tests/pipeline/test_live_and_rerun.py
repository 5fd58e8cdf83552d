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


def _logged_frames(monkeypatch, tmp_path, timestamps, rig):
    """Run the Rerun sink on three hand-made records; return the (time kwargs, {path: archetype}) it logged
    per frame, and the static entities, by intercepting ``rr.set_time`` and ``rr.log``."""
    rr = pytest.importorskip("rerun")
    from stereoslam.pipeline.record import FrameRecord
    from stereoslam.pipeline.sinks import RerunSink
    from stereoslam.pipeline.stage import RunContext

    frames, static = [], {}

    def set_time(timeline, **kw):
        if timeline == "frame":
            frames.append({"logs": {}})
        else:
            frames[-1][timeline] = kw

    def log(path, archetype, static_=False, **kw):
        (static if kw.get("static", static_) else frames[-1]["logs"])[path] = archetype

    monkeypatch.setattr(rr, "set_time", set_time)
    monkeypatch.setattr(rr, "log", log)
    sink = RerunSink()
    sink.start(RunContext(out_dir=tmp_path))
    for i, t in enumerate(timestamps):
        d = np.full((16, 20), 4.0 + i, np.float32)
        d[:, :3] = np.nan  # no match in the first columns
        T_world_cam = np.eye(4)
        T_world_cam[0, 3] = 0.1 * i  # the camera moves along x
        rec = FrameRecord(index=i, timestamp=t)
        rec.values.update(left=np.full((16, 20), 40 * i, np.uint8), disparity=d, rig=rig, T_world_cam=T_world_cam)
        sink.process(rec)
    sink.finish()
    return frames, static


def _values(batch):
    return batch.as_arrow_array().to_pylist()


def test_rerun_logs_pinhole_disparity_range_depth_in_metres_and_timestamps(monkeypatch, tmp_path):
    from stereoslam.camera.model import StereoRig

    rig = StereoRig.from_rectified(200.0, 9.5, 7.5, 0.12, (20, 16), doffs=2.0)
    frames, static = _logged_frames(monkeypatch, tmp_path, [0.0, 0.1, 0.2], rig)
    pin = static["world/camera/left"]
    K = np.asarray(_values(pin.image_from_camera)[0]).reshape(3, 3).T  # Rerun stores it column-major
    np.testing.assert_array_equal(K, rig.left.K)
    assert _values(pin.resolution) == [[20.0, 16.0]]
    assert [f["time"] for f in frames] == [{"duration": 0.0}, {"duration": 0.1}, {"duration": 0.2}]
    for i, f in enumerate(frames):
        logs = f["logs"]
        assert {"world/camera", "world/trajectory", "world/camera/left/image", "disparity",
                "world/camera/left/depth"} <= set(logs)
        disp = logs["disparity"]
        assert _values(disp.depth_range) == [[0.0, 4.0]]  # the first frame's largest disparity, kept
        assert _values(disp.colormap) != [None]
        dep = logs["world/camera/left/depth"]
        assert _values(dep.meter) == [1.0]
        z = np.frombuffer(bytes(_values(dep.buffer)[0]), np.float32).reshape(16, 20)
        assert (z[:, :3] == 0).all()  # invalid: no depth
        np.testing.assert_allclose(z[:, 3:], 200.0 * 0.12 / (4.0 + i + 2.0), rtol=1e-6)  # Z = f B / (d + doffs)
        np.testing.assert_allclose(_values(logs["world/camera"].translation), [[0.1 * i, 0.0, 0.0]], atol=1e-12)
    assert (tmp_path / "recording.rrd").is_file()


def test_rerun_unix_timestamps_are_dates(monkeypatch, tmp_path):
    frames, static = _logged_frames(monkeypatch, tmp_path, [1.7e9, 1.7e9 + 0.05, 1.7e9 + 0.1], None)
    assert [f["time"] for f in frames] == [{"timestamp": 1.7e9}, {"timestamp": 1.7e9 + 0.05},
                                           {"timestamp": 1.7e9 + 0.1}]
    assert "world/camera/left" not in static  # no rig: no pinhole, no depth
    assert "world/camera/left/depth" not in frames[0]["logs"]


def test_rerun_missing_names_the_extra(tmp_path):
    import importlib.util

    from stereoslam.errors import MissingExtraError
    from stereoslam.pipeline.sinks import RerunSink
    from stereoslam.pipeline.stage import RunContext

    if importlib.util.find_spec("rerun") is not None:
        pytest.skip("rerun-sdk is installed; this checks the message without it")
    with pytest.raises(MissingExtraError, match=r"stereoslam\[viz\]"):
        RerunSink().start(RunContext(out_dir=tmp_path))

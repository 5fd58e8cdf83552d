"""A ROS 2 bag with two image topics, written here with rosbags, plays through the pipeline."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import DatasetError, InputError
from stereoslam.io.sources import open_source
from stereoslam.pipeline.config import PipelineConfig
from stereoslam.pipeline.programs import Program
from stereoslam.pipeline.runner import Pipeline

rosbags = pytest.importorskip("rosbags")


def _write_bag(path, n=5, skew_ns=0, encoding="mono8"):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    Image, Header, Time = ts.types["sensor_msgs/msg/Image"], ts.types["std_msgs/msg/Header"], ts.types[
        "builtin_interfaces/msg/Time"]
    imgs = []
    with Writer(path, version=8) as w:
        topics = ("/cam0/image_raw", "/cam1/image_raw")
        conns = {t: w.add_connection(t, Image.__msgtype__, typestore=ts) for t in topics}
        for i in range(n):
            base = 1_700_000_000_000_000_000 + i * 100_000_000
            left = np.random.default_rng(i).integers(0, 256, (12, 20), dtype=np.uint8)
            right = np.roll(left, -3, axis=1)
            imgs.append((left, right))
            for topic, img, t in (("/cam0/image_raw", left, base), ("/cam1/image_raw", right, base + skew_ns)):
                data = img if encoding == "mono8" else np.repeat(img[:, :, None], 3, axis=2)
                msg = Image(header=Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id="cam"),
                            height=12, width=20, encoding=encoding, is_bigendian=0,
                            step=20 * (1 if encoding == "mono8" else 3), data=data.ravel().astype(np.uint8))
                w.write(conns[topic], t, ts.serialize_cdr(msg, Image.__msgtype__))
    return imgs


def test_ros2_bag_plays_through_pipeline(tmp_path):
    imgs = _write_bag(tmp_path / "bag")
    src = open_source(f"rosbag:{tmp_path / 'bag'}")
    cfg = PipelineConfig(program="p", programs={"p": Program("p", "", (("write_images", {}),))})
    seen = []
    summary = Pipeline(cfg).run(src, tmp_path / "out",
                                on_frame=lambda r: seen.append((r["left"], r["right"], r.timestamp)))
    assert summary.frames == 5
    for (l_img, r_img, _t), (lt, rt) in zip(seen, imgs, strict=True):
        np.testing.assert_array_equal(l_img, lt)
        np.testing.assert_array_equal(r_img, rt)
    assert seen[1][2] == pytest.approx(1_700_000_000.1, abs=1e-6)
    assert len(list((tmp_path / "out" / "images").iterdir())) == 10


def test_bag_topics_colour_and_skew(tmp_path):
    imgs = _write_bag(tmp_path / "bgr", n=3, encoding="bgr8")
    pairs = list(open_source(f"rosbag:{tmp_path / 'bgr'}?left=/cam0/image_raw&right=/cam1/image_raw"))
    assert pairs[0].left.shape == (12, 20, 3)
    np.testing.assert_array_equal(pairs[0].left[:, :, 0], imgs[0][0])
    _write_bag(tmp_path / "skew", n=3, skew_ns=20_000_000)
    src = open_source(f"rosbag:{tmp_path / 'skew'}?max_skew_ms=5")
    assert list(src) == [] and src.unpaired == 6  # 20 ms apart: never paired, and said so
    with pytest.raises(DatasetError, match="no image topic '/nope'"):
        open_source(f"rosbag:{tmp_path / 'skew'}?left=/nope&right=/cam1/image_raw")
    with pytest.raises(InputError, match="unknown rosbag option 'lft'"):
        open_source(f"rosbag:{tmp_path / 'skew'}?lft=/x")

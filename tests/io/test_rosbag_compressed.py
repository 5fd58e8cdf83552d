"""ROS 2 bags as people record them: CompressedImage topics plus camera_info, and `vo` on one with no
rig file."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stereoslam.cli.main import main
from stereoslam.errors import ConfigError, DatasetError
from stereoslam.io.rig_formats import rectification_matrices
from stereoslam.io.sources import open_source
from stereoslam.io.tum import read_tum
from stereoslam.sim.chessboard import synthetic_rig

pytest.importorskip("rosbags")

SIM = "sim:room?frames=12&size=160x120"
T0 = 1_700_000_000_000_000_000  # header stamps, ns


def _write_bag(path, pairs, rig, *, codec=".png", topics=("/stereo/left/image_raw/compressed",
                                                          "/stereo/right/image_raw/compressed"),
               info_topics=("/stereo/left/camera_info", "/stereo/right/camera_info"), extra_topic=None):
    """A bag holding ``pairs`` (lists of (left, right) uint8 images, RGB or grey) as CompressedImage
    and the camera_info of ``rig`` (R, P as OpenCV's stereoRectify gives them), 10 Hz."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Compressed, Info, Header, Time = (T["sensor_msgs/msg/CompressedImage"], T["sensor_msgs/msg/CameraInfo"],
                                      T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"])
    roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    m = rectification_matrices(rig)
    with Writer(path, version=8) as w:
        img_conns = [w.add_connection(t, Compressed.__msgtype__, typestore=ts) for t in topics]
        info_conns = [w.add_connection(t, Info.__msgtype__, typestore=ts) for t in info_topics]
        if extra_topic:
            w.add_connection(extra_topic, T["std_msgs/msg/String"].__msgtype__, typestore=ts)
        for i, (left, right) in enumerate(pairs):
            t = T0 + i * 100_000_000
            header = Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id="cam")
            for conn, img in zip(img_conns, (left, right)[: len(img_conns)], strict=True):
                colour = img.ndim == 3
                ok, buf = cv2.imencode(codec, cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if colour else img)
                enc = "bgr8" if colour else "mono8"
                msg = Compressed(header=header, format=f"{enc}; {codec[1:]} compressed {enc}", data=buf.ravel())
                w.write(conn, t, ts.serialize_cdr(msg, Compressed.__msgtype__))
            sides = list(zip((rig.left, rig.right), (m["R1"], m["R2"]), (m["P1"], m["P2"]), strict=True))
            for conn, (cam, R, P) in zip(info_conns, sides[: len(info_conns)], strict=True):
                msg = Info(header=header, height=cam.height, width=cam.width, distortion_model="plumb_bob",
                           d=cam.dist.copy(), k=cam.K.ravel().copy(), r=R.ravel().copy(), p=P.ravel().copy(),
                           binning_x=0, binning_y=0, roi=roi)
                w.write(conn, t, ts.serialize_cdr(msg, Info.__msgtype__))
    return path


@pytest.fixture(scope="module")
def sim():
    src = open_source(SIM)
    return [(p.left, p.right) for p in src], src.rig


def test_png_bag_gives_the_sim_frames_and_rig(tmp_path, sim):
    pairs, rig = sim
    src = open_source(f"rosbag:{_write_bag(tmp_path / 'bag', pairs, rig)}")
    assert src.rig == rig and src.rig.rectified  # R = I, D = 0: the P matrices' rectified rig
    got = list(src)
    assert len(got) == 12 and src.unpaired == 0
    for p, (left, right) in zip(got, pairs, strict=True):
        np.testing.assert_array_equal(p.left, left)  # PNG is lossless
        np.testing.assert_array_equal(p.right, right)
        assert p.rig is src.rig
    assert got[3].timestamp == pytest.approx(1_700_000_000.3, abs=1e-6)


def test_vo_runs_on_the_bag_with_no_rig_file(tmp_path, sim, capsys):
    """The must-show: `stereoslam vo --source rosbag:PATH` with CompressedImage and camera_info only."""
    from stereoslam.slam.direct.system import run_vo

    pairs, rig = sim
    bag = _write_bag(tmp_path / "bag", pairs, rig)
    rc = main(["vo", "--source", f"rosbag:{bag}", "--out", str(tmp_path / "vo")])
    assert rc == 0, capsys.readouterr().err
    assert "12/12 frames tracked" in capsys.readouterr().out
    t, T = read_tum(tmp_path / "vo" / "trajectory.tum")
    np.testing.assert_allclose(t, 1_700_000_000 + 0.1 * np.arange(12), atol=1e-6)
    # the same images and rig as the simulator: the same trajectory as VO on the simulator itself
    direct = run_vo(open_source(SIM))
    np.testing.assert_allclose(T, direct.T_world_cam, atol=1e-6)


def test_jpeg_colour_comes_out_rgb(tmp_path, sim):
    pairs, rig = sim
    # a yellow tint, so that a BGR/RGB mix-up cannot pass
    rgb = [tuple(np.dstack([g, g, g // 3]) for g in pair) for pair in pairs[:2]]
    src = open_source(f"rosbag:{_write_bag(tmp_path / 'bag', rgb, rig, codec='.jpg')}")
    got = list(src)
    assert len(got) == 2 and got[0].left.shape == (120, 160, 3)
    for p, (left, right) in zip(got, rgb, strict=True):
        for ours, truth in ((p.left, left), (p.right, right)):
            err = np.abs(ours.astype(int) - truth).mean(axis=(0, 1))
            swapped = np.abs(ours[:, :, ::-1].astype(int) - truth).mean(axis=(0, 1))
            assert np.all(err < 10) and swapped[[0, 2]].min() > 60, (err, swapped)  # JPEG loss only


def test_raw_and_rect_camera_info(tmp_path):
    """Raw topics with a distorted rig give the raw rig (T from R and P, the apps layer rectifies);
    image_rect topics give the rectified rig of the P matrices."""
    rig = synthetic_rig((160, 120), seed=1)
    frame = [(np.zeros((120, 160), np.uint8), np.zeros((120, 160), np.uint8))]
    src = open_source(f"rosbag:{_write_bag(tmp_path / 'raw', frame, rig)}")
    assert not src.rig.rectified and src.rig.left == rig.left and src.rig.right == rig.right
    np.testing.assert_allclose(src.rig.T_right_left, rig.T_right_left, rtol=0, atol=1e-12)
    bag = _write_bag(tmp_path / "rect", frame, rig, topics=("/l/image_rect", "/r/image_rect"),
                     info_topics=("/l/camera_info", "/r/camera_info"))
    rect = open_source(f"rosbag:{bag}")
    P1, P2 = (rectification_matrices(rig)[k] for k in ("P1", "P2"))
    assert rect.rig.rectified and rect.rig.left.K.tolist() == P1[:, :3].tolist()
    assert rect.rig.baseline == pytest.approx(-P2[0, 3] / P2[0, 0], rel=1e-15)
    # rectified=0 in the spec: the caller says the images are raw after all
    forced = open_source(f"rosbag:{tmp_path / 'rect'}?rectified=0")
    assert not forced.rig.rectified and forced.rig.left == rig.left


def test_errors_list_the_topics_and_types(tmp_path, sim):
    pairs, rig = sim
    bag = _write_bag(tmp_path / "none", pairs[:1], rig, topics=(), extra_topic="/chatter")
    with pytest.raises(ConfigError, match=r"has 0 image topics.*/chatter \(std_msgs/msg/String\), "
                                          r"/stereo/left/camera_info \(sensor_msgs/msg/CameraInfo\)"):
        open_source(f"rosbag:{bag}")
    bag = _write_bag(tmp_path / "noinfo", pairs[:1], rig, info_topics=())
    assert open_source(f"rosbag:{bag}").rig is None  # no camera_info: --rig decides
    with pytest.raises(DatasetError, match="no CameraInfo topic /cal/left, /cal/right; name them"):
        open_source(f"rosbag:{bag}?left_info=/cal/left&right_info=/cal/right")
    small = _write_bag(tmp_path / "small", [(p[0][:60, :80], p[1][:60, :80]) for p in pairs[:1]], rig)
    with pytest.raises(DatasetError, match="images are 80x60 but the camera_info says 160x120"):
        list(open_source(f"rosbag:{small}"))

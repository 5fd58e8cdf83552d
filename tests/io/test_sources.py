"""Dataset sources: layouts made in the test, opened through open_source."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import DatasetError, InputError
from stereoslam.io.images import write_image
from stereoslam.io.pfm import write_disparity
from stereoslam.io.sources import open_source


def _img(seed, shape=(24, 40)):
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


def _kitti(root, n=3, baseline=0.54, f=718.856, poses=True):
    seq = root / "sequences" / "00"
    for cam in ("image_0", "image_1"):
        for i in range(n):
            write_image(seq / cam / f"{i:06d}.png", _img(10 * i + (cam == "image_1")))
    P0 = [f, 0, 607.19, 0, 0, f, 185.2, 0, 0, 0, 1, 0]
    P1 = [f, 0, 607.19, -baseline * f, 0, f, 185.2, 0, 0, 0, 1, 0]
    (seq / "calib.txt").write_text(
        "".join(f"P{k}: " + " ".join(f"{v:.12e}" for v in P) + "\n" for k, P in enumerate([P0, P1, P0, P1]))
        + "Tr: " + " ".join(["1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "1", "0"]) + "\n"
    )
    (seq / "times.txt").write_text("".join(f"{0.1 * i:.6e}\n" for i in range(n)))
    if poses:
        (root / "poses").mkdir(parents=True, exist_ok=True)
        (root / "poses" / "00.txt").write_text(
            "".join(" ".join(str(v) for v in [1, 0, 0, 0.5 * i, 0, 1, 0, 0, 0, 0, 1, i]) + "\n" for i in range(n))
        )
    return seq


def test_kitti_sequence_opens_with_baseline_times_and_poses(tmp_path):
    seq = _kitti(tmp_path)
    for spec in (seq, tmp_path, f"{tmp_path}#00"):
        src = open_source(spec)
        assert len(src) == 3
        pairs = list(src)
        assert [p.timestamp for p in pairs] == pytest.approx([0.0, 0.1, 0.2])
        assert src.rig.baseline == pytest.approx(0.54, rel=1e-12)
        assert src.rig.f == pytest.approx(718.856)
        np.testing.assert_array_equal(pairs[1].left, _img(10))
        np.testing.assert_array_equal(pairs[1].right, _img(11))
        np.testing.assert_allclose(pairs[2].gt.T_world_cam[:3, 3], [1.0, 0, 2.0])


def test_kitti_errors_name_the_file(tmp_path):
    seq = _kitti(tmp_path)
    (seq / "image_1" / "000001.png").unlink()
    with pytest.raises(DatasetError, match="right images missing.*000001.png"):
        open_source(seq)
    seq2 = _kitti(tmp_path / "b")
    (seq2 / "calib.txt").write_text("P0: 1 2 3\nP1: 1 2 3 4 5 6 7 8 9 10 11 12\n")
    with pytest.raises(DatasetError, match=r"calib\.txt:1: P0 must have 12 numbers"):
        open_source(seq2)
    seq3 = _kitti(tmp_path / "c")
    write_image(seq3 / "image_1" / "000002.png", _img(0, (24, 41)))
    src = open_source(seq3)
    with pytest.raises(DatasetError, match="same shape"):
        list(src)


def _euroc(root, n=3):
    mav = root / "mav0"
    t0 = 1403636579763555584
    T_BS0 = np.eye(4)
    T_BS1 = np.eye(4)
    T_BS1[0, 3] = 0.11
    for cam, T in (("cam0", T_BS0), ("cam1", T_BS1)):
        lines = ["#timestamp [ns],filename"]
        for i in range(n):
            ts = t0 + i * 50_000_000
            write_image(mav / cam / "data" / f"{ts}.png", _img(i + (cam == "cam1") * 100, (48, 75)))
            lines.append(f"{ts},{ts}.png")
        (mav / cam / "data.csv").write_text("\n".join(lines) + "\n")
        (mav / cam / "sensor.yaml").write_text(
            "%YAML:1.0\nsensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n  data: ["
            + ", ".join(str(v) for v in T.ravel()) + "]\nrate_hz: 20\nresolution: [75, 48]\n"
            "camera_model: pinhole\nintrinsics: [458.654, 457.296, 37.2, 24.1]\n"
            "distortion_model: radial-tangential\ndistortion_coefficients: [-0.28, 0.07, 0.0002, 1.8e-05]\n"
        )
    gt = mav / "state_groundtruth_estimate0"
    gt.mkdir(parents=True)
    rows = ["#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []"]
    for k in range(0, 3 * n * 10):
        ts = t0 - 5_000_000 + k * 5_000_000
        rows.append(f"{ts},{0.01 * k},{0.0},{1.0},1,0,0,0")
    (gt / "data.csv").write_text("\n".join(rows) + "\n")
    return root


def test_euroc_opens_with_rig_and_ground_truth(tmp_path):
    src = open_source(_euroc(tmp_path))
    assert len(src) == 3
    pairs = list(src)
    assert pairs[1].timestamp == pytest.approx(1403636579.813555584, abs=1e-6)
    assert src.rig.baseline == pytest.approx(0.11)
    assert not src.rig.rectified
    assert src.rig.left.dist[0] == pytest.approx(-0.28)
    # frame 1 is 50 ms after t0 -> gt row k = 11 -> x = 0.11
    np.testing.assert_allclose(pairs[1].gt.T_world_cam[:3, 3], [0.11, 0, 1.0], atol=1e-12)
    np.testing.assert_array_equal(pairs[2].right, _img(102, (48, 75)))


def test_euroc_missing_yaml_field(tmp_path):
    root = _euroc(tmp_path)
    y = root / "mav0" / "cam1" / "sensor.yaml"
    y.write_text(y.read_text().replace("intrinsics", "intrinsicz"))
    with pytest.raises(DatasetError, match=r"cam1/sensor\.yaml: missing fields intrinsics"):
        open_source(root)


def test_middlebury_folder(tmp_path):
    write_image(tmp_path / "im0.png", _img(1, (20, 30)))
    write_image(tmp_path / "im1.png", _img(2, (20, 30)))
    d = np.full((20, 30), 5.0, np.float32)
    d[0, 0] = np.nan
    write_disparity(tmp_path / "disp0GT.pfm", d)
    (tmp_path / "calib.txt").write_text(
        "cam0=[100 0 15; 0 100 10; 0 0 1]\ncam1=[100 0 17; 0 100 10; 0 0 1]\ndoffs=2\nbaseline=120.5\n"
        "width=30\nheight=20\nndisp=16\n"
    )
    src = open_source(tmp_path)
    (pair,) = list(src)
    assert src.rig.baseline == pytest.approx(0.1205)
    assert pair.gt.extra["doffs"] == 2
    np.testing.assert_array_equal(np.isnan(pair.gt.disparity), np.isnan(d))
    (tmp_path / "calib.txt").write_text("cam0=[100 0 15]\nbaseline=1\n")
    with pytest.raises(DatasetError, match="cam0 must hold a 3x3 matrix"):
        open_source(tmp_path)


def test_motorcycle_builtin():
    (pair,) = list(open_source("middlebury:motorcycle"))
    assert pair.left.shape == (500, 741, 3)
    valid = np.isfinite(pair.gt.disparity)
    assert 0.9 < valid.mean() < 1.0
    assert 7.0 < np.nanmin(pair.gt.disparity) < 8.0 and 59 < np.nanmax(pair.gt.disparity) < 60


def test_folder_and_glob_pairs(tmp_path):
    for i in range(2):
        write_image(tmp_path / "left" / f"{i}.png", _img(i))
        write_image(tmp_path / "right" / f"{i}.png", _img(i + 5))
    assert len(open_source(tmp_path)) == 2
    src = open_source(f"{tmp_path}/left/*.png,{tmp_path}/right/*.png")
    np.testing.assert_array_equal(list(src)[1].right, _img(6))
    write_image(tmp_path / "right" / "2.png", _img(9))
    with pytest.raises(DatasetError, match="2 left images but 3 right images"):
        open_source(tmp_path / "left", right=tmp_path / "right")


def test_side_by_side_video(tmp_path):
    import cv2

    path = tmp_path / "sbs.avi"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (64, 24))
    for k in range(4):
        fr = np.zeros((24, 64, 3), np.uint8)
        fr[:, :32] = 40 * k
        fr[:, 32:] = 200
        vw.write(fr)
    vw.release()
    pairs = list(open_source(str(path)))
    assert len(pairs) == 4
    assert pairs[2].left.shape == (24, 32, 3)
    assert abs(int(pairs[2].left.mean()) - 80) <= 3 and abs(int(pairs[2].right.mean()) - 200) <= 3
    assert pairs[3].timestamp == pytest.approx(0.3)


def test_unknown_spec_lists_forms(tmp_path):
    with pytest.raises(InputError, match="middlebury:motorcycle"):
        open_source(str(tmp_path / "nope"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="not a known dataset layout"):
        open_source(tmp_path / "empty")


def test_euroc_rectified_recording_is_marked_rectified(tmp_path):
    root = _euroc(tmp_path)
    for cam in ("cam0", "cam1"):
        y = root / "mav0" / cam / "sensor.yaml"
        y.write_text(y.read_text().replace("[-0.28, 0.07, 0.0002, 1.8e-05]", "[0, 0, 0, 0]"))
    src = open_source(root)
    assert src.rig.rectified and src.rig.baseline == pytest.approx(0.11)
    assert src.rig.f == pytest.approx(458.654)

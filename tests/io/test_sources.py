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


# ---------------------------------------------------------------------------------------------
# issue 16: odometry, rigs with doffs, the older Middlebury and the KITTI stereo layouts


def test_dataset_classes_keep_their_old_names():
    import stereoslam.io as sio
    from stereoslam.io import kitti, middlebury, sources

    assert sources.KittiSource is kitti.KittiSource is sio.KittiSource
    assert sources.MiddleburySource is middlebury.MiddleburySource
    from stereoslam.io.sources import EurocSource, KittiStereoSource, MotorcycleSource  # noqa: F401
    with pytest.raises(AttributeError, match="no attribute 'NoSource'"):
        sources.NoSource  # noqa: B018


def test_middlebury_rig_carries_doffs(tmp_path):
    write_image(tmp_path / "im0.png", _img(1, (20, 30)))
    write_image(tmp_path / "im1.png", _img(2, (20, 30)))
    (tmp_path / "calib.txt").write_text(
        "cam0=[100 0 15; 0 100 10; 0 0 1]\ncam1=[100 0 17.5; 0 100 10; 0 0 1]\ndoffs=2.5\nbaseline=120.5\n")
    src = open_source(tmp_path)
    assert src.rig.doffs == 2.5 and src.rig.right.cx == 17.5 and src.rig.f == 100
    assert src.rig_note == ""
    assert src[0].gt.extra["doffs"] == 2.5
    # Z = f B / (d + doffs)
    assert src.rig.depth_from_disparity(9.55) == pytest.approx(100 * 0.1205 / 12.05, rel=1e-12)


def test_motorcycle_rig_has_the_quarter_size_calibration():
    src = open_source("middlebury:motorcycle")
    rig = src.rig
    assert (rig.f, rig.cx, rig.cy) == (3979.911 / 4, 1244.772 / 4, 1019.507 / 4)
    assert rig.doffs == pytest.approx(124.343 / 4, abs=1e-12) and rig.baseline == pytest.approx(0.193001)
    assert rig.size == (741, 500)
    assert src.doffs == 124.343 / 4


def _middlebury_2003(folder, mask=True):
    write_image(folder / "im0.png", _img(1, (20, 30, 3)))
    write_image(folder / "im1.png", _img(2, (20, 30, 3)))
    d = np.full((20, 30), 12.5, np.float32)
    d[:, :3] = np.nan
    write_disparity(folder / "disp0GT.pfm", d)
    m = np.full((20, 30), 255, np.uint8)
    m[:, :3] = 0
    m[5:8, 10:12] = 128
    if mask:
        write_image(folder / "mask0nocc.png", m)
    return d, m


def test_middlebury_folder_without_calib_is_disparity_only(tmp_path):
    d, m = _middlebury_2003(tmp_path)
    src = open_source(tmp_path)
    assert type(src).__name__ == "MiddleburySource" and len(src) == 1
    assert src.rig is None and src.ndisp is None
    assert "without calib.txt" in src.rig_note and str(tmp_path) in src.rig_note
    (pair,) = list(src)
    assert pair.rig is None and pair.left.shape == (20, 30, 3)
    np.testing.assert_array_equal(pair.gt.disparity, d)  # NaN where unknown
    np.testing.assert_array_equal(pair.gt.extra["mask_nonocc"], m)
    assert "doffs" not in pair.gt.extra
    bad = m.copy()
    bad[0, 0] = 7
    write_image(tmp_path / "mask0nocc.png", bad)
    with pytest.raises(DatasetError, match=r"mask0nocc\.png: a MiddEval3 mask holds 0, 128 and 255 only; found \[7\]"):
        src[0]
    (tmp_path / "mask0nocc.png").unlink()
    assert "mask_nonocc" not in open_source(tmp_path)[0].gt.extra


def _P(f, cx, cy, tx):
    return [f, 0, cx, tx, 0, f, cy, 0, 0, 0, 1, 0]


def _line(key, nums):
    return f"{key}: " + " ".join(f"{v:.12e}" for v in nums) + "\n"


def test_kitti_colour_sequence_uses_p2_p3_and_the_colour_camera_pose(tmp_path):
    seq = tmp_path / "sequences" / "04"
    for cam in ("image_2", "image_3"):
        for i in range(2):
            write_image(seq / cam / f"{i:06d}.png", _img(i + 10 * (cam == "image_3"), (24, 40, 3)))
    f = 707.0912
    (seq / "calib.txt").write_text(_line("P0", _P(f, 601.9, 183.1, 0)) + _line("P1", _P(f, 601.9, 183.1, -379.8))
                                   + _line("P2", _P(f, 601.9, 183.1, 46.9)) + _line("P3", _P(f, 601.9, 183.1, -334.1)))
    (seq / "times.txt").write_text("0.0\n0.103\n")
    (tmp_path / "poses").mkdir()
    (tmp_path / "poses" / "04.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n0 0 1 1 0 1 0 0 -1 0 0 2\n")
    src = open_source(tmp_path)
    assert type(src).__name__ == "KittiSource" and len(src) == 2
    assert src.rig.baseline == pytest.approx((46.9 + 334.1) / f, rel=1e-12)
    assert src.rig.cx == pytest.approx(601.9)
    pair = src[1]
    assert pair.left.shape == (24, 40, 3) and pair.timestamp == 0.103
    np.testing.assert_array_equal(pair.right, _img(11, (24, 40, 3)))
    # cam2 sits 46.9 / f to the left of cam0 (x = -0.0663 m in cam0); its world pose follows cam0's
    R = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    np.testing.assert_allclose(pair.gt.T_world_cam[:3, 3], [1, 0, 2] + R @ [-46.9 / f, 0, 0], atol=1e-12)
    np.testing.assert_array_equal(pair.gt.T_world_cam[:3, :3], R)
    np.testing.assert_allclose(src[0].gt.T_world_cam[:3, 3], [-46.9 / f, 0, 0], atol=1e-12)


def test_kitti_without_times_gets_10_hz_and_a_warning(tmp_path):
    from stereoslam.errors import DatasetWarning

    seq = _kitti(tmp_path, n=4)
    (seq / "times.txt").unlink()
    with pytest.warns(DatasetWarning, match=r"00 has no times\.txt: frames taken 0\.1 s apart \(KITTI's 10 Hz\)"):
        src = open_source(seq)
    np.testing.assert_allclose([p.timestamp for p in src], [0.0, 0.1, 0.2, 0.3], rtol=0, atol=1e-15)


def test_kitti_odometry_file_gives_each_pair_its_v_omega(tmp_path):
    seq = _kitti(tmp_path, n=3)
    (tmp_path / "odometry").mkdir()
    # 20 Hz odometry for 10 Hz frames: each frame gets the mean of two samples
    (tmp_path / "odometry" / "00.txt").write_text(
        "# t v omega\n" + "".join(f"{0.05 * k:.6f} {0.1 * k} {-0.01 * k}\n" for k in range(5)))
    odo = [p.gt.extra["odometry"] for p in open_source(seq)]
    np.testing.assert_allclose(odo, [(0.0, 0.0), (0.15, -0.015), (0.35, -0.035)], rtol=1e-12)
    (tmp_path / "odometry" / "00.txt").write_text("0 0 0\n0.1 1 0\n")
    with pytest.raises(DatasetError, match=r"00\.txt covers 0\.000000 to 0\.100000 s but the frames span"):
        open_source(seq)


def _kitti_stereo(train, frames=("000000", "000001"), names=("image_2", "image_3", "disp_occ_0", "disp_noc_0"),
                  calib="calib_cam_to_cam"):
    import cv2

    left, right, occ_dir, noc_dir = names
    raw = {}
    for k, fr in enumerate(frames):
        for side, s in ((left, 0), (right, 1)):
            write_image(train / side / f"{fr}_10.png", _img(3 * k + s, (24, 40, 3)))
        write_image(train / left / f"{fr}_11.png", _img(99, (24, 40, 3)))  # the next frame: not a pair
        write_image(train / right / f"{fr}_11.png", _img(98, (24, 40, 3)))
        occ = np.zeros((24, 40), np.uint16)
        occ[10:, :] = 256 * 7 + 64 + k  # 7.25 px (+ k/256)
        noc = occ.copy()
        noc[10:, :5] = 0  # occluded
        for d, v in ((occ_dir, occ), (noc_dir, noc)):
            if d is not None:
                (train / d).mkdir(parents=True, exist_ok=True)
                cv2.imwrite(str(train / d / f"{fr}_10.png"), v)
        raw[fr] = occ, noc
        if calib == "calib_cam_to_cam":
            f = 721.5377 + k
            (train / calib).mkdir(exist_ok=True)
            (train / calib / f"{fr}.txt").write_text(
                "calib_time: 09-Jan-2012 13:57:47\ncorner_dist: 9.950000e-02\nS_02: 1.392000e+03 5.120000e+02\n"
                + _line("P_rect_02", [f, 0, 609.5593, 44.85728, 0, f, 172.854, 0.2163791, 0, 0, 1, 0.002745884])
                + _line("P_rect_03", [f, 0, 609.5593, -339.5242, 0, f, 172.854, 2.199936, 0, 0, 1, 0.002729905]))
        elif calib == "calib":
            (train / calib).mkdir(exist_ok=True)
            (train / calib / f"{fr}.txt").write_text(
                _line("P0", _P(707.0, 604.0, 180.5, 0)) + _line("P1", _P(707.0, 604.0, 180.5, -379.8))
                + _line("P2", _P(707.0, 604.0, 180.5, 45.0)) + _line("P3", _P(707.0, 604.0, 180.5, -334.0)))
    return raw


def test_kitti_2015_training_folder_is_a_source_with_ground_truth(tmp_path):
    train = tmp_path / "kitti2015" / "training"
    raw = _kitti_stereo(train)
    for spec in (train, tmp_path / "kitti2015"):
        src = open_source(spec)
        assert type(src).__name__ == "KittiStereoSource" and len(src) == 2
        assert [p.name for p in src.left_files] == ["000000_10.png", "000001_10.png"]
    pairs = list(src)
    occ, noc = raw["000001"]
    d = pairs[1].gt.disparity
    np.testing.assert_array_equal(np.isnan(d), occ == 0)
    np.testing.assert_array_equal(d[occ > 0], (7.25 + 1 / 256) * np.ones(int((occ > 0).sum()), np.float32))
    mask = pairs[1].gt.extra["mask_nonocc"]
    np.testing.assert_array_equal(mask, np.where(noc > 0, 255, np.where(occ > 0, 128, 0)))
    np.testing.assert_array_equal(pairs[0].right, _img(1, (24, 40, 3)))
    # each pair has the rig of its calibration file; the source's is the first pair's
    assert pairs[0].rig.f == pytest.approx(721.5377) and pairs[1].rig.f == pytest.approx(722.5377)
    assert src.rig.f == pytest.approx(721.5377) and src.rig.size == (40, 24)
    assert pairs[0].rig.baseline == pytest.approx((44.85728 + 339.5242) / 721.5377, rel=1e-12)
    assert pairs[0].rig.doffs == 0.0 and pairs[0].rig.cy == pytest.approx(172.854)


def test_kitti_2012_names_and_per_frame_calib(tmp_path):
    raw = _kitti_stereo(tmp_path, frames=("000007",), names=("colored_0", "colored_1", "disp_occ", None), calib="calib")
    src = open_source(tmp_path)
    (pair,) = list(src)
    assert pair.rig.baseline == pytest.approx(379.0 / 707.0, rel=1e-12) and pair.rig.cx == 604.0
    np.testing.assert_array_equal(np.isnan(pair.gt.disparity), raw["000007"][0] == 0)
    assert "mask_nonocc" not in pair.gt.extra  # no disp_noc: no mask


def test_kitti_stereo_without_calibration_or_ground_truth(tmp_path):
    testing = tmp_path / "testing"
    _kitti_stereo(testing, frames=("000003",), names=("image_2", "image_3", None, None), calib=None)
    src = open_source(tmp_path)
    assert src.rig is None and "has no KITTI calibration" in src.rig_note
    (pair,) = list(src)
    assert pair.gt is None and pair.rig is None
    # one calib_cam_to_cam.txt above the folder (raw-data style) serves every pair
    (tmp_path / "calib_cam_to_cam.txt").write_text(
        _line("P_rect_02", _P(700.0, 20.0, 12.0, 0.0)) + _line("P_rect_03", _P(700.0, 20.0, 12.0, -378.0)))
    assert open_source(testing).rig.baseline == pytest.approx(0.54, rel=1e-12)
    (tmp_path / "calib_cam_to_cam.txt").write_text(_line("P_rect_02", _P(700.0, 20.0, 12.0, 0.0)))
    with pytest.raises(DatasetError, match=r"calib_cam_to_cam\.txt: missing line 'P3:' \(or 'P_rect_03:'\)"):
        open_source(testing)


def test_kitti_stereo_missing_ground_truth_file_is_named(tmp_path):
    _kitti_stereo(tmp_path)
    (tmp_path / "disp_occ_0" / "000001_10.png").unlink()
    with pytest.raises(DatasetError, match=r"disp_occ_0: ground truth missing for 1 frames, e.g. .*000001_10\.png"):
        open_source(tmp_path)


def _rotz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def test_euroc_ground_truth_is_body_pose_times_T_BS(tmp_path):
    from scipy.spatial.transform import Rotation

    root = _euroc(tmp_path)
    mav = root / "mav0"
    T_BS = np.eye(4)
    T_BS[:3, :3] = Rotation.from_euler("xyz", [-90, 0, -90], degrees=True).as_matrix()  # camera looks along x
    T_BS[:3, 3] = [0.1, 0.02, -0.05]
    for cam, dx in (("cam0", 0.0), ("cam1", 0.11)):
        T = T_BS.copy()
        T[:3, 3] += T_BS[:3, :3] @ [dx, 0, 0]
        y = mav / cam / "sensor.yaml"
        text = y.read_text()
        start, end = text.index("data: [") + 7, text.index("]", text.index("data: ["))
        y.write_text(text[:start] + ", ".join(repr(float(v)) for v in T.ravel()) + text[end:])
    t0 = 1403636579763555584
    rows = ["#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []"]
    for k in range(2):  # ground truth for frames 0 and 1 only
        x, y, z, w = Rotation.from_matrix(_rotz(0.3 * k)).as_quat().tolist()
        rows.append(f"{t0 + k * 50_000_000},{1.0 + k},2.0,0.5,{w!r},{x!r},{y!r},{z!r}")
    (mav / "state_groundtruth_estimate0" / "data.csv").write_text("\n".join(rows) + "\n")
    src = open_source(root)
    assert src.rig.baseline == pytest.approx(0.11)
    pairs = list(src)
    for k in range(2):
        T_world_body = np.eye(4)
        T_world_body[:3, :3] = _rotz(0.3 * k)
        T_world_body[:3, 3] = [1.0 + k, 2.0, 0.5]
        np.testing.assert_allclose(pairs[k].gt.T_world_cam, T_world_body @ T_BS, rtol=0, atol=1e-15)
    assert pairs[2].gt.T_world_cam is None  # 100 ms after the last ground-truth sample


def test_euroc_odometry_file(tmp_path):
    root = _euroc(tmp_path)
    t0 = 1403636579763555584
    (root / "mav0" / "odometry0").mkdir()
    rows = "".join(f"{t0 + k * 50_000_000},{0.1 * k},0.25\n" for k in range(3))
    (root / "mav0" / "odometry0" / "data.csv").write_text("#timestamp [ns],v [m s^-1],omega [rad s^-1]\n" + rows)
    assert [p.gt.extra["odometry"] for p in open_source(root)] == [(0.0, 0.0), (0.1, 0.25), (0.2, 0.25)]


@pytest.mark.filterwarnings("default::stereoslam.errors.DatasetWarning")  # the suite makes warnings errors
def test_cli_prints_a_dataset_warning_as_one_line(tmp_path, capsys):
    from stereoslam.cli.main import main

    seq = _kitti(tmp_path, n=2)
    (seq / "times.txt").unlink()
    assert main(["run", "--stages", "features", "-s", str(seq), "-o", str(tmp_path / "out"), "-n", "1", "-q"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert err == [f"stereoslam: warning: {seq} has no times.txt: frames taken 0.1 s apart (KITTI's 10 Hz)"]

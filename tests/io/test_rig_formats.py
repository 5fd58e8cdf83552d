"""Rig files people have: OpenCV stereo calibrations, ROS camera_info pairs and the package's own,
each written and read back; what rectification writes; one clear line for everything else."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import yaml

from stereoslam.camera.model import Camera, StereoRig
from stereoslam.camera.rectify import rectify_stereo
from stereoslam.cli.main import main
from stereoslam.errors import DatasetError, InputError
from stereoslam.io.rig_formats import read_ros_rig, rectification_matrices
from stereoslam.io.rig_yaml import read_rig, write_camera_info, write_rig
from stereoslam.sim.chessboard import synthetic_rig


@pytest.fixture
def raw_rig():
    return synthetic_rig()  # 640x480, distortion, a few degrees of rotation, 0.12 m


def _cv2_rectify(rig, alpha=0.0):
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(
        rig.left.K, rig.left.dist, rig.right.K, rig.right.dist, rig.size, rig.T_right_left[:3, :3].copy(),
        rig.T_right_left[:3, 3].reshape(3, 1).copy(), flags=cv2.CALIB_ZERO_DISPARITY, alpha=alpha)
    return R1, R2, P1, P2, Q


def _same_rig(a: StereoRig, b: StereoRig, atol_T=0.0):
    assert a.left == b.left and a.right == b.right and a.rectified == b.rectified
    np.testing.assert_allclose(a.T_right_left, b.T_right_left, rtol=0, atol=atol_T)


# ------------------------------------------------------------------ round trips, every format

@pytest.mark.parametrize("suffix", [".yaml", ".xml", ".json"])
def test_opencv_round_trip_raw_and_rectified(tmp_path, raw_rig, suffix):
    for name, rig in (("raw", raw_rig), ("rect", StereoRig.from_rectified(400.0, 160.5, 119.0, 0.12, (320, 240),
                                                                            doffs=3.25))):
        p = write_rig(tmp_path / f"{name}{suffix}", rig, format="opencv")
        back = read_rig(p)
        assert back == rig and back.rectified == rig.rectified
    fs = cv2.FileStorage(str(tmp_path / f"rect{suffix}"), cv2.FILE_STORAGE_READ)
    P2 = fs.getNode("P2").mat()
    np.testing.assert_array_equal(fs.getNode("M2").mat(), rig.right.K)
    np.testing.assert_allclose(P2, [[400, 0, 163.75, -48], [0, 400, 119, 0], [0, 0, 1, 0]], rtol=1e-15)
    np.testing.assert_array_equal(fs.getNode("Q").mat(), rig.Q)
    assert fs.getNode("R1").mat().tolist() == np.eye(3).tolist()
    fs.release()


def test_ros_pair_round_trip_raw_and_rectified(tmp_path, raw_rig):
    back = read_rig(write_rig(tmp_path / "raw", raw_rig, format="ros"))
    _same_rig(back, raw_rig, atol_T=1e-12)
    assert not back.rectified
    rect = StereoRig.from_rectified(400.0, 160.5, 119.0, 0.12, (320, 240), doffs=3.25)
    assert read_rig(write_rig(tmp_path / "rect", rect, format="ros")) == rect
    assert read_rig(f"{tmp_path / 'rect' / 'left.yaml'},{tmp_path / 'rect' / 'right.yaml'}") == rect


def test_own_format_round_trip_and_bad_format(tmp_path, raw_rig):
    assert read_rig(write_rig(tmp_path / "own.yaml", raw_rig)) == raw_rig
    with pytest.raises(InputError, match="one of stereoslam, opencv, ros; got 'kalibr'"):
        write_rig(tmp_path / "k.yaml", raw_rig, format="kalibr")
    with pytest.raises(InputError, match="stores no rectification"):
        write_rig(tmp_path / "k.yaml", raw_rig, rectification=rectify_stereo(raw_rig, compute_maps=False))


# ------------------------------------------------------------------ files other tools wrote

def _stereo_calib_file(path, rig, size_node=None):
    """What OpenCV's stereo_calib sample saves (no image size), optionally with a size node."""
    R1, R2, P1, P2, Q = _cv2_rectify(rig, alpha=1.0)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for k, v in (("M1", rig.left.K), ("D1", rig.left.dist.reshape(1, 5)), ("M2", rig.right.K),
                 ("D2", rig.right.dist.reshape(1, 5)), ("R", rig.T_right_left[:3, :3].copy()),
                 ("T", rig.T_right_left[:3, 3].reshape(3, 1).copy()), ("R1", R1), ("R2", R2), ("P1", P1),
                 ("P2", P2), ("Q", Q)):
        fs.write(k, v)
    if size_node is not None:
        fs.write(size_node, np.array(rig.size, np.float64).reshape(1, 2))
    fs.release()
    return path


def test_opencv_stereo_calib_and_ros_pair_open_as_the_same_rig(tmp_path, raw_rig):
    """The must-show: a stereo_calib YAML and a ROS camera_info pair (R, P from cv2.stereoRectify) of
    one calibration open as rigs with the same matrices."""
    calib = _stereo_calib_file(tmp_path / "stereo_calib.yml", raw_rig)
    with pytest.raises(DatasetError, match="stereo_calib.yml: no image size .image_width and image_height"):
        read_rig(calib)
    from_cv = read_rig(calib, size=raw_rig.size)
    assert from_cv == raw_rig
    R1, R2, P1, P2, _ = _cv2_rectify(raw_rig)
    write_camera_info(tmp_path / "left.yaml", raw_rig.left, R1, P1, name="narrow_stereo/left")
    write_camera_info(tmp_path / "right.yaml", raw_rig.right, R2, P2, name="narrow_stereo/right")
    from_ros = read_rig(f"{tmp_path / 'left.yaml'},{tmp_path / 'right.yaml'}")
    # T_right_left = [R_r^T R_l | R_r^T (Tx, 0, 0)] recovers OpenCV's R, T
    _same_rig(from_ros, from_cv, atol_T=1e-12)
    _same_rig(read_rig(tmp_path), from_cv, atol_T=1e-12)  # the folder holding left.yaml, right.yaml
    # images already rectified (the caller says so): the rig of the P matrices
    rect = read_ros_rig(tmp_path, rectified=True)
    assert rect.rectified and rect.f == P1[0, 0] and rect.baseline == pytest.approx(-P2[0, 3] / P2[0, 0], rel=1e-15)
    assert (rect.cx, rect.cy, rect.doffs) == (P1[0, 2], P1[1, 2], 0.0)


def test_opencv_size_nodes_and_the_split_sample_files(tmp_path, raw_rig):
    assert read_rig(_stereo_calib_file(tmp_path / "a.yml", raw_rig, "imageSize")) == raw_rig
    with pytest.raises(DatasetError, match="the file says 640x480 but size=.320, 240. was passed"):
        read_rig(tmp_path / "a.yml", size=(320, 240))
    # OpenCV's sample saves intrinsics.yml and extrinsics.yml; a folder or "A,B" of them is one rig
    fs = cv2.FileStorage(str(tmp_path / "intrinsics.yml"), cv2.FILE_STORAGE_WRITE)
    for k, v in (("M1", raw_rig.left.K), ("D1", raw_rig.left.dist), ("M2", raw_rig.right.K),
                 ("D2", raw_rig.right.dist)):
        fs.write(k, v)
    fs.release()
    fs = cv2.FileStorage(str(tmp_path / "extrinsics.yml"), cv2.FILE_STORAGE_WRITE)
    fs.write("R", raw_rig.T_right_left[:3, :3].copy())
    fs.write("T", raw_rig.T_right_left[:3, 3].copy())
    fs.release()
    assert read_rig(tmp_path, size=(640, 480)) == raw_rig
    assert read_rig(f"{tmp_path / 'intrinsics.yml'},{tmp_path / 'extrinsics.yml'}", size=(640, 480)) == raw_rig
    with pytest.raises(DatasetError, match="missing fields R, T"):
        read_rig(tmp_path / "intrinsics.yml", size=(640, 480))


def test_millimetre_baseline_is_warned_about(tmp_path, raw_rig):
    T = raw_rig.T_right_left.copy()
    T[:3, 3] *= 1000
    write_rig(tmp_path / "mm.yml", StereoRig(raw_rig.left, raw_rig.right, T), format="opencv")
    with pytest.warns(UserWarning, match="baseline .T. is 120.1, read as metres"):
        assert read_rig(tmp_path / "mm.yml").baseline == pytest.approx(120.07, abs=0.01)


# ------------------------------------------------------------------ one clear line for the rest

def test_one_camera_and_non_rig_files_give_one_clear_line(tmp_path, raw_rig):
    one = write_camera_info(tmp_path / "cam.yaml", raw_rig.left)  # what `calibrate` writes for one camera
    with pytest.raises(DatasetError, match="cam.yaml holds one camera's calibration; a stereo rig needs both"):
        read_rig(one)
    (tmp_path / "empty.yaml").write_text("")
    (tmp_path / "bin.yaml").write_bytes(bytes(range(256)) * 4)
    (tmp_path / "broken.yaml").write_text("%YAML:1.0\n---\nM1: [1,\n")
    (tmp_path / "conf.yaml").write_text("speed: 3\n")
    for name, msg in (("empty.yaml", "empty.yaml is empty"), ("bin.yaml", "bin.yaml is a binary file"),
                      ("broken.yaml", "broken.yaml: not a readable YAML, XML or JSON rig file .line 3"),
                      ("conf.yaml", "conf.yaml is no stereo rig file .its fields: speed.")):
        with pytest.raises(DatasetError, match=msg):
            read_rig(tmp_path / name)
    with pytest.raises(DatasetError, match="folder without left.yaml and right.yaml"):
        read_rig(tmp_path)


def test_swapped_pair_fisheye_and_rational_polynomial(tmp_path, raw_rig):
    folder = write_rig(tmp_path / "pair", raw_rig, format="ros")
    with pytest.raises(DatasetError, match="left camera's P.0, 3. is -6.*give the left camera first"):
        read_rig(f"{folder / 'right.yaml'},{folder / 'left.yaml'}")
    doc = yaml.safe_load((folder / "left.yaml").read_text())
    (folder / "left.yaml").write_text(yaml.safe_dump({**doc, "distortion_model": "equidistant"}))
    with pytest.raises(DatasetError, match="'equidistant' .fisheye. is not supported"):
        read_rig(folder)
    # 8 coefficients: read when k4..k6 are zero, refused (not cut off) when they are not
    for k456, ok in (([0.0, 0.0, 0.0], True), ([0.0, 0.0, 0.5], False)):
        d8 = {"rows": 1, "cols": 8, "data": doc["distortion_coefficients"]["data"] + k456}
        (folder / "left.yaml").write_text(yaml.safe_dump(
            {**doc, "distortion_model": "rational_polynomial", "distortion_coefficients": d8}))
        if ok:
            _same_rig(read_rig(folder), raw_rig, atol_T=1e-12)
        else:
            with pytest.raises(DatasetError, match="8 distortion coefficients with k4.. not zero"):
                read_rig(folder)


def test_cli_rig_option_with_one_camera_file_is_one_line(tmp_path, capsys, raw_rig):
    write_camera_info(tmp_path / "cam.yaml", raw_rig.left)
    rc = main(["rectify", "--rig", str(tmp_path / "cam.yaml"), "sim:room?frames=1&size=64x48", "-o",
               str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "holds one camera's calibration" in err


# ------------------------------------------------------------------ what rectification writes

def test_rectification_matrices_mean_what_opencv_means(raw_rig):
    """P1 = [K|0], P2 = [K|K(-B,0,0)]: cv2.triangulatePoints and the Q matrix recover the points
    that R1 puts into the rectified frame, for both methods; the opencv method equals cv2's own."""
    X_left = np.random.default_rng(3).uniform([-0.5, -0.4, 1.0], [0.5, 0.4, 4.0], (30, 3))
    for method in ("fusiello", "opencv"):
        rect = rectify_stereo(raw_rig, method=method, alpha=0.0, compute_maps=False)
        K, B = rect.rig.left.K, rect.rig.baseline
        np.testing.assert_array_equal(rect.P1, np.hstack([K, np.zeros((3, 1))]))
        np.testing.assert_allclose(rect.P2, np.hstack([K, K @ np.array([[-B], [0], [0]])]), rtol=1e-15)
        X_rect = X_left @ rect.R1.T
        X_rr = (X_left @ raw_rig.T_right_left[:3, :3].T + raw_rig.T_right_left[:3, 3]) @ rect.R2.T
        np.testing.assert_allclose(X_rr, X_rect - [B, 0, 0], atol=1e-12)  # rectified right = left - B x
        uvl = X_rect @ K.T
        uvr = X_rr @ K.T
        uvl, uvr = uvl[:, :2] / uvl[:, 2:], uvr[:, :2] / uvr[:, 2:]
        Xh = cv2.triangulatePoints(rect.P1, rect.P2, uvl.T, uvr.T)
        np.testing.assert_allclose((Xh[:3] / Xh[3]).T, X_rect, atol=1e-9)
        XYZW = np.column_stack([uvl, uvl[:, 0] - uvr[:, 0], np.ones(30)]) @ rect.Q.T
        np.testing.assert_allclose(XYZW[:, :3] / XYZW[:, 3:], X_rect, atol=1e-9)
    R1, R2, P1, P2, Q = _cv2_rectify(raw_rig)
    for ours, theirs in zip((rect.R1, rect.R2, rect.P1, rect.P2, rect.Q), (R1, R2, P1, P2, Q), strict=True):
        np.testing.assert_allclose(ours, theirs, atol=1e-9)
    m = rectification_matrices(raw_rig)  # what the ROS writer uses when given no rectification
    for k, theirs in zip(("R1", "R2", "P1", "P2", "Q"), (R1, R2, P1, P2, Q), strict=True):
        np.testing.assert_array_equal(m[k], theirs)


def test_rectify_cli_writes_r1_r2_p1_p2_q(tmp_path, capsys, raw_rig):
    write_rig(tmp_path / "rig.yaml", raw_rig)
    rc = main(["rectify", "--rig", str(tmp_path / "rig.yaml"), "sim:room?frames=2&size=640x480", "-o",
               str(tmp_path / "out"), "--json", "-q", "--max-frames", "1"])
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    out = tmp_path / "out"
    meta = json.loads((out / "rectify.json").read_text())
    assert printed == meta and meta["pairs"] == 1 and len(list((out / "left").glob("*.png"))) == 1
    rect = rectify_stereo(raw_rig, compute_maps=False)
    fs = cv2.FileStorage(str(out / "stereo_calib.yaml"), cv2.FILE_STORAGE_READ)
    for k in ("R1", "R2", "P1", "P2", "Q"):
        np.testing.assert_array_equal(np.array(meta[k]), getattr(rect, k))
        np.testing.assert_array_equal(fs.getNode(k).mat(), getattr(rect, k))
    fs.release()
    assert read_rig(out / "stereo_calib.yaml") == raw_rig
    assert read_rig(out / "rig_rectified.yaml") == rect.rig
    _same_rig(read_rig(out / "camera_info"), raw_rig, atol_T=1e-12)
    assert read_rig(out / "camera_info", rectified=True) == rect.rig  # the rectified images' rig


def test_camera_info_reader_keeps_its_messages(tmp_path):
    cam = Camera.from_intrinsics(300.0, 300.0, 160.0, 120.0, (320, 240))
    (tmp_path / "bad.yaml").write_text("image_width: 3\ncamera_matrix: {rows: 3, cols: 3, data: [1, 2]}\n")
    with pytest.raises(DatasetError, match="missing fields image_height, distortion_coefficients"):
        read_rig(f"{write_camera_info(tmp_path / 'ok.yaml', cam)},{tmp_path / 'bad.yaml'}")

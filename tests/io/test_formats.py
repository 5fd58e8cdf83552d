"""Round trips of every file format, and their bad-input errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import DatasetError, InputError
from stereoslam.io.colormap import colorize_disparity, write_disparity_png
from stereoslam.io.images import read_image, write_image
from stereoslam.io.pfm import read_disparity, read_pfm, write_disparity, write_pfm
from stereoslam.io.ply import PlyWriter, read_ply, write_ply
from stereoslam.io.rig_yaml import read_camera_info, read_rig, write_camera_info, write_rig
from stereoslam.io.tum import TumWriter, read_tum, write_tum


@pytest.mark.parametrize("suffix", [".png", ".pgm", ".ppm", ".bmp"])
def test_image_round_trip_lossless(tmp_path, suffix):
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (13, 17, 3), dtype=np.uint8)
    if suffix == ".pgm":
        img = img[..., 0].copy()
    p = write_image(tmp_path / f"a{suffix}", img)
    back = read_image(p)
    assert back.dtype == np.uint8
    np.testing.assert_array_equal(back, img)


def test_image_rgb_order_and_jpeg(tmp_path):
    img = np.zeros((16, 16, 3), np.uint8)
    img[..., 0] = 200  # red
    write_image(tmp_path / "r.jpg", img)
    back = read_image(tmp_path / "r.jpg", mode="rgb")
    assert abs(int(back[..., 0].mean()) - 200) <= 3 and back[..., 2].mean() < 5
    assert read_image(tmp_path / "r.jpg", mode="gray").ndim == 2


def test_image_errors(tmp_path):
    with pytest.raises(DatasetError, match="not found"):
        read_image(tmp_path / "missing.png")
    (tmp_path / "junk.png").write_bytes(b"not an image")
    with pytest.raises(DatasetError, match="junk.png"):
        read_image(tmp_path / "junk.png")
    with pytest.raises(InputError, match="uint8"):
        write_image(tmp_path / "f.png", np.zeros((4, 4), np.float32))


@pytest.mark.parametrize("little", [True, False])
@pytest.mark.parametrize("shape", [(7, 5), (4, 6, 3)])
def test_pfm_round_trip(tmp_path, little, shape):
    rng = np.random.default_rng(1)
    a = rng.normal(size=shape).astype(np.float32)
    a.flat[3] = np.inf
    write_pfm(tmp_path / "a.pfm", a, little_endian=little)
    np.testing.assert_array_equal(read_pfm(tmp_path / "a.pfm", raw=True), a)
    b = a.copy()
    b.flat[3] = np.nan  # the API's invalid value
    np.testing.assert_array_equal(read_pfm(tmp_path / "a.pfm"), b)


def test_pfm_layout_is_middlebury(tmp_path):
    # Rows bottom to top, negative scale = little-endian: check the bytes themselves.
    a = np.array([[1, 2], [3, 4]], np.float32)
    write_pfm(tmp_path / "a.pfm", a)
    raw = (tmp_path / "a.pfm").read_bytes()
    assert raw.startswith(b"Pf\n2 2\n-1.0\n")
    body = np.frombuffer(raw[len(b"Pf\n2 2\n-1.0\n"):], "<f4")
    np.testing.assert_array_equal(body, [3, 4, 1, 2])


def test_disparity_pfm_nan_inf(tmp_path):
    d = np.array([[1.5, np.nan], [np.nan, 3.0]], np.float32)
    write_disparity(tmp_path / "d.pfm", d)
    assert np.isinf(read_pfm(tmp_path / "d.pfm", raw=True)).sum() == 2
    assert np.isnan(read_pfm(tmp_path / "d.pfm")).sum() == 2
    np.testing.assert_array_equal(read_disparity(tmp_path / "d.pfm"), d)


def test_pfm_truncated_and_bad_header(tmp_path):
    write_pfm(tmp_path / "a.pfm", np.ones((10, 10), np.float32))
    raw = (tmp_path / "a.pfm").read_bytes()
    (tmp_path / "t.pfm").write_bytes(raw[:-8])
    with pytest.raises(DatasetError, match=r"t\.pfm is truncated"):
        read_pfm(tmp_path / "t.pfm")
    (tmp_path / "b.pfm").write_bytes(b"P5\n1 1\n255\n\x00")
    with pytest.raises(DatasetError, match="not a PFM"):
        read_pfm(tmp_path / "b.pfm")


def test_colormap(tmp_path):
    d = np.linspace(0, 10, 50, dtype=np.float32).reshape(5, 10)
    d[0, 0] = np.nan
    rgb = colorize_disparity(d, 0, 10)
    assert rgb.shape == (5, 10, 3) and rgb.dtype == np.uint8
    assert rgb[0, 0].tolist() == [0, 0, 0]
    assert not np.array_equal(rgb[1, 0], rgb[4, 9])  # low and high map to different colours
    p = write_disparity_png(tmp_path / "d.png", d, colorbar=False)
    assert read_image(p).shape == (5, 10, 3)
    p2 = write_disparity_png(tmp_path / "dbar.png", d, colorbar=True)
    assert read_image(p2).shape[1] > 10  # a figure with a bar, larger than the map


def test_ply_round_trip_and_plyfile(tmp_path):
    plyfile = pytest.importorskip("plyfile")
    rng = np.random.default_rng(2)
    xyz = rng.normal(size=(100, 3)).astype(np.float32)
    rgb = rng.integers(0, 256, (100, 3), dtype=np.uint8)
    write_ply(tmp_path / "c.ply", xyz, rgb)
    x2, c2 = read_ply(tmp_path / "c.ply")
    np.testing.assert_array_equal(x2, xyz)
    np.testing.assert_array_equal(c2, rgb)
    v = plyfile.PlyData.read(str(tmp_path / "c.ply"))["vertex"]
    np.testing.assert_array_equal(np.stack([v["x"], v["y"], v["z"]], 1), xyz)
    np.testing.assert_array_equal(v["red"], rgb[:, 0])


def test_ply_writer_valid_after_every_append(tmp_path):
    plyfile = pytest.importorskip("plyfile")
    w = PlyWriter(tmp_path / "s.ply")
    total = []
    for k in range(3):
        pts = np.full((k + 2, 3), k, np.float32)
        w.append(pts)
        total.append(pts)
        # a reader in the middle of the run sees every point so far
        xyz, rgb = read_ply(tmp_path / "s.ply")
        np.testing.assert_array_equal(xyz, np.concatenate(total))
        assert rgb is None
        assert plyfile.PlyData.read(str(tmp_path / "s.ply"))["vertex"].count == len(xyz)
    w.close()
    with PlyWriter(tmp_path / "x.ply") as w2, pytest.raises(InputError, match="with_rgb"):
        w2.append(np.zeros((1, 3)), rgb=np.zeros((1, 3), np.uint8))
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        write_ply(tmp_path / "y.ply", np.zeros((4, 2)))


def _random_poses(n, seed=3):
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    T[:, :3, 3] = rng.normal(size=(n, 3))
    return T


def test_tum_round_trip_and_evo(tmp_path):
    T = _random_poses(20)
    t = np.arange(20) * 0.1 + 1e9
    write_tum(tmp_path / "a.txt", t, T)
    t2, T2 = read_tum(tmp_path / "a.txt")
    np.testing.assert_allclose(t2, t, atol=1e-6)
    np.testing.assert_allclose(T2, T, atol=1e-7)
    evo_fi = pytest.importorskip("evo.tools.file_interface")
    traj = evo_fi.read_tum_trajectory_file(str(tmp_path / "a.txt"))
    np.testing.assert_allclose(traj.poses_se3[5], T[5], atol=1e-7)


def test_tum_writer_flushes_each_pose(tmp_path):
    T = _random_poses(3)
    w = TumWriter(tmp_path / "w.txt")
    w.write(0.0, T[0])
    w.write(0.1, T[1])
    t, T_back = read_tum(tmp_path / "w.txt")  # read while still open: nothing lost
    assert len(t) == 2
    np.testing.assert_allclose(T_back[1], T[1], atol=1e-7)
    w.close()
    (tmp_path / "bad.txt").write_text("0 1 2 3\n")
    with pytest.raises(DatasetError, match="8 numbers"):
        read_tum(tmp_path / "bad.txt")


def _rig():
    left = Camera.from_intrinsics(500.0, 501.0, 320.5, 240.25, (640, 480), [-0.1, 0.01, 1e-4, -2e-4, 0.001])
    right = Camera.from_intrinsics(499.0, 500.0, 319.0, 241.0, (640, 480), [-0.09, 0.02, 0, 0, 0])
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [0.01, -0.02, 0.005]).as_matrix()
    T[:3, 3] = [-0.12, 0.001, 0.002]
    return StereoRig(left, right, T)


def test_rig_yaml_read_by_cv2_filestorage(tmp_path):
    rig = _rig()
    p = write_rig(tmp_path / "rig.yaml", rig)
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    np.testing.assert_array_equal(fs.getNode("K1").mat(), rig.left.K)
    np.testing.assert_array_equal(fs.getNode("D2").mat().ravel(), rig.right.dist)
    np.testing.assert_array_equal(fs.getNode("R").mat(), rig.T_right_left[:3, :3])
    np.testing.assert_array_equal(fs.getNode("T").mat().ravel(), rig.T_right_left[:3, 3])
    assert int(fs.getNode("image_width").real()) == 640
    fs.release()
    assert read_rig(p) == rig


def test_rectified_rig_yaml_round_trip(tmp_path):
    rig = StereoRig.from_rectified(400.0, 160.0, 120.0, 0.12, (320, 240))
    back = read_rig(write_rig(tmp_path / "r.yaml", rig))
    assert back == rig and back.rectified
    np.testing.assert_array_equal(back.Q, rig.Q)


def test_rig_yaml_missing_fields(tmp_path):
    fs = cv2.FileStorage(str(tmp_path / "m.yaml"), cv2.FILE_STORAGE_WRITE)
    fs.write("K1", np.eye(3))
    fs.release()
    with pytest.raises(DatasetError, match="missing fields image_width, image_height, D1"):
        read_rig(tmp_path / "m.yaml")


def test_camera_info_round_trip(tmp_path):
    rig = _rig()
    P = np.hstack([rig.left.K, np.array([[-60.0], [0], [0]])])
    write_camera_info(tmp_path / "ci.yaml", rig.left, R=rig.T_right_left[:3, :3], P=P, name="left")
    cam, R, P2 = read_camera_info(tmp_path / "ci.yaml")
    assert cam == rig.left
    np.testing.assert_array_equal(R, rig.T_right_left[:3, :3])
    np.testing.assert_array_equal(P2, P)
    (tmp_path / "bad.yaml").write_text("image_width: 3\n")
    with pytest.raises(DatasetError, match="missing fields image_height"):
        read_camera_info(tmp_path / "bad.yaml")

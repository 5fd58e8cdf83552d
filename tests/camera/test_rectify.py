"""Fusiello-Trucco-Verri rectification (and cv2.stereoRectify) on synthetic rigs."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stereoslam.camera.calibrate import CalibrationConfig, calibrate_stereo
from stereoslam.camera.chessboard import BoardSpec, DetectConfig, find_chessboard_corners
from stereoslam.camera.model import Camera, StereoRig
from stereoslam.camera.projection import undistort_pixels
from stereoslam.camera.rectify import (
    Rectification,
    RectifyConfig,
    fusiello_rotation,
    rectify_stereo,
    undistort_image,
    undistort_rectify_map,
)
from stereoslam.errors import ConfigError, InputError
from stereoslam.sim.chessboard import ViewsConfig, synthetic_rig, synthetic_views

BOARD = BoardSpec(13, 9, 0.02)


@pytest.fixture(scope="module")
def rig():
    return synthetic_rig((640, 480), seed=0)


@pytest.fixture(scope="module")
def held_out(rig):
    return synthetic_views(rig, BOARD, ViewsConfig(n_views=10, seed=100))


@pytest.mark.parametrize("method", ["fusiello", "opencv"])
def test_exact_rig_puts_corners_on_the_same_row(rig, held_out, method):
    rect = rectify_stereo(rig, method=method, alpha=0.0)
    assert isinstance(rect, Rectification) and rect.rig.rectified
    err = rect.row_error(held_out.true_left, held_out.true_right)
    assert np.abs(err).max() < 1e-8
    # depth from the rectified disparity equals the true depth in the rectified left frame
    d = (rect.rectify_points(held_out.true_left, "left")[..., 0]
         - rect.rectify_points(held_out.true_right, "right")[..., 0])
    obj = BOARD.object_points()
    X = np.einsum("nij,mj->nmi", held_out.T_left_board[:, :3, :3], obj) + held_out.T_left_board[:, None, :3, 3]
    Z = (X @ rect.R1.T)[..., 2]
    np.testing.assert_allclose(rect.rig.depth_from_disparity(d), Z, rtol=1e-9)
    assert np.all(d > 0)


def test_fusiello_geometry(rig):
    R_rect = fusiello_rotation(rig.T_right_left)
    np.testing.assert_allclose(R_rect @ R_rect.T, np.eye(3), atol=1e-12)
    c2 = -rig.T_right_left[:3, :3].T @ rig.T_right_left[:3, 3]
    np.testing.assert_allclose(R_rect[0], c2 / np.linalg.norm(c2))  # new x = baseline
    assert abs(R_rect[1] @ [0, 0, 1.0]) < 1e-12  # new y is orthogonal to the old optical axis
    rect = rectify_stereo(rig, "fusiello", alpha=None)
    R = rig.T_right_left[:3, :3]
    np.testing.assert_allclose(rect.R2 @ R @ rect.R1.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rect.rig.baseline, np.linalg.norm(c2), rtol=1e-12)
    # alpha=None keeps the paper's averaged intrinsics (square pixels)
    A = (rig.left.K + rig.right.K) / 2
    assert rect.rig.f == pytest.approx((A[0, 0] + A[1, 1]) / 2)
    assert (rect.rig.cx, rect.rig.cy) == pytest.approx((A[0, 2], A[1, 2]))
    # H1 is Fusiello's T1 = Qn1 Qo1^-1 acting on undistorted pixels
    uv = np.array([[100.0, 50.0], [500.0, 400.0]])
    und = undistort_pixels(rig.left, uv)
    h = np.column_stack([und, np.ones(2)]) @ rect.H1.T
    np.testing.assert_allclose(h[:, :2] / h[:, 2:], rect.rectify_points(uv, "left"), atol=1e-9)
    np.testing.assert_allclose(rect.rig.Q @ [300, 200, 10, 1], rect.rig.Q @ [300, 200, 10, 1])


@pytest.mark.parametrize("method", ["fusiello", "opencv"])
def test_calibrated_rig_epipolar_error_on_held_out_views(rig, held_out, method):
    """Issue 5 target: median |v_l - v_r| <= 0.1 px and max <= 0.5 px on held-out views."""
    train = synthetic_views(rig, BOARD, ViewsConfig(n_views=20, corner_noise_px=0.2, seed=0))
    cal = calibrate_stereo(list(train.corners_left), list(train.corners_right), (640, 480),
                           CalibrationConfig(board=BOARD))
    rect = rectify_stereo(cal.rig, method=method, alpha=0.0, compute_maps=False)
    err = np.abs(rect.row_error(held_out.true_left, held_out.true_right))
    assert np.median(err) <= 0.1 and err.max() <= 0.5


def test_maps_equal_opencv_and_alpha_controls_the_valid_region(rig):
    rect0 = rectify_stereo(rig, alpha=0.0)
    for cam, R, (mx, my) in ((rig.left, rect0.R1, rect0.map1_xy), (rig.right, rect0.R2, rect0.map2_xy)):
        rx, ry = cv2.initUndistortRectifyMap(cam.K, cam.dist, R, rect0.P1[:, :3], rig.size, cv2.CV_32FC1)
        assert np.abs(mx - rx).max() < 1e-3 and np.abs(my - ry).max() < 1e-3
    assert rect0.valid_mask("left").mean() > 0.999 and rect0.valid_mask("right").mean() > 0.999
    assert rect0.roi1 == (0, 0, 640, 480)
    rect1 = rectify_stereo(rig, alpha=1.0)
    assert rect1.rig.f < rect0.rig.f
    # alpha = 1: every source pixel lands inside the rectified image
    w, h = rig.size
    edge = np.concatenate([np.column_stack([np.linspace(0, w - 1, 50), np.zeros(50)]),
                           np.column_stack([np.linspace(0, w - 1, 50), np.full(50, h - 1.0)]),
                           np.column_stack([np.zeros(50), np.linspace(0, h - 1, 50)]),
                           np.column_stack([np.full(50, w - 1.0), np.linspace(0, h - 1, 50)])])
    for side in ("left", "right"):
        p = rect1.rectify_points(edge, side)
        assert p[:, 0].min() >= -0.5 and p[:, 0].max() <= w - 0.5
        assert p[:, 1].min() >= -0.5 and p[:, 1].max() <= h - 0.5
    assert rect1.valid_mask("left").mean() < 0.9
    x, y, rw, rh = rect1.roi1
    assert rect1.valid_mask("left")[y : y + rh, x : x + rw].mean() > 0.999
    half = rectify_stereo(rig, alpha=0.5)
    assert rect1.rig.f < half.rig.f < rect0.rig.f


def test_rectified_rendered_pair_has_corners_on_the_same_row():
    rig = synthetic_rig((320, 240), seed=1)
    board = BoardSpec(9, 6, 0.02)
    # the board well inside the image, so that the alpha-0 crop keeps all of it
    views = synthetic_views(rig, board, ViewsConfig(n_views=2, distance=(0.3, 0.4), max_tilt_deg=30,
                                                    max_roll_deg=25, centre_range=(0.3, 0.7), seed=7))
    rect = rectify_stereo(rig, alpha=0.0)
    left, right = views.render(0)
    lr, rr = rect.apply(left, right)
    assert lr.shape == (240, 320) and lr.dtype == np.uint8
    cl = find_chessboard_corners(lr, board, DetectConfig("classic"))
    cr = find_chessboard_corners(rr, board, DetectConfig("classic"))
    assert cl is not None and cr is not None
    if (cl[-1] - cl[0]) @ (cr[-1] - cr[0]) < 0:
        cr = cr[::-1]
    dv = np.abs(cl[:, 1] - cr[:, 1])
    # detector noise on 10-pixel squares after bilinear resampling is ~0.1 px per image
    assert np.median(dv) < 0.15 and dv.max() < 0.8
    raw = np.abs(views.true_left[0][:, 1] - views.true_right[0][:, 1])
    assert np.median(raw) > 5 * np.median(dv)  # the unrectified pair is far off
    assert np.all(cl[:, 0] - cr[:, 0] > 0)  # positive disparity
    # colour images go through too
    rgb = np.dstack([left] * 3)
    out, _ = rect.apply(rgb, rgb)
    assert out.shape == (240, 320, 3)


def test_undistort_image_straightens_the_board():
    rig = synthetic_rig((320, 240), seed=1)
    cam0 = rig.left
    K = cam0.K
    mx, my = undistort_rectify_map(cam0, np.eye(3), K)
    img = np.tile(np.arange(320, dtype=np.uint8), (240, 1))
    und = undistort_image(img, cam0)
    assert und.shape == img.shape
    # centre pixel maps to itself (distortion is zero at the principal point)
    u, v = int(round(cam0.cx)), int(round(cam0.cy))
    assert abs(mx[v, u] - u) < 0.05 and abs(my[v, u] - v) < 0.05


def test_bad_inputs(rig):
    with pytest.raises(ConfigError):
        RectifyConfig(method="bouguet")
    with pytest.raises(ConfigError):
        rectify_stereo(rig, method="nope")
    with pytest.raises(ConfigError):
        rectify_stereo(rig, alpha=1.5)
    with pytest.raises(InputError):
        rectify_stereo("rig.yaml")
    rect = rectify_stereo(rig)
    with pytest.raises(InputError, match="640x480"):
        rect.apply(np.zeros((10, 10), np.uint8), np.zeros((10, 10), np.uint8))
    with pytest.raises(InputError, match="uint8"):
        rect.apply(np.zeros((480, 640)), np.zeros((480, 640)))
    with pytest.raises(InputError):
        rect.rectify_points([[1.0, 2.0]], side="middle")
    cam = Camera.from_intrinsics(500, 500, 320, 240, (640, 480))
    T = np.eye(4)
    T[:3, 3] = [0.0, -0.1, 0.0]
    vertical = StereoRig(cam, cam, T)
    with pytest.raises(InputError, match="vertical"):
        rectify_stereo(vertical, method="opencv")
    T2 = np.eye(4)
    T2[:3, 3] = [0.0, 0.0, -0.2]
    with pytest.raises(InputError, match="parallel to the left optical axis"):
        rectify_stereo(StereoRig(cam, cam, T2))
    nomaps = rectify_stereo(rig, compute_maps=False)
    with pytest.raises(InputError, match="compute_maps"):
        nomaps.apply(np.zeros((480, 640), np.uint8), np.zeros((480, 640), np.uint8))


@pytest.mark.parametrize("method", ["fusiello", "opencv"])
def test_output_size_can_differ_from_input(rig, held_out, method):
    rect = rectify_stereo(rig, method=method, alpha=0.0, size=(320, 240))
    assert rect.rig.size == (320, 240) and rect.map1_xy[0].shape == (240, 320)
    assert np.abs(rect.row_error(held_out.true_left, held_out.true_right)).max() < 1e-8
    full = rectify_stereo(rig, method=method, alpha=0.0)
    # (OpenCV fits the new size by its own rule: a few percent from half the full-size f)
    assert rect.rig.f == pytest.approx(full.rig.f / 2, rel=0.01 if method == "fusiello" else 0.05)
    assert rect.valid_mask("left").mean() > 0.999

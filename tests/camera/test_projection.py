"""Projection / distortion model against OpenCV and a plain numpy reference."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stereoslam.camera import _kernels
from stereoslam.camera.model import Camera
from stereoslam.camera.projection import (
    UndistortConfig,
    distort_points,
    project_points,
    undistort_pixels,
    undistort_points,
    unproject,
)
from stereoslam.errors import ConfigError, InputError

DIST = [-0.28, 0.09, 0.0012, -0.0008, -0.012]


@pytest.fixture(scope="module")
def cam():
    return Camera.from_intrinsics(521.3, 517.9, 322.4, 238.7, (640, 480), dist=DIST)


def _distort_ref(xy, d):
    """Plain numpy OpenCV model (reference for the kernel)."""
    k1, k2, p1, p2, k3 = d
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    rad = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    return np.column_stack([x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                            y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y])


def _grid(w=640, h=480, step=1):
    u, v = np.meshgrid(np.arange(0, w, step, dtype=np.float64), np.arange(0, h, step, dtype=np.float64))
    return np.column_stack([u.ravel(), v.ravel()])


def test_distort_kernel_equals_numpy_reference():
    xy = np.random.default_rng(1).uniform(-0.7, 0.7, (5000, 2))
    d = np.asarray(DIST, float)
    np.testing.assert_allclose(_kernels.distort_normalized(xy, d), _distort_ref(xy, d), rtol=0, atol=1e-15)


def test_project_points_equals_opencv(cam):
    rng = np.random.default_rng(0)
    n = 20000
    X = np.column_stack([rng.uniform(-0.65, 0.65, n), rng.uniform(-0.5, 0.5, n), np.ones(n)])
    X *= rng.uniform(0.3, 8.0, (n, 1))
    ref, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), cam.K, cam.dist)
    uv = project_points(cam, X)
    assert np.abs(uv - ref[:, 0]).max() < 1e-6


def test_project_points_keeps_leading_shape_and_marks_points_behind(cam):
    X = np.array([[[0.0, 0.0, 1.0], [0.1, 0.2, -1.0]]])
    uv = project_points(cam, X)
    assert uv.shape == (1, 2, 2)
    np.testing.assert_allclose(uv[0, 0], [cam.cx, cam.cy])
    assert np.all(np.isnan(uv[0, 1]))


def test_undistort_points_equals_converged_opencv_over_whole_image(cam):
    pix = _grid()
    xy = undistort_points(cam, pix)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    ref = cv2.undistortPoints(pix.reshape(-1, 1, 2), cam.K, cam.dist, criteria=crit)[:, 0]
    # compare in pixels of the ideal camera
    assert np.abs((xy - ref) * [cam.fx, cam.fy]).max() < 1e-6
    # and it is the exact inverse of the forward model (OpenCV's default 5 steps is not)
    back = distort_points(cam, xy)
    assert np.abs(back - pix).max() < 1e-8
    five = cv2.undistortPoints(pix.reshape(-1, 1, 2), cam.K, cam.dist)[:, 0]
    assert np.abs(distort_points(cam, five) - pix).max() > 1e-3


def test_undistort_without_distortion_is_affine():
    cam0 = Camera.from_intrinsics(400, 410, 300, 200, (600, 400))
    xy = undistort_points(cam0, [[700.0, 610.0]])
    np.testing.assert_allclose(xy, [[1.0, 1.0]])


def test_undistort_pixels_equals_opencv_with_R_and_P(cam):
    pix = _grid(step=7)
    R = cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))[0]
    P = np.array([[500.0, 0, 310, -60], [0, 500.0, 235, 0], [0, 0, 1, 0]])
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    ref = cv2.undistortPoints(pix.reshape(-1, 1, 2), cam.K, cam.dist, R=R, P=P, criteria=crit)[:, 0]
    np.testing.assert_allclose(undistort_pixels(cam, pix, K_new=P, R=R), ref, atol=1e-6)


def test_unproject_round_trip(cam):
    rng = np.random.default_rng(3)
    X = np.column_stack([rng.uniform(-1, 1, 300), rng.uniform(-0.7, 0.7, 300), rng.uniform(1.5, 6, 300)])
    uv = project_points(cam, X)
    np.testing.assert_allclose(unproject(cam, uv, depth=X[:, 2]), X, atol=1e-9)
    rays = unproject(cam, uv)
    np.testing.assert_allclose(rays[:, 2], 1.0)
    np.testing.assert_allclose(rays[:, :2], X[:, :2] / X[:, 2:], atol=1e-12)


def test_undistort_marks_non_invertible_points_nan():
    # strong barrel distortion folds over: far outside the image there is no inverse
    cam = Camera.from_intrinsics(300, 300, 320, 240, (640, 480), dist=[-0.5, 0.0, 0, 0, 0])
    xy = undistort_points(cam, [[320.0, 240.0], [320 + 300 * 5.0, 240.0]])
    assert np.all(np.isfinite(xy[0])) and np.all(np.isnan(xy[1]))


@pytest.mark.parametrize(
    "call",
    [
        lambda c: project_points(c, np.zeros((4, 2))),
        lambda c: project_points(c, [[np.nan, 0.0, 1.0]]),
        lambda c: project_points(c, np.array([["a", "b", "c"]])),
        lambda c: undistort_points(c, np.zeros(3)),
        lambda c: distort_points(c, np.zeros((2, 3))),
        lambda c: unproject(c, np.zeros((3, 2)), depth=np.ones(4)),
        lambda c: undistort_pixels(c, np.zeros((3, 2)), K_new=np.eye(2)),
        lambda c: project_points("camera", np.zeros((1, 3))),
    ],
)
def test_bad_inputs_raise_input_error(cam, call):
    with pytest.raises(InputError):
        call(cam)


def test_undistort_config_validation():
    with pytest.raises(ConfigError):
        UndistortConfig(n_fixed=0, max_newton=0)
    with pytest.raises(ConfigError):
        UndistortConfig(tol=0)

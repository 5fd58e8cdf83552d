"""Coverage report, corner-detection wrappers and bad input of the smaller public functions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stereoslam.camera.calibrate import CalibrationConfig, calibrate_stereo
from stereoslam.camera.chessboard import (
    BoardSpec,
    DetectConfig,
    detect_chessboard_corners,
    draw_corners,
    find_chessboard_corners,
)
from stereoslam.camera.model import Camera
from stereoslam.camera.projection import distort_points, undistort_points
from stereoslam.camera.rectify import undistort_image, undistort_rectify_map
from stereoslam.camera.report import calibration_report, coverage_grid
from stereoslam.errors import ConfigError, InputError
from stereoslam.sim.chessboard import ViewsConfig, synthetic_rig, synthetic_views

BOARD = BoardSpec(9, 6, 0.02)


def test_coverage_grid_counts_corners_per_cell():
    pts = [np.array([[0.0, 0.0], [639.0, 479.0], [320.0, 240.0]]), np.array([[10.0, 10.0]])]
    c = coverage_grid(pts, (640, 480), grid=(4, 2))
    assert c.shape == (2, 4) and c.sum() == 4
    assert c[0, 0] == 2 and c[1, 3] == 1 and c[1, 2] == 1
    with pytest.raises(InputError):
        coverage_grid(pts, (640, 480), grid=(0, 2))


def test_calibration_report_is_written(tmp_path):
    rig = synthetic_rig()
    v = synthetic_views(rig, BOARD, ViewsConfig(n_views=6, seed=2))
    left = list(v.corners_left)
    left[1] = None
    res = calibrate_stereo(left, list(v.corners_right), (640, 480), CalibrationConfig(board=BOARD))
    assert "not found in the left image" in res.dropped["view 1"]
    p = calibration_report(res, tmp_path / "r.png")
    assert p.stat().st_size > 20_000
    p1 = calibration_report(res.left, tmp_path / "mono.png")
    assert p1.is_file()
    with pytest.raises(InputError):
        calibration_report(rig, tmp_path / "x.png")


def test_detection_wrappers_and_bad_images():
    rig = synthetic_rig((320, 240), seed=1)
    v = synthetic_views(rig, BOARD, ViewsConfig(n_views=1, distance=(0.25, 0.35), seed=3))
    left, _ = v.render(0)
    for method in ("auto", "sb", "classic"):
        c = find_chessboard_corners(left, BOARD, DetectConfig(method))
        assert c is not None and c.shape == (54, 2)
    blank = np.full_like(left, 128)
    assert detect_chessboard_corners([left, blank], BOARD)[1] is None
    assert draw_corners(left, BOARD, c).shape == (240, 320, 3)
    with pytest.raises(InputError, match="uint8"):
        find_chessboard_corners(left.astype(np.float32), BOARD)
    with pytest.raises(InputError):
        find_chessboard_corners(left, "9x6")
    with pytest.raises(InputError, match="no calibration images"):
        detect_chessboard_corners([], BOARD)
    with pytest.raises(InputError, match="b is 100x100"):
        detect_chessboard_corners([left, np.zeros((100, 100), np.uint8)], BOARD, names=["a", "b"])
    with pytest.raises(ConfigError):
        DetectConfig(method="magic")


def test_map_and_undistort_image_bad_inputs():
    cam = Camera.from_intrinsics(300, 300, 160, 120, (320, 240), dist=[-0.2, 0.05, 0, 0, 0])
    with pytest.raises(InputError):
        undistort_rectify_map(cam, np.eye(2), cam.K)
    with pytest.raises(InputError):
        undistort_rectify_map("cam", np.eye(3), cam.K)
    with pytest.raises(InputError, match="320x240"):
        undistort_image(np.zeros((10, 10), np.uint8), cam)


@settings(max_examples=60, deadline=None)
@given(
    k1=st.floats(-0.2, 0.2), k2=st.floats(0.0, 0.1), p1=st.floats(-2e-3, 2e-3), p2=st.floats(-2e-3, 2e-3),
    u=st.floats(0, 639), v=st.floats(0, 479),
)
def test_undistort_inverts_distort_everywhere_in_the_image(k1, k2, p1, p2, u, v):
    # (for k1 < -0.2 with k2 = 0 the image corners lie beyond the largest distorted radius the
    # polynomial reaches: no inverse exists there and undistort_points returns NaN)
    cam = Camera.from_intrinsics(520, 520, 320, 240, (640, 480), dist=[k1, k2, p1, p2, 0.0])
    xy = undistort_points(cam, [[u, v]])
    assert np.all(np.isfinite(xy))
    np.testing.assert_allclose(distort_points(cam, xy), [[u, v]], atol=1e-7)

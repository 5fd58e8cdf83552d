"""Calibration against the exact synthetic ground truth, outlier rejection and bad input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stereoslam.camera.calibrate import (
    CalibrationConfig,
    align_corner_order,
    calibrate_camera,
    calibrate_images,
    calibrate_stereo,
    depth_span,
)
from stereoslam.camera.chessboard import BoardSpec
from stereoslam.errors import CalibrationError, ConfigError, DatasetError, InputError
from stereoslam.sim.chessboard import ViewsConfig, synthetic_rig, synthetic_views

BOARD = BoardSpec(13, 9, 0.02)
CFG = CalibrationConfig(board=BOARD)


@pytest.fixture(scope="module")
def rig():
    return synthetic_rig((640, 480), seed=0)


@pytest.fixture(scope="module")
def views(rig):
    return synthetic_views(rig, BOARD, ViewsConfig(n_views=20, corner_noise_px=0.2, seed=0))


@pytest.fixture(scope="module")
def stereo(views):
    return calibrate_stereo(list(views.corners_left), list(views.corners_right), (640, 480), CFG)


def _rot_err_deg(Ra, Rb):
    return float(np.degrees(np.linalg.norm(cv2.Rodrigues(Ra @ Rb.T)[0])))


def test_stereo_calibration_meets_targets(rig, stereo):
    """Issue 5 targets: fx, fy, cx, cy within 0.3 %, k1 within 0.01, baseline within 0.3 %,
    relative rotation within 0.1 degree (20 views, 0.2 px corner noise, 640x480)."""
    for side in ("left", "right"):
        t, e = getattr(rig, side), getattr(stereo.rig, side)
        for name in ("fx", "fy", "cx", "cy"):
            assert abs(getattr(e, name) / getattr(t, name) - 1) < 0.003, (side, name)
        assert abs(e.dist[0] - t.dist[0]) < 0.01
    assert abs(stereo.rig.baseline / rig.baseline - 1) < 0.003
    assert _rot_err_deg(stereo.rig.T_right_left[:3, :3], rig.T_right_left[:3, :3]) < 0.1
    assert 0.15 < stereo.rms < 0.3  # the noise is 0.2 px per axis: rms ~ 0.2 * sqrt(2) * dof factor
    assert stereo.dropped == {} and len(stereo.used) == 20
    assert set(stereo.per_view_rms) == set(stereo.used)


def test_principal_point_and_rotation_hold_on_every_bench_seed():
    """The benchmark's ten sets (seeds 0-9, default capture plan, 0.2 px noise per axis):
    every principal-point coordinate within 0.25 % (target 0.3 %), relative rotation within
    0.1 degree, and no view dropped."""
    worst_c = worst_rot = 0.0
    for seed in range(10):
        truth = synthetic_rig((640, 480), seed=seed)
        v = synthetic_views(truth, BOARD, ViewsConfig(n_views=20, corner_noise_px=0.2, seed=seed))
        cal = calibrate_stereo(list(v.corners_left), list(v.corners_right), (640, 480), CFG)
        assert len(cal.used) == 20 and cal.dropped == {}, seed
        for side in ("left", "right"):
            t, e = getattr(truth, side), getattr(cal.rig, side)
            worst_c = max(worst_c, abs(e.cx / t.cx - 1), abs(e.cy / t.cy - 1))
        worst_rot = max(worst_rot, _rot_err_deg(cal.rig.T_right_left[:3, :3], truth.T_right_left[:3, :3]))
    assert worst_c < 0.0025
    assert worst_rot < 0.1


def test_single_camera_calibration_recovers_intrinsics(rig, views):
    res = calibrate_camera(list(views.corners_left), (640, 480), CFG)
    t = rig.left
    np.testing.assert_allclose([res.camera.fx, res.camera.fy], [t.fx, t.fy], rtol=0.003)
    np.testing.assert_allclose(res.camera.dist[:2], t.dist[:2], atol=0.02)
    assert res.T_cam_board.shape == (20, 4, 4)
    # recovered board poses match the truth
    np.testing.assert_allclose(res.T_cam_board[:, :3, 3], views.T_left_board[:, :3, 3], atol=3e-3)


def test_noise_free_calibration_is_exact(rig):
    v = synthetic_views(rig, BOARD, ViewsConfig(n_views=8, corner_noise_px=0.0, seed=3))
    full = CalibrationConfig(board=BOARD, fix_k3=False)  # the truth has k3 = -0.01
    res = calibrate_stereo(list(v.true_left), list(v.true_right), (640, 480), full)
    np.testing.assert_allclose(res.rig.left.K, rig.left.K, rtol=1e-5)
    np.testing.assert_allclose(res.rig.right.dist, rig.right.dist, atol=1e-4)
    np.testing.assert_allclose(res.rig.T_right_left, rig.T_right_left, atol=1e-6)


def test_outlier_view_is_dropped_and_named(views):
    left = [c.copy() for c in views.corners_left]
    right = [c.copy() for c in views.corners_right]
    left[7] = views.true_left[7] + np.random.default_rng(9).normal(0, 3.0, left[7].shape)
    names = [f"L/{i:02d}.png" for i in range(len(left))]
    res = calibrate_stereo(left, right, (640, 480), CFG, names=names)
    assert list(res.dropped) == ["L/07.png"]
    assert "outlier" in res.dropped["L/07.png"] and "left" in res.dropped["L/07.png"]
    assert "L/07.png" not in res.used and len(res.used) == 19


def test_outlier_rounds_keep_the_result_consistent(views):
    left = [c.copy() for c in views.corners_left]
    left[4] = views.true_left[4] + np.random.default_rng(2).normal(0, 3.0, left[4].shape)
    kept = calibrate_camera(left, (640, 480), CalibrationConfig(board=BOARD, max_outlier_rounds=0))
    assert kept.dropped == {} and kept.per_view_rms["view 4"] > 2.0
    one = calibrate_camera(left, (640, 480), CalibrationConfig(board=BOARD, max_outlier_rounds=1))
    assert list(one.dropped) == ["view 4"] and "view 4" not in one.used
    assert set(one.per_view_rms) == set(one.used) and len(one.T_cam_board) == 19
    assert one.rms < 0.3  # recalibrated without the outlier


def test_stereo_only_outlier_is_found(views):
    """Right corners of views 2 and 9 swapped: each camera alone is fine, the pair is not."""
    right = [c.copy() for c in views.corners_right]
    right[2], right[9] = right[9], right[2]
    res = calibrate_stereo(list(views.corners_left), right, (640, 480), CFG)
    assert set(res.dropped) == {"view 2", "view 9"}
    assert all(why.startswith("stereo outlier") for why in res.dropped.values())
    assert res.left.dropped == {} and res.right.dropped == {}
    assert res.rms < 0.3


def test_reversed_corner_order_in_right_image_is_aligned(views, rig):
    right = [c[::-1].copy() if i % 2 else c for i, c in enumerate(views.corners_right)]
    res = calibrate_stereo(list(views.corners_left), right, (640, 480), CFG)
    assert abs(res.rig.baseline / rig.baseline - 1) < 0.003
    a = views.corners_left[0]
    np.testing.assert_array_equal(align_corner_order(a, views.corners_right[0][::-1], BOARD),
                                  views.corners_right[0])


def test_fewer_than_three_usable_views_names_them(views):
    pts = [views.corners_left[0], None, views.corners_left[2], None]
    with pytest.raises(CalibrationError, match=r"only 2 usable views \(a, c\).*not found in: b, d"):
        calibrate_camera(pts, (640, 480), CFG, names=["a", "b", "c", "d"])


def test_board_found_nowhere_raises():
    blank = [np.full((120, 160), 128, np.uint8) for _ in range(3)]
    with pytest.raises(CalibrationError, match=r"not found in any of the 3 views \(x0, x1, x2\)"):
        calibrate_images(blank, config=CFG, names=["x0", "x1", "x2"])


def test_images_of_different_sizes_raise_input_error():
    imgs = [np.zeros((120, 160), np.uint8), np.zeros((120, 160), np.uint8), np.zeros((100, 160), np.uint8)]
    with pytest.raises(InputError, match=r"v2 is 160x100"):
        calibrate_images(imgs, config=CFG, names=["v0", "v1", "v2"])
    with pytest.raises(InputError, match="right"):
        calibrate_images(imgs[:2], imgs[2:] + imgs[2:], config=CFG, names=["p0", "p1"])


def test_fronto_parallel_set_is_degenerate(rig):
    v = synthetic_views(rig, BOARD, ViewsConfig(n_views=10, max_tilt_deg=0, corner_noise_px=0.2, seed=5))
    with pytest.raises(CalibrationError, match="fronto-parallel"):
        calibrate_camera(list(v.corners_left), (640, 480), CFG)
    tilted = synthetic_views(rig, BOARD, ViewsConfig(n_views=1, min_tilt_deg=20, max_tilt_deg=20, seed=5))
    assert depth_span(BOARD, tilted.true_left[0], rig.left) > 0.05
    assert depth_span(BOARD, v.true_left[0], rig.left) < 1e-6


def test_malformed_corners_and_mismatched_pairs_raise(views):
    with pytest.raises(InputError, match="expected 117 corners"):
        calibrate_camera([np.zeros((10, 2))] * 3, (640, 480), CFG)
    with pytest.raises(InputError, match="pair up"):
        calibrate_stereo(list(views.corners_left[:3]), list(views.corners_right[:4]), (640, 480), CFG)
    with pytest.raises(InputError, match="image_size"):
        calibrate_camera(list(views.corners_left), (0, 480), CFG)


@pytest.mark.parametrize("kwargs", [dict(min_views=2), dict(outlier_factor=0), dict(min_depth_span=1.5),
                                    dict(board="9x6")])
def test_config_rejects_bad_values(kwargs):
    with pytest.raises(ConfigError):
        CalibrationConfig(**kwargs)


def test_board_spec_parse_and_validation():
    b = BoardSpec.parse("9x6", 0.025)
    assert (b.cols, b.rows, b.square) == (9, 6, 0.025) and b.n_corners == 54
    assert b.object_points()[10].tolist() == [0.025, 0.025, 0.0]
    for text in ("9-6", "x6", ""):
        with pytest.raises(ConfigError):
            BoardSpec.parse(text, 0.025)
    with pytest.raises(ConfigError):
        BoardSpec(7, 7, 0.02)
    with pytest.raises(ConfigError):
        BoardSpec(9, 6, -1.0)


def test_rig_yaml_round_trip_is_identical(stereo, tmp_path):
    from stereoslam.io.rig_yaml import read_rig, write_rig

    p = write_rig(tmp_path / "rig.yaml", stereo.rig)
    back = read_rig(p)
    assert back == stereo.rig
    p2 = write_rig(tmp_path / "rig2.yaml", back)
    assert p2.read_text() == p.read_text()


def test_rig_yaml_with_missing_fields_names_them(stereo, tmp_path):
    from stereoslam.io.rig_yaml import read_rig, write_rig

    p = write_rig(tmp_path / "rig.yaml", stereo.rig)
    text = p.read_text()
    # drop image_width and the K2 matrix (its key line and the indented body after it)
    lines, skip = [], False
    for line in text.splitlines():
        if line.startswith("K2:"):
            skip = True
            continue
        if skip and line.startswith(" "):
            continue
        skip = False
        if not line.startswith("image_width"):
            lines.append(line)
    bad = tmp_path / "bad.yaml"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match="missing fields image_width, K2"):
        read_rig(bad)

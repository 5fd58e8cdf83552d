"""Synthetic chessboard views: exact ground truth, renderer consistent with the camera model."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.camera.chessboard import BoardSpec, DetectConfig, find_chessboard_corners
from stereoslam.camera.projection import project_points
from stereoslam.errors import ConfigError, InputError
from stereoslam.sim.chessboard import (
    RenderConfig,
    ViewsConfig,
    render_chessboard,
    synthetic_rig,
    synthetic_views,
)

BOARD = BoardSpec(9, 6, 0.02)


@pytest.fixture(scope="module")
def small():
    rig = synthetic_rig((320, 240), seed=1)
    return synthetic_views(rig, BOARD, ViewsConfig(n_views=4, distance=(0.25, 0.4), seed=2))


def test_views_truth_is_the_forward_projection(small):
    obj = BOARD.object_points()
    for i in range(len(small)):
        T = small.T_left_board[i]
        Xl = obj @ T[:3, :3].T + T[:3, 3]
        np.testing.assert_allclose(small.true_left[i], project_points(small.rig.left, Xl), atol=1e-12)
        Tr = small.T_right_board(i)
        Xr = obj @ Tr[:3, :3].T + Tr[:3, 3]
        np.testing.assert_allclose(small.true_right[i], project_points(small.rig.right, Xr), atol=1e-12)
        for uv in (small.true_left[i], small.true_right[i]):
            assert uv[:, 0].min() >= 12 and uv[:, 0].max() <= 320 - 13
            assert uv[:, 1].min() >= 12 and uv[:, 1].max() <= 240 - 13


def test_corner_noise_has_requested_sigma():
    rig = synthetic_rig()
    v = synthetic_views(rig, BOARD, ViewsConfig(n_views=20, corner_noise_px=0.2, seed=4))
    err = (v.corners_left - v.true_left).ravel()
    assert abs(err.std() - 0.2) < 0.01 and abs(err.mean()) < 0.01


def test_tilt_range_is_respected():
    rig = synthetic_rig()
    v = synthetic_views(rig, BOARD, ViewsConfig(n_views=10, min_tilt_deg=30, max_tilt_deg=40, seed=1))
    tilt = np.degrees(np.arccos(v.T_left_board[:, 2, 2]))
    assert tilt.min() >= 30 - 1e-9 and tilt.max() <= 40 + 1e-9
    flat = synthetic_views(rig, BOARD, ViewsConfig(n_views=5, max_tilt_deg=0, seed=1))
    np.testing.assert_allclose(flat.T_left_board[:, 2, 2], 1.0)


def test_tilt_directions_are_stratified():
    """View k's tilt axis lies in its own 1/n slice of the circle: the board normal of
    Rz(phi) Rx(tilt) Rz(-phi) Rz(roll) is (sin phi sin t, -cos phi sin t, cos t)."""
    rig = synthetic_rig()
    for seed in (0, 1):
        v = synthetic_views(rig, BOARD, ViewsConfig(n_views=12, seed=seed))
        nrm = v.T_left_board[:, :3, 2]
        phi = np.mod(np.arctan2(nrm[:, 0], -nrm[:, 1]), 2 * np.pi)
        assert sorted(np.floor(phi * 12 / (2 * np.pi)).astype(int)) == list(range(12))


def _free_margins(v, size=(640, 480), margin=12):
    """Per view: how far the board could still move left, right, up, down in both images."""
    w, h = size
    both = np.concatenate([v.true_left, v.true_right], axis=1)
    return (both[..., 0].min(1) - margin, (w - 1 - margin) - both[..., 0].max(1),
            both[..., 1].min(1) - margin, (h - 1 - margin) - both[..., 1].max(1))


def test_centre_range_splits_the_free_margins():
    rig = synthetic_rig(seed=2)
    lo = synthetic_views(rig, BOARD, ViewsConfig(n_views=5, centre_range=(0.0, 0.0), seed=3))
    left, right, top, bottom = _free_margins(lo)
    assert left.max() < 1 and top.max() < 1 and np.all(right > 5) and np.all(bottom > 5)
    hi = synthetic_views(rig, BOARD, ViewsConfig(n_views=5, centre_range=(1.0, 1.0), seed=3))
    left, right, top, bottom = _free_margins(hi)
    assert right.max() < 1 and bottom.max() < 1 and np.all(left > 5) and np.all(top > 5)
    mid = synthetic_views(rig, BOARD, ViewsConfig(n_views=5, centre_range=(0.5, 0.5), seed=3))
    left, right, top, bottom = _free_margins(mid)
    np.testing.assert_allclose(left, right, atol=0.5)
    np.testing.assert_allclose(top, bottom, atol=0.5)


def test_default_plan_spreads_boards_over_the_shared_field():
    """With centre_range (0, 1) the 20 boards reach every border of the field both cameras
    share (within 15 px) and hold no corner in the left image's strip that the right camera
    cannot see at the nearest distance."""
    rig = synthetic_rig(seed=0)
    v = synthetic_views(rig, BoardSpec(13, 9, 0.02), ViewsConfig(seed=0))
    left, right, top, bottom = _free_margins(v)
    assert left.min() < 15 and right.min() < 15 and top.min() < 15 and bottom.min() < 15
    assert np.all(v.T_left_board[:, 2, 3] > 0.1)


def test_rendered_corners_match_truth(small):
    """Pixel-side rendering agrees with the forward model: OpenCV finds the corners where
    project_points puts them."""
    for i in range(2):
        left, right = small.render(i)
        for img, truth in ((left, small.true_left[i]), (right, small.true_right[i])):
            c = find_chessboard_corners(img, BOARD, DetectConfig("classic"))
            assert c is not None
            # the classic detector may start from either end of the board
            err = min(np.linalg.norm(c - truth, axis=1), np.linalg.norm(c[::-1] - truth, axis=1),
                      key=np.mean)
            assert np.median(err) < 0.1 and err.max() < 0.35


def test_rendered_square_colours(small):
    cfg = RenderConfig(supersample=2)
    img = render_chessboard(small.rig.left, small.T_left_board[0], BOARD, cfg)
    T = small.T_left_board[0]
    sq = BOARD.square
    # centre of square (0, 0) (between inner corners 0, 1, cols, cols+1): dark when (a+b) odd
    for a, b in [(0, 0), (1, 0), (0, 1), (3, 2)]:
        X = np.array([(a + 0.5) * sq, (b + 0.5) * sq, 0.0])
        u, v = np.rint(project_points(small.rig.left, X @ T[:3, :3].T + T[:3, 3])).astype(int)
        want = cfg.black if (a + b) % 2 else cfg.white
        assert img[v, u] == want
    assert img[0, 0] in (cfg.background, cfg.white)


def test_noise_and_blur_change_the_image_as_asked(small):
    clean = render_chessboard(small.rig.left, small.T_left_board[0], BOARD)
    noisy = render_chessboard(small.rig.left, small.T_left_board[0], BOARD, RenderConfig(noise_sigma=4.0),
                              rng=np.random.default_rng(0))
    d = noisy.astype(float) - clean
    assert 3.5 < d[clean == 110].std() < 4.5
    blur = render_chessboard(small.rig.left, small.T_left_board[0], BOARD, RenderConfig(blur_sigma=1.5))
    assert np.abs(np.diff(blur.astype(int), axis=1)).max() < np.abs(np.diff(clean.astype(int), axis=1)).max()


@pytest.mark.parametrize(
    "kwargs",
    [dict(n_views=0), dict(distance=(0.5, 0.2)), dict(max_tilt_deg=85), dict(corner_noise_px=-1),
     dict(centre_range=(0.6, 0.4)), dict(min_tilt_deg=-1)],
)
def test_views_config_rejects_bad_values(kwargs):
    with pytest.raises(ConfigError):
        ViewsConfig(**kwargs)


@pytest.mark.parametrize("kwargs", [dict(supersample=0), dict(black=300), dict(blur_sigma=-1)])
def test_render_config_rejects_bad_values(kwargs):
    with pytest.raises(ConfigError):
        RenderConfig(**kwargs)


def test_impossible_placement_and_bad_arguments_raise():
    rig = synthetic_rig((320, 240))
    with pytest.raises(InputError, match="could not place"):
        synthetic_views(rig, BoardSpec(9, 6, 0.2), ViewsConfig(n_views=1, distance=(0.2, 0.3)))
    with pytest.raises(InputError):
        synthetic_views("rig", BOARD)
    with pytest.raises(InputError):
        render_chessboard(rig.left, np.eye(3), BOARD)

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.sim.robocup_field import FieldCamera, FieldSpec, render_field, visible_lines


def test_scene_ground_truth_is_consistent():
    cam = FieldCamera(x=-1.0, y=0.0, pitch=0.2, size=(320, 240), focal_px=262.5)
    sc = render_field(cam, ball_xy=(1.0, 0.0), noise_sigma=0.0, seed=1)
    assert sc.left.shape == (240, 320, 3) and sc.left.dtype == np.uint8
    # the ball silhouette box is centred on the projected ball centre (small perspective bias)
    box = sc.ball_box_uv
    assert abs((box[0] + box[1]) / 2 - sc.ball_uv[0]) < 0.5 and abs((box[2] + box[3]) / 2 - sc.ball_uv[1]) < 0.5
    # apparent radius = f r / Z
    assert (box[1] - box[0]) / 2 == pytest.approx(cam.focal_px * 0.11 / sc.ball_cam[2], rel=0.05)
    # the ball pixel at its centre is orange in both views, shifted by f B / Z in the right one
    d = cam.focal_px * cam.baseline / sc.ball_cam[2]
    u, v = np.rint(sc.ball_uv).astype(int)
    assert tuple(sc.left[v, u]) != tuple(sc.left[v, u - 40])
    assert np.abs(sc.right[v, int(round(u - d))].astype(int) - sc.left[v, u].astype(int)).max() < 30
    # ball sits on the carpet in front of the camera
    assert sc.ball_cam[2] == pytest.approx(np.linalg.norm(sc.ball_world[:2] - [cam.x, cam.y]) * np.cos(0.2), rel=0.1)
    assert np.allclose(sc.T_world_cam[:3, 3], [cam.x, cam.y, cam.height])


def test_visible_lines_project_on_white_pixels():
    cam = FieldCamera(x=1.6, y=-1.0, yaw=0.0, pitch=0.5, height=0.6)
    sc = render_field(cam, ball_xy=(3.1, -0.7), noise_sigma=0.0, seed=2)
    lines, idx = visible_lines(cam, FieldSpec())
    assert np.array_equal(lines, sc.lines_uv) and len(idx) >= 1
    for s, e in lines:
        for t in np.linspace(0.05, 0.95, 7):
            u, v = np.rint(s + t * (e - s)).astype(int)
            assert sc.left[v, u].min() > 200  # white line


def test_bad_inputs():
    with pytest.raises(ConfigError):
        FieldCamera(height=-1)
    with pytest.raises(ConfigError):
        FieldSpec(length=0)
    with pytest.raises(InputError, match="ball_xy"):
        render_field(ball_xy=(1.0,))
    with pytest.raises(InputError, match="supersample"):
        render_field(supersample=0)

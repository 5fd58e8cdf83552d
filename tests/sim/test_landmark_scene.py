import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.landmarks.pattern import LandmarkSpec
from stereoslam.sim.landmark_scene import (
    SceneCamera,
    T_world_cam_from_pose,
    detection_scene,
    localisation_scene,
    textured_scene,
)


def test_detection_scene_truth():
    spec = LandmarkSpec()
    sc = detection_scene(2.0, 0.0, 1.0, landmark_id=9, seed=3, noise_sigma=0.0)
    assert sc.image.shape == (480, 640) and sc.image.dtype == np.uint8
    truth = sc.visible[9]
    z = truth["centre_cam"][2]
    assert np.linalg.norm(truth["centre_cam"]) == pytest.approx(2.0, abs=0.06)
    u, v = truth["centre_uv"]
    f = sc.camera.focal_px
    # the outermost black stripes (x = +-0.85 R) are dark, the white stripe at +-0.6 R and the margin light
    for x, dark in ((0.85, True), (-0.85, True), (0.6, False), (-0.6, False), (1.08, False)):
        val = int(sc.image[int(round(v)), int(round(u + f * x * spec.half_width / z))])
        assert (val < 80) if dark else (val > 170), (x, val)
    # stripes are pattern_height long: the pixel just outside the top edge is white paper
    top = v - f * spec.pattern_height / 2 / z
    col = int(round(u + f * 0.85 * spec.half_width / z))
    assert sc.image[int(top) + 2, col] < 80 and sc.image[int(top) - 2, col] > 170


def test_brightness_gain_and_textured_frames():
    a = detection_scene(3.0, 10.0, 1.0, seed=5, noise_sigma=0.0)
    b = detection_scene(3.0, 10.0, 0.5, seed=5, noise_sigma=0.0)
    assert np.abs(b.image.astype(int) - np.rint(a.image * 0.5)).max() <= 1
    t = textured_scene(2)
    assert t.visible == {} and t.image.std() > 10


def test_localisation_scene_geometry():
    sc, lmap = localisation_scene(4, distance=2.0)
    assert set(sc.visible) == set(lmap)
    for lid, (x, y) in lmap.items():
        c = sc.visible[lid]["centre_cam"]
        # camera frame z forward = distance along the heading
        dx, dy = x - sc.pose[0], y - sc.pose[1]
        fwd = dx * np.cos(sc.pose[2]) + dy * np.sin(sc.pose[2])
        left = -dx * np.sin(sc.pose[2]) + dy * np.cos(sc.pose[2])
        assert c[2] == pytest.approx(fwd) and c[0] == pytest.approx(-left)
    T = T_world_cam_from_pose(1.0, 2.0, 0.3, 1.0)
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3)) and np.isclose(np.linalg.det(T[:3, :3]), 1.0)


def test_bad_inputs():
    with pytest.raises(InputError):
        detection_scene(0.1, 0.0)
    with pytest.raises(InputError):
        detection_scene(2.0, 80.0)
    with pytest.raises(InputError, match="brightness"):
        detection_scene(2.0, 0.0, brightness=0.0)
    with pytest.raises(InputError):
        SceneCamera(focal_px=-1)

"""Targets of the landmark detector on seeded synthetic room-wall views."""

import numpy as np
import pytest

from stereoslam.errors import ConfigError, DatasetError, InputError
from stereoslam.landmarks.detect import DetectorConfig, detect_landmarks
from stereoslam.landmarks.localise import (
    fit_pose_2d,
    load_landmark_map,
    localise,
    stereo_range_check,
    write_landmark_map,
)
from stereoslam.sim.landmark_scene import detection_scene, localisation_scene, textured_scene

CASES = [  # distance m, off-axis deg, brightness, id
    (1.0, 30.0, 1.0, 0), (1.0, 0.0, 2.0, 63), (2.5, 30.0, 0.5, 21), (2.5, 15.0, 2.0, 42),
    (4.0, 0.0, 0.5, 7), (4.0, 30.0, 1.0, 50),
]


@pytest.mark.parametrize("case", CASES)
def test_detection_range_and_id(case):
    dist, ang, bright, lid = case
    sc = detection_scene(dist, ang, bright, landmark_id=lid, seed=int(dist * 10 + ang))
    dets = detect_landmarks(sc.image, focal_px=sc.camera.focal_px)
    assert [d.landmark_id for d in dets] == [lid]
    d, truth = dets[0], sc.visible[lid]
    assert np.hypot(*(d.centre_uv - truth["centre_uv"])) <= 1.5
    tol = 0.02 if bright <= 1.0 else 0.05  # a 2x gain saturates the paper and shortens the stripes
    assert abs(d.depth_m / truth["centre_cam"][2] - 1) <= tol


def test_no_false_detections_on_textured_walls():
    n = sum(len(detect_landmarks(textured_scene(500 + i, brightness=(0.5, 1.0, 2.0)[i % 3]).image)) for i in range(6))
    assert n == 0


@pytest.mark.parametrize("seed", [0, 1])
def test_localisation_two_landmarks_at_2m(seed, tmp_path):
    sc, lmap = localisation_scene(seed, distance=2.0, stereo=seed == 0)
    f = sc.camera.focal_px
    dets = detect_landmarks(sc.image, focal_px=f)
    write_landmark_map(tmp_path / "map.yaml", lmap)
    pose = localise(dets, load_landmark_map(tmp_path / "map.yaml"))
    assert sorted(pose.used_ids) == sorted(lmap)
    assert np.hypot(pose.x - sc.pose[0], pose.y - sc.pose[1]) <= 0.05
    assert abs(np.degrees(pose.theta - sc.pose[2])) <= 2.0
    if sc.right is not None:  # humanoid-perception paper: the stripe-length range is checked against stereo depth
        chk = stereo_range_check(dets, detect_landmarks(sc.right, focal_px=f), f, sc.camera.baseline)
        assert len(chk) == 2 and all(abs(c["rel_diff"]) <= 0.05 for c in chk)


def test_fit_pose_exact():
    rng = np.random.default_rng(3)
    p = rng.uniform(-2, 2, (4, 2))
    th, t = 0.7, np.array([1.0, -2.0])
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    x, y, theta, rms = fit_pose_2d(p, p @ R.T + t)
    assert np.allclose([x, y, theta], [1.0, -2.0, 0.7]) and rms < 1e-12


def test_bad_inputs(tmp_path):
    with pytest.raises(InputError, match="uint8"):
        detect_landmarks(np.zeros((50, 50), np.float32))
    with pytest.raises(InputError, match="16x16"):
        detect_landmarks(np.zeros((8, 50), np.uint8))
    with pytest.raises(InputError, match="focal_px"):
        detect_landmarks(np.zeros((50, 50), np.uint8), focal_px=-1.0)
    with pytest.raises(ConfigError):
        DetectorConfig(w=1, t_min=3)
    with pytest.raises(InputError, match="at least 2"):
        fit_pose_2d(np.zeros((1, 2)), np.zeros((1, 2)))
    with pytest.raises(InputError, match=">= 2 detected"):
        localise([], {1: (0.0, 0.0)})
    p = tmp_path / "m.yaml"
    p.write_text("landmarks:\n  - {id: 1, x: 0}\n")
    with pytest.raises(DatasetError, match="needs id, x and y"):
        load_landmark_map(p)
    p.write_text("landmarks:\n  - {id: 1, x: 0, y: 0}\n  - {id: 1, x: 1, y: 0}\n")
    with pytest.raises(DatasetError, match="twice"):
        load_landmark_map(p)
    with pytest.raises(DatasetError, match="not found"):
        load_landmark_map(tmp_path / "nope.yaml")

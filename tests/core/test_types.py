"""Core types: Camera, StereoRig, StereoPair validation and derived quantities."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import InputError
from stereoslam.types import StereoPair


def test_rectified_rig_q_reprojects_disparity():
    rig = StereoRig.from_rectified(500.0, 320.0, 240.0, 0.12, (640, 480))
    u, v, d = 400.0, 100.0, 25.0
    X = rig.Q @ np.array([u, v, d, 1.0])
    X = X[:3] / X[3]
    z = 500.0 * 0.12 / 25.0
    np.testing.assert_allclose(X, [(u - 320) * z / 500, (v - 240) * z / 500, z], rtol=1e-12)
    assert rig.depth_from_disparity(25.0) == pytest.approx(z)
    assert np.isnan(rig.depth_from_disparity(0.0))
    assert rig.disparity_from_depth(z) == pytest.approx(25.0)


def test_rig_validation_messages():
    cam = Camera.from_intrinsics(500, 500, 320, 240, (640, 480))
    with pytest.raises(InputError, match="baseline must be positive"):
        StereoRig(cam, cam, np.eye(4))
    T = np.eye(4)
    T[0, 3] = -0.1
    T[1, 1] = 2
    with pytest.raises(InputError, match="orthonormal"):
        StereoRig(cam, cam, T)
    T_ok = np.eye(4)
    T_ok[0, 3] = -0.1
    unrect = StereoRig(cam, Camera.from_intrinsics(501, 500, 320, 240, (640, 480)), T_ok)
    with pytest.raises(InputError, match="needs a rectified rig"):
        _ = unrect.Q
    with pytest.raises(InputError, match="same image size"):
        StereoRig(cam, Camera.from_intrinsics(500, 500, 320, 240, (641, 480)), unrect.T_right_left)
    with pytest.raises(InputError, match="K must be 3x3"):
        Camera(K=np.eye(2))
    with pytest.raises(InputError, match="4 .* or 5"):
        Camera.from_intrinsics(1, 1, 0, 0, (2, 2), dist=[1, 2, 3])


def test_stereo_pair_checks():
    a = np.zeros((4, 5), np.uint8)
    with pytest.raises(InputError, match=r"same shape; got \(4, 5\) and \(4, 6\)"):
        StereoPair(a, np.zeros((4, 6), np.uint8))
    with pytest.raises(InputError, match="uint8"):
        StereoPair(a, a.astype(np.float32))
    assert StereoPair(a, a).shape == (4, 5)

"""Dense disparity -> coloured points through Q."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import InputError
from stereoslam.geometry.pointcloud import disparity_to_points
from stereoslam.geometry.triangulation import triangulate


def test_plane_reprojects_to_its_depth_and_matches_triangulate():
    rig = StereoRig.from_rectified(400.0, 31.5, 23.5, 0.12, (64, 48))
    Z = 2.0
    D = np.full((48, 64), rig.f * rig.baseline / Z, np.float32)
    D[0, 0] = np.nan
    D[1, 1] = 0.0
    img = np.random.default_rng(0).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    pc = disparity_to_points(D, rig, img)
    assert len(pc) == 48 * 64 - 2
    np.testing.assert_allclose(pc.xyz[:, 2], Z, rtol=1e-6)
    ref = triangulate(pc.uv.astype(np.float64), D[pc.uv[:, 1], pc.uv[:, 0]], rig)
    np.testing.assert_allclose(pc.xyz, ref, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(pc.rgb, img[pc.uv[:, 1], pc.uv[:, 0]])
    # point at the principal point lies on the optical axis (cx = 31.5 is between pixels)
    i = np.flatnonzero((pc.uv[:, 0] == 31) & (pc.uv[:, 1] == 23))[0]
    np.testing.assert_allclose(pc.xyz[i, :2], [-0.5 * Z / 400, -0.5 * Z / 400], rtol=1e-5)


def test_grey_colours_mask_and_depth_limit():
    rig = StereoRig.from_rectified(100.0, 5.0, 5.0, 0.1, (10, 10))
    D = np.linspace(1, 20, 100, dtype=np.float32).reshape(10, 10)
    grey = np.arange(100, dtype=np.uint8).reshape(10, 10)
    mask = np.zeros((10, 10), bool)
    mask[2:5] = True
    pc = disparity_to_points(D, rig, grey, mask=mask, max_depth=1.0)
    assert np.all(pc.xyz[:, 2] <= 1.0) and np.all((pc.uv[:, 1] >= 2) & (pc.uv[:, 1] < 5))
    assert pc.rgb.shape == (len(pc), 3) and np.all(pc.rgb[:, 0] == pc.rgb[:, 2])
    assert disparity_to_points(D, rig, min_valid_disparity=19.5).xyz.shape[0] == np.count_nonzero(D > 19.5)
    assert disparity_to_points(D, rig).rgb is None


def test_bad_inputs():
    rig = StereoRig.from_rectified(100.0, 5.0, 5.0, 0.1, (10, 10))
    D = np.ones((10, 10), np.float32)
    cam = Camera.from_intrinsics(100, 100, 5, 5, (10, 10))
    T = np.eye(4)
    T[0, 3] = -0.1
    with pytest.raises(InputError, match="rectified"):
        disparity_to_points(D, StereoRig(cam, cam, T))
    with pytest.raises(InputError, match="does not match"):
        disparity_to_points(np.ones((10, 11), np.float32), rig)
    with pytest.raises(InputError, match="float map"):
        disparity_to_points(np.ones((10, 10), np.int32), rig)
    with pytest.raises(InputError, match="image"):
        disparity_to_points(D, rig, np.zeros((10, 10), np.float32))
    with pytest.raises(InputError, match="mask"):
        disparity_to_points(D, rig, mask=np.ones((3, 3), bool))
    with pytest.raises(InputError, match="max_depth"):
        disparity_to_points(D, rig, max_depth=-1.0)

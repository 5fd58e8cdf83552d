"""Image pyramid, its intrinsics and the LSD-SLAM gradient helpers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import maximum_filter

from stereoslam.errors import InputError
from stereoslam.imgproc.pyramid import (
    build_pyramid,
    central_gradients,
    downsample_mean2,
    max_gradient_3x3,
    pyramid_intrinsics,
)


def test_downsample_matches_loops_and_keeps_float32():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (7, 9), dtype=np.uint8)
    out = downsample_mean2(img)
    assert out.dtype == np.float32 and out.shape == (3, 4)
    for y in range(3):
        for x in range(4):
            assert out[y, x] == pytest.approx(img[2 * y:2 * y + 2, 2 * x:2 * x + 2].mean(), abs=1e-5)


def test_build_pyramid_shapes_and_levels():
    img = np.random.default_rng(1).integers(0, 256, (240, 320), dtype=np.uint8)
    pyr = build_pyramid(img, 5)
    assert [p.shape for p in pyr] == [(240, 320), (120, 160), (60, 80), (30, 40), (15, 20)]
    np.testing.assert_array_equal(pyr[0], img.astype(np.float32))
    np.testing.assert_allclose(pyr[2], downsample_mean2(downsample_mean2(img)), atol=1e-4)


def test_pyramid_intrinsics_match_the_downsampled_geometry():
    # a point projecting to pixel u0 at level 0 projects to u_l = (u0 + 0.5) / 2^l - 0.5
    fx, fy, cx, cy = 300.0, 310.0, 159.5, 119.5
    X = np.array([0.3, -0.2, 2.0])
    u0 = fx * X[0] / X[2] + cx
    v0 = fy * X[1] / X[2] + cy
    for lvl in range(5):
        lfx, lfy, lcx, lcy = pyramid_intrinsics(fx, fy, cx, cy, lvl)
        assert lfx * X[0] / X[2] + lcx == pytest.approx((u0 + 0.5) / 2**lvl - 0.5)
        assert lfy * X[1] / X[2] + lcy == pytest.approx((v0 + 0.5) / 2**lvl - 0.5)


def test_gradients_and_max_gradient_against_references():
    rng = np.random.default_rng(2)
    img = rng.integers(0, 256, (12, 15), dtype=np.uint8)
    g = central_gradients(img)
    f = img.astype(np.float64)
    for y in range(1, 11):
        for x in range(1, 14):
            assert g[y, x, 0] == pytest.approx(0.5 * (f[y, x + 1] - f[y, x - 1]))
            assert g[y, x, 1] == pytest.approx(0.5 * (f[y + 1, x] - f[y - 1, x]))
    assert np.all(g[0] == 0) and np.all(g[:, -1] == 0)
    mag = np.sqrt(g[..., 0].astype(np.float64) ** 2 + g[..., 1] ** 2)
    ref = maximum_filter(mag, size=3, mode="constant")
    m = max_gradient_3x3(img)
    np.testing.assert_allclose(m[1:-1, 1:-1], ref[1:-1, 1:-1], rtol=1e-6)
    assert np.all(m[0] == 0) and np.all(m[:, 0] == 0)
    # a linear ramp of slope 3 grey levels/px has gradient 3 inside
    ramp = (3 * np.arange(20)[None, :] + np.zeros((10, 1))).astype(np.float32)
    np.testing.assert_allclose(max_gradient_3x3(ramp)[2:-2, 2:-2], 3.0)


@pytest.mark.parametrize("bad", [np.zeros((4, 4, 3), np.uint8), np.zeros((1, 5), np.uint8),
                                 np.zeros((4, 4), np.int32)])
def test_bad_images(bad):
    with pytest.raises(InputError):
        build_pyramid(bad, 1)


def test_bad_levels_and_intrinsics():
    with pytest.raises(InputError, match="too small"):
        build_pyramid(np.zeros((16, 16), np.uint8), 5)
    with pytest.raises(InputError):
        build_pyramid(np.zeros((16, 16), np.uint8), 0)
    with pytest.raises(InputError):
        pyramid_intrinsics(-1.0, 1.0, 0, 0, 1)
    with pytest.raises(InputError):
        pyramid_intrinsics(1.0, 1.0, 0, 0, -1)

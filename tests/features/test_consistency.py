"""Kalomiros and Lygouras's left-right feature consistency check."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.features import Features, detect_corners
from stereoslam.features.consistency import check_feature_consistency

from ._scenes import rectilinear_scene


def test_shifted_scene_keeps_corners_that_the_disparity_points_at():
    img, _ = rectilinear_scene(2, size=(120, 200))
    d = 7
    left = img
    right = np.full_like(img, 40)
    right[:, : 200 - d] = img[:, d:]  # right(u - d) = left(u)
    fl = detect_corners(left, "prewitt")
    fr = detect_corners(right, "prewitt")
    D = np.full(img.shape, float(d), np.float32)
    res = check_feature_consistency(fl, fr, D, tol=1.0)
    # every left corner whose partner is inside the right image survives ...
    inside = fl.uv[:, 0] - d >= 2
    assert np.all(res.mask[inside])
    np.testing.assert_array_equal(res.disparity, np.full(len(fl), d, np.float32))
    assert np.all(res.distance[res.mask] <= 1.0)
    # ... and a wrong disparity rejects nearly all of them
    wrong = check_feature_consistency(fl, fr, D + 4.0, tol=1.0)
    assert wrong.mask.sum() < 0.2 * res.mask.sum()
    kept = fl.subset(res.mask)
    assert len(kept) == res.mask.sum()


def test_brute_force_reference_and_nan_disparity():
    rng = np.random.default_rng(0)
    fl = Features(rng.integers(0, 50, (40, 2)).astype(np.float32), np.ones(40))
    fr = Features(rng.uniform(0, 50, (60, 2)).astype(np.float32), np.ones(60))
    D = rng.uniform(0, 10, (50, 50)).astype(np.float32)
    D[::3] = np.nan
    res = check_feature_consistency(fl, fr, D, tol=1.5)
    for i, (u, v) in enumerate(fl.uv.astype(int)):
        d = D[v, u]
        if not np.isfinite(d):
            assert not res.mask[i] and res.right_index[i] == -1
            continue
        dist = np.hypot(fr.uv[:, 0] - (u - d), fr.uv[:, 1] - v)
        assert res.mask[i] == (dist.min() <= 1.5)
        if res.mask[i]:
            assert res.right_index[i] == int(np.argmin(dist))
            assert abs(res.distance[i] - dist.min()) < 1e-4


def test_bad_inputs():
    f = Features([[1.0, 1.0]], [1.0])
    D = np.zeros((5, 5), np.float32)
    with pytest.raises(InputError, match="Features"):
        check_feature_consistency(np.zeros((1, 2)), f, D)
    with pytest.raises(InputError, match="float map"):
        check_feature_consistency(f, f, np.zeros((5, 5), np.uint8))
    with pytest.raises(InputError, match="tol"):
        check_feature_consistency(f, f, D, tol=-1)
    with pytest.raises(InputError, match="outside"):
        check_feature_consistency(Features([[9.0, 1.0]], [1.0]), f, D)
    res = check_feature_consistency(Features.empty(), f, D)
    assert len(res) == 0
    assert not check_feature_consistency(f, Features.empty(), D).mask.any()

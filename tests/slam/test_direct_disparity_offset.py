"""Self-calibration of a rectified rig's disparity offset from consecutive keyframes
(:mod:`stereoslam.slam.direct.disparity_offset`)."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.geometry.lie import se3_exp
from stereoslam.slam.direct.disparity_offset import DisparityOffsetEstimator, keyframe_correspondences

F, CX, CY, B = 700.0, 320.0, 120.0, 0.5
W, H = 640, 240
FB = F * B


def _pair(rng, c, T_new_old, n=3000, noise=0.05):
    """Measured disparities ``D - c`` (+ noise) of random scene points in two keyframes."""
    x = rng.integers(10, W - 10, n)
    y = rng.integers(10, H - 10, n)
    z = np.exp(rng.uniform(np.log(4.0), np.log(60.0), n))  # near road to far trees
    X = np.stack([(x - CX) / F * z, (y - CY) / F * z, z], 1)
    Y = X @ T_new_old[:3, :3].T + T_new_old[:3, 3]
    un = np.rint(F * Y[:, 0] / Y[:, 2] + CX).astype(int)
    vn = np.rint(F * Y[:, 1] / Y[:, 2] + CY).astype(int)
    inside = (un >= 0) & (un < W) & (vn >= 0) & (vn < H)
    img = np.full((H, W), np.nan, np.float32)
    # the new keyframe's disparity at the pixel the point lands on, for that pixel's own ray
    zn = Y[inside, 2]
    img[vn[inside], un[inside]] = FB / zn - c + rng.normal(0, noise, inside.sum())
    d_o = (FB / z - c + rng.normal(0, noise, n)).astype(np.float32)
    return x, y, d_o, (1.0 / z).astype(np.float32), img


@pytest.mark.parametrize("c_true", [0.0, 1.2, -0.7])
def test_offset_is_recovered_from_keyframe_pairs(c_true):
    rng = np.random.default_rng(3)
    est = DisparityOffsetEstimator(FB)
    for k in range(6):
        # about 1 m forward, a little turn, as on a road
        T = se3_exp(np.array([0.02, 0.0, -1.0 - 0.05 * k, 0.0, 0.01 * (k - 3), 0.0]))
        x, y, d_o, idepth, img = _pair(rng, c_true, T)
        d_o_, d_n_, w_ = keyframe_correspondences(x, y, d_o, idepth, img, T, (F, F, CX, CY))
        assert len(d_o_) > 1000
        est.add(d_o_, d_n_, w_, float(T[2, 3]) * 1.05)  # the tracked scale is off, as a wrong c makes it
    c, sigma = est.estimate()
    # the point positions snap to whole pixels: that, not the fit, bounds the accuracy
    assert abs(c - c_true) < 0.05
    assert 0 < sigma < 0.05


def test_no_estimate_from_one_pair_or_too_few_points():
    rng = np.random.default_rng(4)
    est = DisparityOffsetEstimator(FB)
    T = se3_exp(np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0]))
    x, y, d_o, idepth, img = _pair(rng, 1.0, T)
    est.add(*keyframe_correspondences(x, y, d_o, idepth, img, T, (F, F, CX, CY)), -1.0)
    assert est.estimate() == (0.0, np.inf)
    est.add(d_o[:10].astype(np.float64), d_o[:10].astype(np.float64), np.ones(10), -1.0)  # ignored
    assert len(est.pairs) == 1

"""Static and temporal stereo, propagation and initialisation of the semi-dense depth filter."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.geometry.lie import se3_exp
from stereoslam.slam.direct import _kernels as K
from stereoslam.slam.direct import depth_filter as DF
from stereoslam.slam.direct.config import DepthConfig
from stereoslam.slam.direct.keyframe import Frame, Keyframe, keyframe_score


@pytest.fixture(scope="module")
def two_views(room_sequence, look):
    T0 = look(np.array([0.3, 0.2, -0.5]), 0.6)
    T1 = T0 @ se3_exp(np.array([0.04, 0.01, 0.02, 0.0, 0.02, 0.0]))
    seq = room_sequence([T0, T1], size=(240, 180), ss=2)
    return seq, seq.pair(0), seq.pair(1), np.linalg.inv(T1) @ T0


def _rel_err(kf, depth):
    v = kf.valid
    gid = 1.0 / depth[v]
    return np.abs(kf.idepth()[v] - gid) / gid


def test_static_stereo_gives_metric_semi_dense_depth(two_views):
    seq, p0, _, _ = two_views
    kf = Keyframe.empty(0, Frame.from_images(p0.left, p0.right), np.eye(4))
    st = DF.init_from_static_stereo(kf, seq.rig.T_right_left, (seq.f, seq.f, seq.cx, seq.cy))
    assert st["valid"] == kf.n_valid
    assert kf.n_valid > 0.3 * kf.valid.size
    # only semi-dense pixels (max 3x3 gradient >= 5) get a hypothesis
    assert np.all(kf.frame.maxgrad[kf.valid] >= 5)
    err = _rel_err(kf, p0.gt.depth)
    assert np.median(err) < 0.01
    assert np.percentile(err, 95) < 0.05
    # the reported standard deviation covers the actual error (LSD-SLAM's is conservative)
    sig = np.sqrt(kf.idepth_var()[kf.valid])
    gid = 1.0 / p0.gt.depth[kf.valid]
    assert np.mean(np.abs(kf.idepth()[kf.valid] - gid) < 2 * sig) > 0.95
    assert np.median(sig) < 0.05


def test_temporal_stereo_refines_and_propagation_carries_depth(two_views):
    seq, p0, p1, T10 = two_views
    intr = (seq.f, seq.f, seq.cx, seq.cy)
    kf = Keyframe.empty(0, Frame.from_images(p0.left, p0.right), np.eye(4))
    # LSD-SLAM's line search: hypotheses loose enough for one small-baseline frame to tighten
    DF.init_from_static_stereo(kf, seq.rig.T_right_left, intr, DepthConfig(static_stereo="line"))
    before = kf.valid.copy()
    var_before = kf.state[..., K.S_VAR].copy()
    f1 = Frame.from_images(p1.left, p1.right, index=1)
    st = DF.observe_frame(kf, f1, T10, intr)
    assert st["updated"] > 0.5 * kf.n_valid
    kept = before & kf.valid
    assert kept.sum() > 0.8 * before.sum()
    assert np.median(kf.state[..., K.S_VAR][kept]) < 0.97 * np.median(var_before[kept])
    assert np.all(kf.state[..., K.S_VAR][kept] <= var_before[kept] * 1.1 + 1e-12)
    assert np.any(kf.valid & ~before)  # new hypotheses created by temporal stereo
    assert np.median(_rel_err(kf, p0.gt.depth)) < 0.01
    new = Keyframe.empty(1, f1, np.linalg.inv(T10))
    n = DF.propagate(kf, new, T10, intr)
    assert n > 0.3 * new.valid.size
    assert np.median(_rel_err(new, p1.gt.depth)) < 0.01


def test_init_from_depth_and_disparity(two_views):
    seq, p0, _, _ = two_views
    kf = Keyframe.empty(0, Frame.from_images(p0.left), np.eye(4))
    n = DF.init_from_depth(kf, p0.gt.depth)
    # the semi-dense candidates: max 3x3 gradient >= 5, 3 px from the border, not over/under-exposed
    inner = np.zeros(kf.frame.shape, bool)
    inner[3:-3, 3:-3] = True
    img = kf.frame.image
    assert n == int(((kf.frame.maxgrad >= 5) & inner & (img > 5) & (img < 250)).sum())
    np.testing.assert_allclose(kf.idepth()[kf.valid], 1.0 / p0.gt.depth[kf.valid], rtol=1e-6)
    kf2 = Keyframe.empty(0, Frame.from_images(p0.left), np.eye(4))
    DF.init_from_disparity(kf2, p0.gt.disparity, seq.f, seq.rig.baseline)
    np.testing.assert_allclose(kf2.idepth()[kf2.valid], 1.0 / p0.gt.depth[kf2.valid], rtol=1e-5)
    assert kf2.idepth_var()[kf2.valid][0] == pytest.approx((0.5 / (seq.f * 0.1)) ** 2, rel=1e-5)


def test_keyframe_score_is_lsd_slams():
    assert keyframe_score([0.1, 0.0, 0.0], 2.0, 1.0) == pytest.approx(0.2**2 * 16)
    assert keyframe_score([0.0, 0.0, 0.0], 2.0, 0.5) == pytest.approx(0.25 * 9)


def test_bad_inputs(two_views):
    seq, p0, _, _ = two_views
    kf = Keyframe.empty(0, Frame.from_images(p0.left), np.eye(4))
    with pytest.raises(InputError, match="right image"):
        DF.init_from_static_stereo(kf, seq.rig.T_right_left, (seq.f, seq.f, seq.cx, seq.cy))
    with pytest.raises(InputError):
        DF.init_from_depth(kf, p0.gt.depth[:10])
    with pytest.raises(InputError):
        DF.init_from_disparity(kf, p0.gt.disparity, -1.0, 0.1)
    with pytest.raises(InputError):
        DF.observe_frame(kf, Frame.from_images(p0.left[:100]), np.eye(4), (seq.f, seq.f, seq.cx, seq.cy))
    with pytest.raises(ConfigError):
        DepthConfig(min_epl_length=40.0)
    with pytest.raises(ConfigError):
        DepthConfig(min_depth=0.0)

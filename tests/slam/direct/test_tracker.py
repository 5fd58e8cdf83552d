"""Direct SE(3) tracking on a rendered pair with exact depth."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.geometry.lie import se3_log, so3_exp
from stereoslam.slam.direct import depth_filter as DF
from stereoslam.slam.direct.config import TrackerConfig
from stereoslam.slam.direct.keyframe import Frame, Keyframe
from stereoslam.slam.direct.tracker import frame_levels, make_reference, track


@pytest.fixture(scope="module")
def pair_320(room_sequence, look):
    T0 = look(np.array([0.2, 0.1, -0.3]), 0.7)
    # 5 cm translation and 3 degrees of rotation about a tilted axis
    axis = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    t = np.array([0.03, -0.02, 0.0346])
    t *= 0.05 / np.linalg.norm(t)
    T_rel = np.eye(4)
    T_rel[:3, :3] = so3_exp(np.radians(3.0) * axis)
    T_rel[:3, 3] = t
    T1 = T0 @ T_rel
    seq = room_sequence([T0, T1], size=(320, 240), ss=2)
    return seq, seq.pair(0), seq.pair(1), np.linalg.inv(T1) @ T0


def _errors(T_est, T_true):
    E = np.linalg.inv(T_true) @ T_est
    return np.linalg.norm(E[:3, 3]), np.degrees(np.linalg.norm(se3_log(E)[3:]))


def test_converges_from_5cm_3deg_to_1mm_005deg(pair_320):
    seq, p0, p1, T_true = pair_320
    kf = Keyframe.empty(0, Frame.from_images(p0.left), np.eye(4))
    assert DF.init_from_depth(kf, p0.gt.depth) > 20000
    ref = kf.reference(seq.f, seq.f, seq.cx, seq.cy)
    f1 = Frame.from_images(p1.left)
    res = track(ref, f1.levels, np.eye(4))
    dt, dr = _errors(res.T_frame_ref, T_true)
    t0, r0 = _errors(np.eye(4), T_true)
    assert t0 == pytest.approx(0.05, rel=1e-6) and r0 == pytest.approx(3.0, rel=1e-6)
    assert res.ok and not res.diverged
    assert dt <= 1e-3 and dr <= 0.05
    assert res.good_per_good_bad > 0.9
    assert set(res.iterations) == {4, 3, 2, 1}


def test_black_frame_is_lost(pair_320):
    seq, p0, _, T_true = pair_320
    kf = Keyframe.empty(0, Frame.from_images(p0.left), np.eye(4))
    DF.init_from_depth(kf, p0.gt.depth)
    ref = kf.reference(seq.f, seq.f, seq.cx, seq.cy)
    black = frame_levels(np.zeros_like(p0.left))
    res = track(ref, black, T_true)
    assert not res.ok
    assert res.good_per_good_bad < 0.5


def test_make_reference_levels_and_points(pair_320):
    seq, p0, _, _ = pair_320
    lv = frame_levels(p0.left)
    idepth = (1.0 / p0.gt.depth).astype(np.float32)
    idepth[:, :100] = np.nan
    ref = make_reference(lv, idepth, np.full_like(idepth, 1e-4), seq.f, seq.f, seq.cx, seq.cy)
    assert ref.n_points(0) == int(np.isfinite(idepth).sum())
    assert [s for s in ref.shapes] == [(240, 320), (120, 160), (60, 80), (30, 40), (15, 20)]
    # level-0 points re-project onto their pixels
    P = ref.points[0]
    u = P[:, 0] / P[:, 2] * seq.f + seq.cx
    assert u.min() >= 100 - 1e-3
    for lvl in range(1, 5):
        assert 0 < ref.n_points(lvl) < ref.n_points(lvl - 1)


def test_bad_inputs(pair_320):
    seq, p0, _, _ = pair_320
    lv = frame_levels(p0.left)
    idepth = (1.0 / p0.gt.depth).astype(np.float32)
    ref = make_reference(lv, idepth, np.full_like(idepth, 1e-4), seq.f, seq.f, seq.cx, seq.cy)
    with pytest.raises(InputError):
        track(ref, lv, np.eye(3))
    with pytest.raises(InputError):
        track(ref, lv[:3], np.eye(4))
    with pytest.raises(InputError):
        track(ref, frame_levels(p0.left[:200]), np.eye(4))
    with pytest.raises(InputError):
        make_reference(lv, idepth[:10], idepth[:10], 1, 1, 0, 0)
    with pytest.raises(ConfigError):
        TrackerConfig(min_level=3, max_level=2)
    with pytest.raises(ConfigError):
        TrackerConfig(huber_delta=0)
    with pytest.raises(ConfigError):
        TrackerConfig(max_iterations=(5, 20))

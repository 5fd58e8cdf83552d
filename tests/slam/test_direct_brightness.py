"""Direct VO on the simulated room under a brightness change and a large jump (issue 15).

- the affine brightness model recovers a known gain and offset (a = 1.3, b = -20) within 1 %,
  and tracking under that change converges as well as without it;
- a 1.2 m forward jump between two frames (frames skipped: 1.2 s after 0.1 m steps at 10 Hz)
  is tracked thanks to the constant-velocity prior, and is lost in place without it.
"""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.geometry.lie import se3_exp, se3_inverse
from stereoslam.io.sources import open_source
from stereoslam.slam.direct import depth_filter as DF
from stereoslam.slam.direct.config import TrackerConfig, VOConfig
from stereoslam.slam.direct.keyframe import Frame, Keyframe
from stereoslam.slam.direct.system import DirectStereoSLAM
from stereoslam.slam.direct.tracker import track

GAIN, OFFSET = 1.3, -20.0


@pytest.fixture(scope="module")
def room_pair():
    pairs = list(open_source("sim:room?frames=3&size=320x240&path=circle&rate=10"))
    p0, p2 = pairs[0], pairs[2]
    rig = p0.rig
    intr = (rig.f, rig.f, rig.cx, rig.cy)
    kf = Keyframe.empty(0, Frame.from_images(p0.left, p0.right), np.eye(4))
    DF.init_from_depth(kf, p0.gt.depth)
    ref = kf.reference(*intr, min_level=1)
    T_true = se3_inverse(p2.gt.T_world_cam) @ p0.gt.T_world_cam  # T_frame_kf
    return ref, p2.left, T_true


def _pose_error(T, T_true):
    E = se3_inverse(T_true) @ T
    ang = np.degrees(np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)))
    return float(np.linalg.norm(E[:3, 3])), float(ang)


def _track(ref, img, cfg=None):
    # start 3 cm / 1.7 deg away from the truth's neighbourhood: from the previous pose
    return track(ref, Frame.from_images(img).levels, np.eye(4), cfg)


def test_affine_model_recovers_gain_and_offset(room_pair):
    ref, img, T_true = room_pair
    changed = np.clip(np.round(GAIN * img.astype(np.float64) + OFFSET), 0, 255).astype(np.uint8)
    assert (changed >= 250).mean() > 0.001  # some pixels saturate: the exposure limits drop them
    base = _track(ref, img)
    res = _track(ref, changed)
    assert base.ok and res.ok
    # I_kf ~ a0 I + b0 (the two rendered views already differ a little: interpolation and
    # shading) and I_kf ~ a1 (GAIN I + OFFSET) + b1, so GAIN = a0 / a1, OFFSET = (b0 - b1) / a1
    (a0, b0), (a1, b1) = base.affine, res.affine
    assert a0 / a1 == pytest.approx(GAIN, rel=0.01)
    assert (b0 - b1) / a1 == pytest.approx(OFFSET, rel=0.01)


def test_tracking_under_the_change_converges_as_without(room_pair):
    ref, img, T_true = room_pair
    changed = np.clip(np.round(GAIN * img.astype(np.float64) + OFFSET), 0, 255).astype(np.uint8)
    t0, r0 = _pose_error(_track(ref, img).T_frame_ref, T_true)
    t1, r1 = _pose_error(_track(ref, changed).T_frame_ref, T_true)
    assert t0 < 2e-3 and r0 < 0.05
    assert t1 < 2e-3 and r1 < 0.05
    assert t1 < 2.0 * t0 + 5e-4
    # without the brightness model the same change costs accuracy (or the track)
    plain = _track(ref, changed, TrackerConfig(affine=False))
    t2, _ = _pose_error(plain.T_frame_ref, T_true)
    assert not plain.ok or t2 > 2.0 * t1


def test_bad_brightness_inputs(room_pair):
    ref, img, _ = room_pair
    with pytest.raises(InputError, match="affine_init"):
        track(ref, Frame.from_images(img).levels, np.eye(4), None, (0.0, 0.0))
    with pytest.raises(ConfigError, match="exposure_limits"):
        TrackerConfig(exposure_limits=(250.0, 5.0))
    with pytest.raises(ConfigError, match="exposure_limits"):
        TrackerConfig(exposure_limits=(5.0,))


def _run_jump(motion_model: bool):
    # 0.1 m steps at 10 Hz along the room's long axis, then frame 17: 1.2 m further, 1.2 s later
    pairs = list(open_source("sim:room?frames=24&size=320x240&path=straight&speed=1&rate=10"))
    sub = [pairs[i] for i in (0, 1, 2, 3, 4, 5, 17)]
    gt = np.array([p.gt.T_world_cam for p in sub])
    s = DirectStereoSLAM(sub[0].rig, VOConfig(motion_model=motion_model))
    for p in sub:
        s.process(p)
    _, T, ok = s.trajectory()
    err = [np.linalg.norm((se3_inverse(T[0]) @ T[i])[:3, 3] - (se3_inverse(gt[0]) @ gt[i])[:3, 3])
           for i in range(len(sub))]
    jump = np.linalg.norm(gt[-1][:3, 3] - gt[-2][:3, 3])
    return ok, np.array(err), jump


def test_constant_velocity_prior_tracks_a_1m2_jump():
    ok, err, jump = _run_jump(True)
    assert jump == pytest.approx(1.2, abs=1e-6)
    assert ok.all()
    assert err[-1] < 0.02  # 2 cm after the 1.2 m jump
    ok0, err0, _ = _run_jump(False)
    assert err0[:-1].max() < 0.01  # the small steps are tracked either way ...
    assert not ok0[-1] or err0[-1] > 0.5  # ... but without the prior the jump is not


def test_time_based_prediction_counts_the_gap():
    s = DirectStereoSLAM(list(open_source("sim:room?frames=1&size=320x240"))[0].rig)
    s._V = se3_exp(np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0]))
    s._t_last, s._dt_V = 0.5, 0.1
    assert s._steps(1.7) == pytest.approx(12.0)
    assert s._predict(12.0)[2, 3] == pytest.approx(1.2)
    s._dt_V = None  # no timing: frames since the last tracked one
    assert s._steps(1.7) == 1.0


def _first_step_error(hypotheses: bool, monkeypatch) -> float:
    """Position error (m) after a first step of 0.4 m (16 % of the keyframe's mean depth):
    frames 0, 4, 8 of a straight 0.1 m-per-frame run, no motion known before the first."""
    from stereoslam.slam.direct import system as SY

    if not hypotheses:
        monkeypatch.setattr(SY.DirectStereoSLAM, "_forward_hypotheses", lambda self: [])
    pairs = list(open_source("sim:room?frames=9&size=320x240&path=straight&speed=1&rate=10"))
    sub = [pairs[i] for i in (0, 4, 8)]
    s = DirectStereoSLAM(sub[0].rig)
    for p in sub:
        s.process(p)
    _, T, ok = s.trajectory()
    assert ok.all()
    gt = [p.gt.T_world_cam for p in sub]
    return float(np.linalg.norm((se3_inverse(T[0]) @ T[1])[:3, 3] - (se3_inverse(gt[0]) @ gt[1])[:3, 3]))


def test_the_first_frame_s_forward_start_poses_track_a_first_step_of_0m4(monkeypatch):
    assert _first_step_error(True, monkeypatch) < 0.005
    assert _first_step_error(False, monkeypatch) > 0.1  # from the keyframe's pose alone it is not


def test_motion_scale_is_the_median_depth_ratio():
    from stereoslam.slam.direct.system import motion_scale

    assert motion_scale([10.0, 20.0, 40.0], 0.0, 1.0) == pytest.approx(20.0 / 21.0)
    # the ratio of a point's depth under two offsets, Z_new / Z_old = (d + c_old) / (d + c_new)
    assert motion_scale([10.0, 30.0], 1.0, 0.0) == pytest.approx((11.0 / 10.0 + 31.0 / 30.0) / 2)
    assert motion_scale([-2.0, 5.0, 9.0], 0.0, 1.0) == pytest.approx((5 / 6 + 9 / 10) / 2)  # d + c <= 0 left out
    assert motion_scale([], 0.0, 1.0) == 1.0


def test_the_forward_start_poses_are_tried_on_the_first_tracked_frame_only(monkeypatch):
    """Also where the timestamps do not increase (a source without times): the motion is known
    once a frame was tracked after another."""
    import dataclasses

    from stereoslam.slam.direct import system as SY

    calls = []
    real = SY.DirectStereoSLAM._forward_hypotheses
    monkeypatch.setattr(SY.DirectStereoSLAM, "_forward_hypotheses", lambda self: calls.append(1) or real(self))
    pairs = [dataclasses.replace(p, timestamp=0.0)
             for p in open_source("sim:room?frames=6&size=160x120&path=straight&speed=1&rate=10")]
    s = DirectStereoSLAM(pairs[0].rig)
    assert all(s.process(p).tracked for p in pairs)
    assert len(calls) == 1

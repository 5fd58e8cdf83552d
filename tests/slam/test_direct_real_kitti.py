"""Direct stereo VO on the real KITTI odometry 01 slice (``../shared/data/real``; skipped where
it is absent): 1241x376 frames about 1 m apart, auto-exposure, saturated sky."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from stereoslam.geometry.trajectory import trajectory_error

N = 12


@pytest.fixture(scope="module")
def kitti(shared_dir):
    folder = shared_dir / "data" / "real" / "kitti_odometry" / "sequences" / "01"
    if not folder.is_dir():
        pytest.skip(f"{folder} is not present on this machine")
    from stereoslam.io.sources import open_source

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no times.txt
        pairs = list(open_source(str(folder)))[:N]
    gt = np.array([p.gt.T_world_cam for p in pairs])
    return pairs, gt


def test_direct_vo_tracks_every_frame_and_beats_the_orb_peer(kitti):
    from stereoslam.bench.vo import orb_stereo_vo
    from stereoslam.slam.direct.system import DirectStereoSLAM

    pairs, gt = kitti
    s = DirectStereoSLAM(pairs[0].rig)
    outs = [s.process(p) for p in pairs]
    _, T, ok = s.trajectory()
    assert ok.all()
    # the pyramid comes from the width: coarsest tracking level 40-80 px wide (1241 >> 4 = 77)
    assert s.cfg.tracker.max_level == 4
    # the affine brightness model is estimated, sky pixels (>= 250) are left out of the keyframes
    assert all(o.track is None or o.track.affine[0] > 0 for o in outs)
    kf = s.keyframes[0]
    if kf.frame is not None:
        assert np.all(kf.frame.image[kf.valid] < 250)
    err = trajectory_error(T, gt).as_dict()
    T_orb, _ = orb_stereo_vo(pairs, n_features=2000)
    err_orb = trajectory_error(T_orb, gt).as_dict()
    assert err["ate_percent"] < err_orb["ate_percent"]
    assert err["ate_percent"] < 2.0
    # every frame moves about 1 m: no frame is stuck at the previous pose
    steps = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)
    assert steps.min() > 0.9 and steps.max() < 1.15


def test_static_stereo_is_metric_on_kitti(kitti):
    """Full-resolution static stereo of the first keyframe agrees with OpenCV's SGBM."""
    import cv2

    from stereoslam.slam.direct import depth_filter as DF
    from stereoslam.slam.direct.config import DepthConfig
    from stereoslam.slam.direct.keyframe import Frame, Keyframe

    pairs, _ = kitti
    p = pairs[0]
    rig = p.rig
    kf = Keyframe.empty(0, Frame.from_images(p.left, p.right), np.eye(4))
    st = DF.init_from_static_stereo(kf, rig.T_right_left, (rig.f, rig.f, rig.cx, rig.cy), DepthConfig())
    assert st["valid"] > 20000
    sgbm = cv2.StereoSGBM_create(0, 128, 5, 8 * 25, 32 * 25, 1, 0, 10, 100, 2, cv2.STEREO_SGBM_MODE_SGBM_3WAY)
    ref = sgbm.compute(p.left, p.right).astype(np.float32) / 16
    d = kf.idepth() * rig.f * rig.baseline
    m = np.isfinite(d) & (ref > 0)
    e = np.abs(d[m] - ref[m])
    assert np.median(e) < 0.5
    assert (e > 3).mean() < 0.1


def test_the_slice_s_disparity_offset_is_self_calibrated(shared_dir):
    """With the slice's calibration the disparities are about 1 px short of what the motion
    implies (the path comes out 7 % long); the VO finds that offset from consecutive keyframes,
    without ground truth, and its ATE falls below 1 % of the path."""
    folder = shared_dir / "data" / "real" / "kitti_odometry" / "sequences" / "01"
    if not folder.is_dir():
        pytest.skip(f"{folder} is not present on this machine")
    from dataclasses import replace

    from stereoslam.io.sources import open_source
    from stereoslam.slam.direct.config import VOConfig
    from stereoslam.slam.direct.system import run_vo

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no times.txt
        pairs = list(open_source(str(folder)))
    gt = np.array([p.gt.T_world_cam for p in pairs])
    on = run_vo(pairs)
    off = run_vo(pairs, replace(VOConfig(), calibrate_doffs=False))
    assert on.tracked.all()
    assert 0.5 < on.disparity_offset < 2.0
    e_on = trajectory_error(on.T_world_cam, gt).as_dict()["ate_percent"]
    e_off = trajectory_error(off.T_world_cam, gt).as_dict()["ate_percent"]
    assert e_on < 1.0 and e_on < 0.5 * e_off


def _slice(shared_dir, start: int, step: int = 1):
    """The frames ``start, start + step, ...`` of the slice, renumbered from 0 at 10 Hz: a
    shorter run, as a user's own recording would start somewhere in a drive."""
    folder = shared_dir / "data" / "real" / "kitti_odometry" / "sequences" / "01"
    if not folder.is_dir():
        pytest.skip(f"{folder} is not present on this machine")
    from dataclasses import replace

    from stereoslam.io.sources import open_source

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no times.txt
        pairs = list(open_source(str(folder)))[start::step]
    pairs = [replace(p, index=i, timestamp=0.1 * i) for i, p in enumerate(pairs)]
    return pairs, np.array([p.gt.T_world_cam for p in pairs])


def test_a_run_that_starts_at_speed_finds_its_first_step(shared_dir):
    """Started at frame 20 the car already moves 0.95 m per frame and nothing predicts it: from
    the keyframe's own pose alone the first four steps came out 27-63 % too long. The first
    frame's forward and backward start poses find them."""
    from stereoslam.slam.direct.system import run_vo

    pairs, gt = _slice(shared_dir, 20)
    res = run_vo(pairs[:8])
    steps = np.linalg.norm(np.diff(res.T_world_cam[:, :3, 3], axis=0), axis=1)
    truth = np.linalg.norm(np.diff(gt[:8, :3, 3], axis=0), axis=1)
    assert res.tracked.all()
    assert np.abs(steps / truth - 1).max() < 0.1


def test_motions_tracked_before_the_offset_was_known_are_rescaled(shared_dir, monkeypatch):
    """Started at frame 25 (26 frames), the offset is known only after several keyframe pairs:
    until then every step came out about 5 % long, 2.1 % ATE. Rescaling those keyframes'
    motions once the offset is known brings the run to what the true offset from the start
    gives (0.07 %)."""
    from stereoslam.slam.direct import system as SY

    pairs, gt = _slice(shared_dir, 25)
    res = SY.run_vo(pairs)
    e = trajectory_error(res.T_world_cam, gt).as_dict()["ate_percent"]
    monkeypatch.setattr(SY.DirectStereoSLAM, "_rescale_past", lambda *a: None)
    e_kept = trajectory_error(SY.run_vo(pairs).T_world_cam, gt).as_dict()["ate_percent"]
    assert res.tracked.all()
    assert 0.5 < res.disparity_offset < 2.0
    assert e < 0.6 and e < 0.3 * e_kept


def test_the_written_trajectory_is_the_rescaled_one(shared_dir, tmp_path):
    """``trajectory.tum`` is streamed frame by frame and rewritten at the end with the final
    poses: evo on the files gives the ATE the run reports, also where the offset rescaled the
    first frames after they were streamed."""
    from stereoslam.io.tum import read_tum
    from stereoslam.pipeline.runs.vo import run_vo_to_dir

    pairs, gt = _slice(shared_dir, 25)
    res = run_vo_to_dir(pairs, None, tmp_path / "vo")
    t, T = read_tum(tmp_path / "vo" / "trajectory.tum")
    assert len(t) == len(pairs)
    np.testing.assert_allclose(T[:, :3, 3], res.T_world_cam[:, :3, 3], atol=1e-6)
    e_file = trajectory_error(T, gt).as_dict()["ate_percent"]
    assert e_file == pytest.approx(trajectory_error(res.T_world_cam, gt).as_dict()["ate_percent"], abs=1e-4)
    assert e_file < 0.6

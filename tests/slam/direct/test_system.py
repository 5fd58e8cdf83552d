"""End-to-end stereo VO / SLAM on a rendered two-round circle through the textured room."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.geometry.trajectory import trajectory_error, umeyama
from stereoslam.pipeline.runs.vo import run_vo_to_dir
from stereoslam.slam.direct.config import VOConfig
from stereoslam.slam.direct.system import STAGES, DirectStereoSLAM, run_vo
from stereoslam.types import StereoPair

N_FRAMES = 100


@pytest.fixture(scope="module")
def circle_seq(room_sequence, circle):
    poses = circle(N_FRAMES, radius=0.5, rounds=2.0)
    seq = room_sequence(poses, size=(160, 120))
    return [seq.pair(i) for i in range(len(seq))], poses


@pytest.fixture(scope="module")
def vo_result(circle_seq):
    pairs, _ = circle_seq
    return run_vo(pairs)


@pytest.fixture(scope="module")
def slam_result(circle_seq):
    pairs, _ = circle_seq
    return run_vo(pairs, dataclasses.replace(VOConfig(), slam=True))


def test_vo_accuracy_and_outputs(vo_result, circle_seq):
    _, poses = circle_seq
    res = vo_result
    assert res.tracked.all()
    err = trajectory_error(res.T_world_cam, poses)
    assert err.path_length_m > 5.0
    assert err.ate_percent < 1.0
    assert res.n_keyframes >= 5
    assert res.cloud_xyz.shape[0] > 1000 and res.cloud_rgb.shape == res.cloud_xyz.shape
    assert res.cloud[0] is res.cloud_xyz
    # the cloud lies on the room's walls: every point is near one of the 6 planes
    # (the world frame is the first camera's, so map the points back to the room frame)
    P = res.cloud_xyz @ poses[0][:3, :3].T + poses[0][:3, 3]
    box = np.array([[-2.0, 2.0], [-1.2, 1.2], [-2.5, 2.5]])
    dist = np.min(np.abs(P[:, :, None] - box[None]), axis=(2)).min(axis=1)
    assert np.median(dist) < 0.05  # VO drift included; random points would be ~0.5 m off
    table = res.timing_table()
    assert set(STAGES) <= set(table)
    assert table["tracking"]["mean_ms"] > 0 and table["depth_update"]["mean_ms"] > 0
    assert "keyframe_creation" in res.format_timing_table()


def test_slam_loop_closure_beats_vo(slam_result, vo_result, circle_seq):
    _, poses = circle_seq
    e_vo = trajectory_error(vo_result.T_world_cam, poses)
    e_slam = trajectory_error(slam_result.T_world_cam, poses)
    assert slam_result.n_loop_closures >= 1
    assert e_slam.ate_rmse_m < e_vo.ate_rmse_m
    assert e_slam.ate_percent < 0.5
    assert slam_result.timing_table()["graph_optimisation"]["total_s"] > 0


def test_blackout_is_lost_then_relocalised(room_sequence, circle, tmp_path):
    # half the speed of circle_seq: 3 cm and 1.8 degrees per frame, so that after a 10-frame
    # black-out the camera still overlaps the recent keyframes
    poses = circle(200, radius=0.5, rounds=2.0)[:40]
    rs = room_sequence(poses, size=(160, 120))
    black = set(range(15, 25))
    seq = []
    for p in (rs.pair(i) for i in range(40)):
        if p.index in black:
            z = np.zeros_like(p.left)
            p = StereoPair(z, z.copy(), p.timestamp, p.rig, p.gt, p.index)
        seq.append(p)
    lost_seen = []
    res = run_vo_to_dir(seq, None, tmp_path, progress=lambda o: lost_seen.append(not o.tracked))
    assert not res.tracked[list(black)].any()
    assert res.tracked[:15].all()
    assert res.tracked[25:].mean() >= 0.9  # relocalised and continued
    assert res.tracked[25:28].any()
    from stereoslam.io.tum import read_tum

    t, T = read_tum(tmp_path / "trajectory.tum")
    np.testing.assert_allclose(t, res.t[res.tracked])  # every tracked frame, no gaps
    err = trajectory_error(res.T_world_cam, poses)
    assert err.ate_percent < 2.0


def test_kill_mid_run_leaves_valid_trajectory(circle_seq, tmp_path):
    pairs, _ = circle_seq

    def stop(o):
        if o.index == 7:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_vo_to_dir(pairs[:20], None, tmp_path, progress=stop)
    from stereoslam.io.tum import read_tum

    t, T = read_tum(tmp_path / "trajectory.tum")
    assert len(t) == 8
    np.testing.assert_allclose(t, [p.timestamp for p in pairs[:8]])
    assert np.isfinite(T).all()


def test_output_folder(circle_seq, tmp_path):
    pairs, _ = circle_seq
    res = run_vo_to_dir(pairs[:12], dataclasses.replace(VOConfig(), slam=True), tmp_path)
    for name in ("trajectory.tum", "keyframes.tum", "cloud.ply", "timing.json", "config.json"):
        assert (tmp_path / name).is_file()
    from stereoslam.io.ply import read_ply

    xyz, rgb = read_ply(tmp_path / "cloud.ply")
    # the run streams the cloud into cloud.ply keyframe by keyframe and holds none of it
    assert res.cloud_path == tmp_path / "cloud.ply" and len(res.cloud_xyz) == 0
    assert xyz.shape == (res.n_cloud_points, 3) and res.n_cloud_points > 1000
    held = run_vo(pairs[:12], dataclasses.replace(VOConfig(), slam=True))  # the same run, cloud in memory
    np.testing.assert_array_equal(xyz, held.cloud_xyz.astype(np.float32))
    np.testing.assert_array_equal(rgb, held.cloud_rgb)


def test_ate_matches_evo(vo_result, circle_seq, tmp_path):
    evo_ape = pytest.importorskip("evo.main_ape")
    from evo.core import metrics
    from evo.core.trajectory import PoseTrajectory3D

    _, poses = circle_seq
    t = vo_result.t
    est = PoseTrajectory3D(poses_se3=list(vo_result.T_world_cam), timestamps=t)
    ref = PoseTrajectory3D(poses_se3=list(poses), timestamps=t)
    r = evo_ape.ape(ref, est, metrics.PoseRelation.translation_part, align=True, correct_scale=False)
    ours = trajectory_error(vo_result.T_world_cam, poses)
    assert ours.ate_rmse_m == pytest.approx(r.stats["rmse"], rel=1e-6)


def test_umeyama_recovers_a_known_transform():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(30, 3))
    from stereoslam.geometry.lie import so3_exp

    R = so3_exp(np.array([0.3, -0.2, 0.5]))
    dst = 2.0 * src @ R.T + np.array([1.0, 2.0, 3.0])
    R2, t2, s2 = umeyama(src, dst, with_scale=True)
    np.testing.assert_allclose(R2, R, atol=1e-10)
    np.testing.assert_allclose(t2, [1, 2, 3], atol=1e-10)
    assert s2 == pytest.approx(2.0)


def test_bad_inputs(circle_seq):
    pairs, _ = circle_seq
    with pytest.raises(InputError):
        DirectStereoSLAM("not a rig")
    with pytest.raises(InputError):
        run_vo([])
    with pytest.raises(InputError):
        run_vo(pairs, max_frames=0)
    nocal = [StereoPair(pairs[0].left, pairs[0].right, 0.0)]
    with pytest.raises(InputError, match="calibration"):
        run_vo(nocal)
    with pytest.raises(ConfigError):
        VOConfig(stereo_init="magic")
    with pytest.raises(ConfigError):
        dataclasses.replace(VOConfig(), levels=3)
    with pytest.raises(InputError):
        trajectory_error(np.zeros((3, 4, 4)), np.zeros((4, 4, 4)))


def test_sim3_pose_graph_mode(circle_seq, vo_result):
    pairs, poses = circle_seq
    res = run_vo(pairs, dataclasses.replace(VOConfig(), sim3=True, slam=True))
    assert res.n_loop_closures >= 1
    # a stereo rig measures scale: the optimised similarities keep scale 1
    np.testing.assert_allclose(np.linalg.det(res.T_world_kf[:, :3, :3]), 1.0, atol=1e-3)
    e_sim3 = trajectory_error(res.T_world_cam, poses)
    assert e_sim3.ate_rmse_m < trajectory_error(vo_result.T_world_cam, poses).ate_rmse_m

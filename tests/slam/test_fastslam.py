"""FastSLAM 1.0/2.0 on the landmark world: accuracy, invariants, memory sharing, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import ConfigError, InputError
from stereoslam.geometry.trajectory import align_rigid, ate_rmse
from stereoslam.io.landmark_map import read_map_csv
from stereoslam.pipeline.runs.fastslam_outputs import write_fastslam_outputs
from stereoslam.sim.landmark_world import default_rig, make_landmark_world, room_scenario
from stereoslam.sim.paths import T_base_cam
from stereoslam.slam.fastslam.evaluate import evaluate_fastslam
from stereoslam.slam.fastslam.filter import FastSLAM, FastSLAMConfig, run_fastslam, weighted_mean_pose
from stereoslam.slam.fastslam.observations import (
    LandmarkObservations,
    read_observation_csv,
    write_observation_csv,
)


@pytest.fixture(scope="module")
def room_log():
    """Kalomiros and Lygouras's scenario: 2 rounds at 0.15 m/s, 10 Hz, 0.5 px noise, 5 % wheel noise."""
    return room_scenario(rounds=2, seed=0)


def _check_pool(slam: FastSLAM) -> None:
    """Reference counts equal the table references; free slots are unreferenced and distinct."""
    used = slam.slot[slam.slot >= 0]
    counts = np.bincount(used, minlength=slam.mu.shape[0])
    np.testing.assert_array_equal(counts, slam.ref)
    free = slam.free[: slam.nfree[0]]
    assert len(np.unique(free)) == len(free)
    assert np.all(slam.ref[free] == 0)
    assert len(free) + np.count_nonzero(slam.ref) == slam.mu.shape[0]


# ------------------------------------------------------------------ targets
@pytest.mark.parametrize("version", [1, 2])
def test_ten_particles_known_association_meets_targets(room_log, version):
    res = run_fastslam(room_log, FastSLAMConfig(n_particles=10, version=version, association="known"))
    acc = evaluate_fastslam(res, room_log)
    assert acc.ate_mean <= 0.03, acc
    assert acc.map_rmse <= 0.05, acc
    assert acc.n_matched == acc.n_true_seen  # one map landmark per landmark seen
    # and the filter beats dead reckoning by far
    dr = FastSLAM(room_log.rig, FastSLAMConfig(n_particles=1, version=1, odom_noise_frac=0,
                                                sigma_v_min=0, sigma_omega_min=0, sigma_lateral=0),
                  T_base_cam=room_log.T_base_cam, T_world_base0=room_log.T_world_base_true[0])
    T_dr = []
    for i in range(len(room_log)):
        dr.step(np.zeros((0, 3)), v=room_log.v[i] if i else 0, omega=room_log.omega[i] if i else 0,
                dt=room_log.t[i] - room_log.t[i - 1] if i else 0)
        T_dr.append(dr.T[0].copy())
    assert ate_rmse(np.stack(T_dr), room_log.T_world_base_true) > 3 * acc.ate_mean


@pytest.mark.parametrize("version", [1, 2])
def test_ml_association_meets_target(room_log, version):
    res = run_fastslam(room_log, FastSLAMConfig(n_particles=10, version=version, association="ml"))
    acc = evaluate_fastslam(res, room_log)
    assert acc.ate_mean <= 0.05, acc
    assert acc.n_matched >= 0.95 * acc.n_true_seen
    assert acc.n_map <= 1.5 * acc.n_true_seen  # few duplicates


def test_existence_counter_removes_clutter():
    log = room_scenario(n_frames=300, seed=4, clutter=3.0)
    on = run_fastslam(log, FastSLAMConfig(n_particles=10, association="ml", existence=True))
    off = run_fastslam(log, FastSLAMConfig(n_particles=10, association="ml", existence=False))
    spurious_on = int(np.count_nonzero(on.landmarks.ids < 0))
    spurious_off = int(np.count_nonzero(off.landmarks.ids < 0))
    assert spurious_off > 200  # ~3 per frame start landmarks without the counter
    # the survivors left the field of view within two frames of being created (negative
    # evidence only counts inside the perceptual range)
    assert spurious_on < 0.15 * spurious_off
    assert evaluate_fastslam(on, log).ate_mean <= 0.05


def test_six_dof_filter_and_incremental_pose_input(room_log):
    log = room_scenario(n_frames=400, seed=1)
    res = run_fastslam(log, FastSLAMConfig(n_particles=10, dof=6))
    assert evaluate_fastslam(res, log).ate_mean <= 0.03
    # incremental poses T_prev_cur give the same filter as (v, omega) arcs
    cfg = FastSLAMConfig(n_particles=5, seed=3)
    a = FastSLAM(log.rig, cfg, T_world_base0=log.T_world_base_true[0])
    b = FastSLAM(log.rig, cfg, T_world_base0=log.T_world_base_true[0])
    from stereoslam.geometry.lie import se3_exp

    for i in range(30):
        dt = log.t[i] - log.t[i - 1] if i else 0.0
        v, om = (log.v[i], log.omega[i]) if i else (0.0, 0.0)
        a.step(log.frames[i], v=v, omega=om, dt=dt)
        Tpc = se3_exp([v * dt, 0, 0, 0, 0, om * dt]) if i else None
        b.step(log.frames[i], T_prev_cur=Tpc, dt=dt)
    np.testing.assert_allclose(a.T, b.T, atol=1e-9)


# ------------------------------------------------------------------ must show: SPD covariances
def test_covariances_stay_spd_over_10000_steps():
    log = room_scenario(n_frames=10000, seed=2, pixel_sigma=0.5, dropout=0.3)
    cfg = FastSLAMConfig(n_particles=10, version=2, association="ml", keep_history=False)
    slam = FastSLAM(log.rig, cfg, T_base_cam=log.T_base_cam, T_world_base0=log.T_world_base_true[0])
    n_checked = 0
    for i in range(len(log)):
        dt = log.t[i] - log.t[i - 1] if i else 0.0
        slam.step(log.frames[i], v=log.v[i] if i else 0, omega=log.omega[i] if i else 0, dt=dt)
        if i % 500 == 499 or i == len(log) - 1:
            live = np.nonzero(slam.ref > 0)[0]
            P = slam.P[live]
            assert np.array_equal(P, np.transpose(P, (0, 2, 1)))
            assert np.linalg.eigvalsh(P).min() > 0
            assert np.all(np.isfinite(slam.T)) and np.all(np.isfinite(slam.logw))
            R = slam.T[:, :3, :3]
            np.testing.assert_allclose(R @ np.transpose(R, (0, 2, 1)), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
            _check_pool(slam)
            n_checked += len(live)
    assert slam.n_steps == 10000 and n_checked > 1000
    # still localised after ~80 rounds
    err = np.linalg.norm(slam.mean_pose()[:2, 3] - log.T_world_base_true[-1][:2, 3])
    assert err < 0.1


# ------------------------------------------------------------------ must show: duplicated particles
def test_duplicated_particles_do_not_corrupt_each_other():
    log = room_scenario(n_frames=40, seed=5)
    cfg = FastSLAMConfig(n_particles=8, version=1, resample_threshold=1e-9, seed=1)
    slam = FastSLAM(log.rig, cfg, T_base_cam=log.T_base_cam, T_world_base0=log.T_world_base_true[0])
    for i in range(20):
        dt = log.t[i] - log.t[i - 1] if i else 0.0
        slam.step(log.frames[i], v=log.v[i] if i else 0, omega=log.omega[i] if i else 0, dt=dt)
    # duplicate particle 3 into every particle
    slam._apply_resample(np.full(8, 3))
    base = slam.particle_map(0)
    assert slam.slots_in_use() == len(base)  # shared, not copied
    _check_pool(slam)
    frame = log.frames[20]
    observed = set(frame.ids.tolist())
    dt = log.t[20] - log.t[19]
    slam.step(frame, v=log.v[20], omega=log.omega[20], dt=dt)
    _check_pool(slam)
    Q = cfg.measurement_covariance()
    from stereoslam.slam.fastslam import _kernels as K

    col = {int(i): j for j, i in enumerate(base.ids)}
    cam = slam._cam
    for p in range(8):
        m = slam.particle_map(p)
        for j, i in enumerate(m.ids.tolist()):
            if i not in col:
                continue  # new this frame
            mu0, P0 = base.xyz[col[i]].copy(), base.cov[col[i]].copy()
            if i in observed:
                k = int(np.nonzero(frame.ids == i)[0][0])
                zhat, Hm, Hx = np.empty(3), np.empty((3, 3)), np.empty((3, 3))
                K.measurement_jacobians(slam.T[p], slam.T_base_cam, mu0, cam, slam._dof_idx, zhat, Hm, Hx,
                                        np.empty((5, 3)))
                K.ekf_update3(mu0, P0, Hm, Q, frame.z[k] - zhat, np.empty((7, 3, 3)))
            # each particle's landmark is exactly its own update of the shared prior
            np.testing.assert_allclose(m.xyz[j], mu0, atol=1e-12)
            np.testing.assert_allclose(m.cov[j], P0, atol=1e-15)
    # particles moved differently, so their observed landmarks differ; unobserved ones still shared
    maps = [slam.particle_map(p) for p in range(8)]
    k0 = int(np.nonzero(maps[0].ids == frame.ids[0])[0][0])
    assert len({tuple(np.round(mp.xyz[k0], 12)) for mp in maps}) == 8
    n_obs_old = len(observed & set(col))
    assert slam.slots_in_use() <= len(base) + 8 * len(frame) and slam.slots_in_use() >= len(base) + 7 * n_obs_old


def test_memory_is_shared_after_resampling(room_log):
    res = run_fastslam(room_log, FastSLAMConfig(n_particles=50, version=1, keep_history=False))
    # 1.0 resamples nearly every frame: unshared maps would hold 50 x landmarks EKFs
    assert res.n_resamples > 100
    assert res.slots_in_use.max() < 0.25 * res.landmark_refs.max()


# ------------------------------------------------------------------ association details
def test_ml_descriptor_gating_rejects_a_different_descriptor():
    rig = default_rig()
    desc_a = np.zeros((1, 32), dtype=np.uint8)
    desc_b = np.full((1, 32), 255, dtype=np.uint8)
    z = np.array([[160.0, 120.0, 15.0]])
    for gate, expected in ((None, 1), (40, 2)):
        cfg = FastSLAMConfig(n_particles=2, association="ml", descriptor_max_distance=gate)
        slam = FastSLAM(rig, cfg)
        slam.step(z, descriptors=desc_a)
        slam.step(z + 0.3, descriptors=desc_b)
        assert len(slam.best_map()) == expected
        slam.step(z + 0.3, descriptors=desc_a)  # the original descriptor matches again
        assert len(slam.best_map()) == expected


def test_ml_gates_between_association_and_new_landmark():
    rig = default_rig()
    cfg = FastSLAMConfig(n_particles=1, version=1, association="ml", existence=False)
    slam = FastSLAM(rig, cfg)
    slam.step([[160.0, 120.0, 15.0]])
    S = cfg.measurement_covariance() * 2  # landmark + measurement noise, same pose
    for offset, n_after in ((0.3, 1), (2.2, 1), (30.0, 2)):
        d2 = np.array([offset, 0, 0]) @ np.linalg.solve(S, [offset, 0, 0])
        before = len(slam.best_map())
        slam.step([[160.0 + offset, 120.0, 15.0]])
        if d2 < cfg.gate_chi2:
            assert slam.last_association[0, 0] == 0
        elif d2 < cfg.new_landmark_chi2:
            assert slam.last_association[0, 0] == -1  # ignored
        assert len(slam.best_map()) == max(before, n_after)


# ------------------------------------------------------------------ outputs
def test_outputs_written_and_readable(room_log, tmp_path):
    from stereoslam.io.ply import read_ply
    from stereoslam.io.tum import read_tum

    log = room_scenario(n_frames=120, seed=6)
    res = run_fastslam(log, FastSLAMConfig(n_particles=10))
    paths = write_fastslam_outputs(res, tmp_path, log, boxes=make_landmark_world().boxes)
    t, T = read_tum(paths["trajectory_mean"])
    np.testing.assert_allclose(t, log.t, atol=1e-9)
    np.testing.assert_allclose(T, res.T_world_cam_mean, atol=1e-6)
    _, Tb = read_tum(paths["trajectory_best"])
    np.testing.assert_allclose(Tb, res.T_world_cam_best, atol=1e-6)
    ids, xyz, cov, cnt = read_map_csv(paths["map_csv"])
    np.testing.assert_array_equal(ids, res.landmarks.ids)
    np.testing.assert_allclose(xyz, res.landmarks.xyz, atol=1e-6)
    np.testing.assert_allclose(cov, res.landmarks.cov, rtol=1e-5, atol=1e-15)
    pxyz, _ = read_ply(paths["map_ply"])
    np.testing.assert_allclose(pxyz, res.landmarks.xyz, atol=1e-5)
    assert paths["figure"].stat().st_size > 10000
    import json

    m = json.loads(paths["metrics"].read_text())
    assert m["ate_mean"] < 0.03 and m["landmarks"] == len(res.landmarks)
    assert json.loads(paths["config"].read_text())["n_particles"] == 10


def test_best_trajectory_is_an_ancestral_path(room_log):
    log = room_scenario(n_frames=100, seed=7)
    res = run_fastslam(log, FastSLAMConfig(n_particles=10, version=1))
    assert res.n_resamples > 10
    steps = np.linalg.norm(np.diff(res.T_world_base_best[:, :2, 3], axis=0), axis=1)
    assert steps.max() < 0.05  # a continuous path, not hopping between particles
    assert ate_rmse(res.T_world_cam_best, log.T_world_base_true @ log.T_base_cam) < 0.03


def test_observation_csv_round_trip(tmp_path):
    log = room_scenario(n_frames=30, seed=8)
    p = write_observation_csv(tmp_path / "obs.csv", log)
    back = read_observation_csv(p)
    assert len(back) == len(log) and back.rig == log.rig
    np.testing.assert_allclose(back.T_base_cam, log.T_base_cam)
    np.testing.assert_array_equal(back.v, log.v)
    for a, b in zip(back.frames, log.frames, strict=True):
        np.testing.assert_array_equal(a.z, b.z)
        np.testing.assert_array_equal(a.ids, b.ids)


def test_weighted_mean_pose_and_alignment():
    from stereoslam.sim.paths import planar_to_T

    T = planar_to_T(np.array([[1.0, 2.0, 0.1], [3.0, 2.0, 0.3]]))
    M = weighted_mean_pose(T, np.array([1.0, 3.0]))
    np.testing.assert_allclose(M[:3, 3], [2.5, 2.0, 0.0])
    yaw = np.arctan2(np.sin(0.1) + 3 * np.sin(0.3), np.cos(0.1) + 3 * np.cos(0.3))
    assert np.arctan2(M[1, 0], M[0, 0]) == pytest.approx(yaw)
    rng = np.random.default_rng(0)
    p = rng.normal(size=(50, 3))
    Rt = planar_to_T(np.array([[0.5, -1.0, 0.8]]))[0]
    R, t = align_rigid(p, p @ Rt[:3, :3].T + Rt[:3, 3])
    np.testing.assert_allclose(R, Rt[:3, :3], atol=1e-12)
    np.testing.assert_allclose(t, Rt[:3, 3], atol=1e-12)


# ------------------------------------------------------------------ must show: bad input
def test_bad_input_raises_clear_errors():
    rig = default_rig()
    slam = FastSLAM(rig, FastSLAMConfig(n_particles=3))
    with pytest.raises(InputError, match=r"shape \(K, 3\)"):
        slam.step(np.zeros((4, 2)), ids=np.arange(4))
    with pytest.raises(InputError, match="NaN or inf"):
        slam.step([[10.0, np.nan, 5.0]], ids=[0])
    with pytest.raises(InputError, match="disparities must be >= 0"):
        slam.step([[10.0, 20.0, -1.0]], ids=[0])
    with pytest.raises(InputError, match="id >= 0"):
        slam.step([[10.0, 20.0, 5.0]])
    with pytest.raises(InputError, match="appears twice"):
        slam.step([[10.0, 20.0, 5.0], [30.0, 20.0, 5.0]], ids=[1, 1])
    with pytest.raises(InputError, match="ids must be"):
        slam.step([[10.0, 20.0, 5.0]], ids=[1, 2])
    with pytest.raises(InputError, match="uint8"):
        slam.step([[10.0, 20.0, 5.0]], ids=[1], descriptors=np.zeros((1, 4), dtype=np.float32))
    with pytest.raises(InputError, match="dt must be >= 0"):
        slam.step([[10.0, 20.0, 5.0]], ids=[1], v=0.1, dt=-0.1)
    with pytest.raises(InputError, match="finite"):
        slam.step([[10.0, 20.0, 5.0]], ids=[1], v=np.inf, dt=0.1)
    with pytest.raises(InputError, match="positive semi-definite"):
        slam.step([[10.0, 20.0, 5.0]], ids=[1], dt=0.1, R=-np.eye(3))
    with pytest.raises(ConfigError, match="n_particles"):
        FastSLAMConfig(n_particles=0)
    with pytest.raises(ConfigError, match="version"):
        FastSLAMConfig(version=3)
    with pytest.raises(ConfigError, match="association"):
        FastSLAMConfig(association="nearest")
    with pytest.raises(ConfigError, match="dof"):
        FastSLAMConfig(dof=4)
    with pytest.raises(ConfigError, match="pixel_sigma"):
        FastSLAMConfig(pixel_sigma=0)
    with pytest.raises(ConfigError, match="new_landmark_chi2"):
        FastSLAMConfig(gate_chi2=20, new_landmark_chi2=10)
    with pytest.raises(ConfigError, match="resample_threshold"):
        FastSLAMConfig(resample_threshold=0)
    cam = Camera.from_intrinsics(250, 250, 160, 120, (320, 240))
    T = np.eye(4)
    T[0, 3] = -0.12
    unrect = StereoRig(cam, cam, T, rectified=False)
    with pytest.raises(InputError, match="rectified"):
        FastSLAM(unrect)
    with pytest.raises(InputError, match="T_world_base0"):
        FastSLAM(rig, T_world_base0=np.ones((4, 4)))
    with pytest.raises(InputError, match="ObservationLog"):
        run_fastslam([1, 2, 3])
    with pytest.raises(InputError, match="particle index"):
        slam.particle_map(7)
    # a clean step after all the rejected ones still works and nothing was half-applied
    slam.step([[10.0, 20.0, 5.0]], ids=[1])
    assert slam.n_steps == 1 and len(slam.best_map()) == 1


def test_observations_below_min_valid_disparity_are_ignored():
    slam = FastSLAM(default_rig(), FastSLAMConfig(n_particles=2, min_valid_disparity=2.0))
    slam.step(LandmarkObservations(np.array([[100.0, 100.0, 1.5], [120.0, 100.0, 8.0]]), np.array([0, 1])))
    m = slam.best_map()
    assert m.ids.tolist() == [1]


def test_default_mount_is_the_simulators():
    slam = FastSLAM(default_rig(), FastSLAMConfig(n_particles=1))
    np.testing.assert_array_equal(slam.T_base_cam, T_base_cam())


def test_run_fastslam_stops_at_a_frame_boundary_and_keeps_the_frames_done():
    log = room_scenario(n_frames=12, seed=3)
    full = run_fastslam(log, FastSLAMConfig(n_particles=5, association="known", seed=1))
    calls = []
    def stop():  # asked after each frame: true after the fifth
        calls.append(1)
        return len(calls) >= 5

    part = run_fastslam(log, FastSLAMConfig(n_particles=5, association="known", seed=1), stop=stop)
    assert len(part.t) == 5 and part.T_world_cam_mean.shape == (5, 4, 4)
    np.testing.assert_array_equal(part.T_world_cam_mean, full.T_world_cam_mean[:5])  # same frames, same answer
    assert len(log.head(5)) == 5 and log.head(5).frames == log.frames[:5]

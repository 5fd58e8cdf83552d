"""The landmark world: exact projections, visibility limits, noise model, determinism, errors."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.geometry.triangulation import project_to_stereo
from stereoslam.sim.landmark_world import (
    LandmarkWorldConfig,
    default_rig,
    make_landmark_world,
    observe,
    room_scenario,
    simulate_landmark_log,
    visible_landmarks,
)
from stereoslam.sim.odometry import wheel_odometry
from stereoslam.sim.paths import T_base_cam, make_path, planar_to_T


def _cam_pose(x, y, theta):
    return planar_to_T(np.array([[x, y, theta]]))[0] @ T_base_cam()


def test_world_layout():
    w = make_landmark_world()
    W, H, Z = w.room_size
    assert len(w) == 180 + 2 * (4 + 12)
    x, y = w.xyz[:, 0], w.xyz[:, 1]
    on_wall = np.isclose(x, 0) | np.isclose(x, W) | np.isclose(y, 0) | np.isclose(y, H)
    assert np.count_nonzero(on_wall) >= 180
    assert np.all((w.xyz >= -1e-12) & (w.xyz <= w.room_size + 1e-12))
    np.testing.assert_allclose(np.linalg.norm(w.normals, axis=1), 1.0)
    # wall normals point into the room
    centre = np.array([W / 2, H / 2, 1.0])
    walls = np.nonzero(on_wall[:180])[0]
    assert np.all(np.einsum("ij,ij->i", w.normals[walls], centre - w.xyz[walls]) > 0)
    assert w.descriptors.shape == (len(w), 32) and w.descriptors.dtype == np.uint8
    np.testing.assert_array_equal(w.ids, np.arange(len(w)))


def test_visible_projection_is_exact_and_limits_hold():
    w = make_landmark_world()
    rig = default_rig()
    T = _cam_pose(2.75, 1.2, 0.4)
    ids, z = visible_landmarks(w, T, rig)
    assert len(ids) > 15
    pc = (w.xyz[ids] - T[:3, 3]) @ T[:3, :3]
    uv, d = project_to_stereo(pc, rig)
    np.testing.assert_allclose(z[:, :2], uv, atol=1e-9)
    np.testing.assert_allclose(z[:, 2], d, atol=1e-9)
    wd, ht = rig.size
    assert np.all((z[:, 0] >= 0) & (z[:, 0] <= wd - 1) & (z[:, 1] >= 0) & (z[:, 1] <= ht - 1))
    assert np.all(z[:, 0] - z[:, 2] >= 0) and np.all(z[:, 2] >= 1.0)
    # every landmark in front, inside both images and facing the camera but NOT listed is occluded
    all_pc = (w.xyz - T[:3, 3]) @ T[:3, :3]
    uv_a, d_a = project_to_stereo(np.where(all_pc[:, 2:3] > 0.1, all_pc, np.nan), rig)
    inside = (all_pc[:, 2] > 0.1) & (uv_a[:, 0] >= 0) & (uv_a[:, 0] <= wd - 1) & (uv_a[:, 1] >= 0) \
        & (uv_a[:, 1] <= ht - 1) & (uv_a[:, 0] - d_a >= 0) & (d_a >= 1.0)
    facing = np.einsum("ij,ij->i", w.normals, T[:3, 3] - w.xyz) > 0
    assert set(ids.tolist()) <= set(np.nonzero(inside & facing)[0].tolist())
    # range limit
    ids_near, _ = visible_landmarks(w, T, rig, max_range=2.0)
    assert set(ids_near.tolist()) < set(ids.tolist())
    assert np.all(np.linalg.norm(w.xyz[ids_near] - T[:3, 3], axis=1) <= 2.0)


def test_box_occludes_the_wall_behind_it():
    w = make_landmark_world(LandmarkWorldConfig(boxes=((2.0, 1.8, 2.4, 2.4, 1.5),), n_per_box=0))
    rig = default_rig()
    T = _cam_pose(1.0, 2.1, 0.0)  # looking along +x at the box, the wall x = 5.5 behind it
    ids, _ = visible_landmarks(w, T, rig)
    c = T[:3, 3]
    behind = []
    for i in range(180):
        m = w.xyz[i]
        if not np.isclose(m[0], 5.5):
            continue
        # where the ray crosses the box's x-range, is it inside the box's y and z range?
        for x in (2.0, 2.4):
            s = (x - c[0]) / (m[0] - c[0])
            y, z = c[1] + s * (m[1] - c[1]), c[2] + s * (m[2] - c[2])
            if 1.8 < y < 2.4 and 0 < z < 1.5:
                behind.append(i)
                break
    assert len(behind) >= 3
    assert not set(behind) & set(ids.tolist())
    assert any(np.isclose(w.xyz[i, 0], 5.5) for i in ids)  # the rest of the wall is seen


def test_observation_noise_model():
    w = make_landmark_world()
    rig = default_rig()
    T = _cam_pose(2.75, 1.2, 0.4)
    ids, z = visible_landmarks(w, T, rig)
    rng = np.random.default_rng(0)
    errs = []
    for _ in range(400):
        o = observe(w, T, rig, rng, pixel_sigma=0.5)
        np.testing.assert_array_equal(o.ids, ids)
        errs.append(o.z - z)
    e = np.concatenate(errs)
    C = np.cov(e.T)
    # u_l, v, u_r independent with sigma 0.5: var(d) = 2 sigma^2, cov(u, d) = sigma^2
    np.testing.assert_allclose(C, 0.25 * np.array([[1, 0, 1], [0, 1, 0], [1, 0, 2]]), atol=0.02)
    assert np.all(np.abs(e.mean(0)) < 0.02)


def test_dropout_clutter_and_descriptor_flips():
    w = make_landmark_world()
    rig = default_rig()
    T = _cam_pose(2.75, 1.2, 0.4)
    ids, _ = visible_landmarks(w, T, rig)
    rng = np.random.default_rng(1)
    n_kept, n_clutter, flips, bits = 0, 0, 0, 0
    for _ in range(300):
        o = observe(w, T, rig, rng, dropout=0.25, clutter=2.0, descriptor_flip=0.1)
        real = o.ids >= 0
        n_kept += real.sum()
        n_clutter += (~real).sum()
        d = np.unpackbits(o.descriptors[real] ^ w.descriptors[o.ids[real]], axis=1)
        flips += d.sum()
        bits += d.size
        assert np.all(o.z[~real, 2] >= 1.0)
    assert n_kept / (300 * len(ids)) == pytest.approx(0.75, abs=0.02)
    assert n_clutter / 300 == pytest.approx(2.0, abs=0.2)
    assert flips / bits == pytest.approx(0.1, abs=0.005)


def test_log_matches_path_and_is_deterministic():
    path = make_path("circle", rounds=0.2)
    odo = wheel_odometry(path, seed=1)
    w = make_landmark_world()
    a = simulate_landmark_log(w, path, odo, seed=3)
    b = simulate_landmark_log(w, path, odo, seed=3)
    c = simulate_landmark_log(w, path, odo, seed=4)
    assert len(a) == len(path)
    np.testing.assert_array_equal(a.T_world_base_true, path.T_world_base)
    for fa, fb in zip(a.frames, b.frames, strict=True):
        np.testing.assert_array_equal(fa.z, fb.z)
    assert not np.array_equal(a.frames[5].z, c.frames[5].z)
    assert np.mean([len(f) for f in a.frames]) > 10


def test_room_scenario_defaults_are_kalomiros_lygouras():
    log = room_scenario(n_frames=20)
    assert log.meta["speed"] == 0.15 and log.meta["rate_hz"] == 10.0
    np.testing.assert_allclose(np.diff(log.t), 0.1)
    assert log.rig.size == (320, 240) and log.rig.baseline == pytest.approx(0.12)
    np.testing.assert_allclose(log.v[1:], 0.15, rtol=0.3)


def test_bad_parameters_are_rejected():
    with pytest.raises(ConfigError, match="room_size"):
        LandmarkWorldConfig(room_size=(5.5, -1, 2.5))
    with pytest.raises(ConfigError, match="inside the room"):
        LandmarkWorldConfig(boxes=((5.0, 1.0, 6.0, 2.0, 1.0),))
    with pytest.raises(ConfigError, match="wall_height"):
        LandmarkWorldConfig(wall_height=(1.0, 0.5))
    with pytest.raises(ConfigError, match="n_wall"):
        LandmarkWorldConfig(n_wall=-1)
    w = make_landmark_world()
    rng = np.random.default_rng(0)
    T = _cam_pose(2.0, 2.0, 0.0)
    with pytest.raises(InputError, match="pixel_sigma"):
        observe(w, T, default_rig(), rng, pixel_sigma=-1)
    with pytest.raises(InputError, match="dropout"):
        observe(w, T, default_rig(), rng, dropout=1.5)
    with pytest.raises(InputError, match="4x4"):
        visible_landmarks(w, np.eye(3), default_rig())
    path = make_path("circle", rounds=0.1)
    odo = wheel_odometry(make_path("circle", rounds=0.2))
    with pytest.raises(InputError, match="samples"):
        simulate_landmark_log(w, path, odo)

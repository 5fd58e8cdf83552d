import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.sim.odometry import integrate_unicycle, wheel_odometry
from stereoslam.sim.paths import PATH_KINDS, T_base_cam, make_path, planar_to_T, wrap_angle


@pytest.mark.parametrize("kind", PATH_KINDS)
def test_path_shapes_speed_and_room_margin(kind):
    p = make_path(kind, rounds=1, speed=0.15, rate_hz=10.0)
    n = len(p)
    assert p.T_world_base.shape == (n, 4, 4) and p.xy_theta.shape == (n, 3)
    np.testing.assert_allclose(p.t, np.arange(n) / 10.0)
    # stays >= 1 m from the walls of the 5.5 x 4.2 room
    x, y = p.xy_theta[:, 0], p.xy_theta[:, 1]
    assert x.min() >= 1.0 - 1e-6 and x.max() <= 4.5 + 1e-6
    assert y.min() >= 1.0 - 1e-6 and y.max() <= 3.2 + 1e-6
    # consecutive positions are v*dt apart (chord of the curve) where the robot moves
    step = np.hypot(np.diff(x), np.diff(y))
    moving = (p.v[1:] > 0) & (p.v[:-1] > 0)
    np.testing.assert_allclose(step[moving], 0.015, rtol=2e-3)
    # T_world_base agrees with xy_theta
    np.testing.assert_allclose(p.T_world_base, planar_to_T(p.xy_theta))


@pytest.mark.parametrize("kind", ["circle", "figure8", "random"])
def test_loop_heading_is_tangent_and_omega_is_heading_rate(kind):
    p = make_path(kind, rounds=1, rate_hz=50.0, seed=3)
    d = np.diff(p.xy_theta[:, :2], axis=0)
    chord_dir = np.arctan2(d[:, 1], d[:, 0])
    mid_heading = p.xy_theta[:-1, 2] + 0.5 * wrap_angle(np.diff(p.xy_theta[:, 2]))
    assert np.abs(wrap_angle(chord_dir - mid_heading)).max() < 1e-4
    dth = wrap_angle(np.diff(p.xy_theta[:, 2])) * 50.0
    np.testing.assert_allclose(dth, 0.5 * (p.omega[1:] + p.omega[:-1]), atol=2e-4)
    np.testing.assert_allclose(p.v, 0.15)


def test_circle_is_almost_circular_and_closes_after_a_round():
    p = make_path("circle", rounds=2, rate_hz=10.0)
    c = np.array([2.75, 2.1])
    r = np.hypot(*(p.xy_theta[:, :2] - c).T)
    assert 1.0 < r.min() and r.max() < 1.3  # almost circular round the centre
    assert np.all(p.omega > 0)  # counter-clockwise, always turning left
    period = p.meta["period_s"]
    assert 2 * period * 10 - 1 <= len(p) <= 2 * period * 10 + 1
    # total heading change is two full turns
    assert abs(np.sum(wrap_angle(np.diff(p.xy_theta[:, 2]))) - 4 * np.pi) < 0.1


def test_straight_first_leg_is_a_line_and_n_frames_is_honoured():
    p = make_path("straight", n_frames=50)
    assert len(p) == 50 and p.meta["leg_frames"] >= 50
    np.testing.assert_allclose(p.xy_theta[:, 1], 2.1)
    np.testing.assert_allclose(p.xy_theta[:, 2], 0.0)
    np.testing.assert_allclose(p.xy_theta[:, 0], 1.0 + 0.015 * np.arange(50), atol=1e-12)


def test_seed_changes_random_and_is_deterministic():
    a = make_path("random", rounds=1, seed=1)
    b = make_path("random", rounds=1, seed=1)
    c = make_path("random", rounds=1, seed=2)
    assert np.array_equal(a.xy_theta, b.xy_theta)
    assert len(a) != len(c) or not np.allclose(a.xy_theta, c.xy_theta)


def test_T_base_cam_axes():
    T = T_base_cam(0.3)
    # camera z (optical axis) is base x, camera x is -base y, camera y is -base z
    np.testing.assert_allclose(T[:3, 2], [1, 0, 0])
    np.testing.assert_allclose(T[:3, 0], [0, -1, 0])
    np.testing.assert_allclose(T[:3, 1], [0, 0, -1])
    np.testing.assert_allclose(T[:3, 3], [0, 0, 0.3])
    assert abs(np.linalg.det(T[:3, :3]) - 1) < 1e-12
    p = make_path("straight", n_frames=3)
    Twc = p.T_world_cam()
    np.testing.assert_allclose(Twc[0, :3, 3], [1.0, 2.1, 0.3])
    np.testing.assert_allclose(Twc[0, :3, 2], [1, 0, 0])  # looks along +x on the first leg


@pytest.mark.parametrize("kind", PATH_KINDS)
def test_noise_free_odometry_integrates_to_the_path(kind):
    p = make_path(kind, rounds=1)
    o = wheel_odometry(p, noise_frac=0.0)
    xy = o.integrate(p.xy_theta[0])
    assert np.hypot(*(xy[:, :2] - p.xy_theta[:, :2]).T).max() < 1e-3
    assert np.abs(wrap_angle(xy[:, 2] - p.xy_theta[:, 2])).max() < 1e-9
    assert o.v[0] == 0 and o.omega[0] == 0


def test_odometry_noise_statistics_and_bias():
    p = make_path("circle", rounds=2)
    o = wheel_odometry(p, noise_frac=0.05, seed=4)
    z = (o.v[1:] - o.v_true[1:]) / o.sigma_v[1:]
    assert abs(z.std() - 1.0) < 0.1 and abs(z.mean()) < 0.1
    zo = (o.omega[1:] - o.omega_true[1:]) / o.sigma_omega[1:]
    assert abs(zo.std() - 1.0) < 0.1
    ob = wheel_odometry(p, noise_frac=0.0, bias=(0.01, -0.02))
    np.testing.assert_allclose(ob.v[1:] - ob.v_true[1:], 0.01)
    np.testing.assert_allclose(ob.omega[1:] - ob.omega_true[1:], -0.02)
    # same seed -> same readings
    assert np.array_equal(o.v, wheel_odometry(p, noise_frac=0.05, seed=4).v)


def test_integrate_unicycle_reference_circle():
    # constant v, omega: a circle of radius v/omega
    n = 100
    xy = integrate_unicycle(
        (1.0, 0.0, np.pi / 2), np.full(n, 0.1), np.full(n, 0.1), np.full(n, 0.1)
    )
    np.testing.assert_allclose(np.hypot(xy[:, 0], xy[:, 1]), 1.0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"kind": "spiral"},
        {"rounds": 0},
        {"speed": -1},
        {"rate_hz": 0},
        {"room_size": (0, 4.2)},
        {"room_size": (2.0, 2.0)},
        {"n_frames": 0},
        {"n_frames": 2.5},
        {"seed": -3},
    ],
)
def test_make_path_rejects_bad_parameters(kwargs):
    with pytest.raises(InputError):
        make_path(**kwargs)


def test_odometry_and_mount_reject_bad_parameters():
    p = make_path("circle", n_frames=5)
    with pytest.raises(InputError, match="noise_frac"):
        wheel_odometry(p, noise_frac=-1)
    with pytest.raises(InputError, match="bias"):
        wheel_odometry(p, bias=(0, 0, 0))
    with pytest.raises(InputError, match="RobotPath"):
        wheel_odometry("path")
    with pytest.raises(InputError, match="height"):
        T_base_cam(0)
    with pytest.raises(InputError, match="seed"):
        wheel_odometry(p, seed=-1)
    with pytest.raises(InputError, match="spiral"):
        make_path("spiral")


def test_robot_path_and_integrate_reject_bad_shapes():
    from stereoslam.sim.paths import RobotPath

    p = make_path("circle", n_frames=4)
    with pytest.raises(InputError, match="xy_theta"):
        RobotPath(p.t, p.T_world_base, p.xy_theta[:, :2], p.v, p.omega)
    with pytest.raises(InputError, match="non-empty"):
        RobotPath(np.zeros(0), p.T_world_base[:0], p.xy_theta[:0], p.v[:0], p.omega[:0])
    with pytest.raises(InputError, match="start pose"):
        wheel_odometry(p).integrate((0.0, 0.0))
    with pytest.raises(InputError, match="4x4"):
        p.T_world_cam(np.eye(3))
    with pytest.raises(InputError, match="N, 3"):
        planar_to_T(np.zeros((3, 2)))

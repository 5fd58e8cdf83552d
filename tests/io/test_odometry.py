"""Wheel-odometry files and their per-frame values, and the odometry the dataset exports carry."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import DatasetError, InputError
from stereoslam.io.odometry import OdometrySamples, odometry_for_frames, read_odometry
from stereoslam.io.sources import open_source


def test_read_odometry_formats(tmp_path):
    rows = [(0.0, 0.0, 0.0), (0.1, 0.15, -0.25), (0.2, 0.125, 0.5)]
    user = tmp_path / "odo.csv"
    user.write_text("t,v,omega\n" + "".join(f"{t},{v},{w}\n" for t, v, w in rows))
    bare = tmp_path / "bare.csv"
    bare.write_text("".join(f"{t}, {v}, {w}\n" for t, v, w in rows) + "\n")
    kitti = tmp_path / "00.txt"  # sim room --format kitti
    kitti.write_text("# t [s] v [m/s] omega [rad/s]: wheel odometry over (t[i-1], t[i]]\n"
                     + "".join(f"{t:.6f} {v:.12e} {w:.12e}\n" for t, v, w in rows))
    for path in (user, bare, kitti):
        odo = read_odometry(path)
        np.testing.assert_array_equal(odo.t, [0.0, 0.1, 0.2])
        np.testing.assert_array_equal(odo.v, [0.0, 0.15, 0.125])
        np.testing.assert_array_equal(odo.omega, [0.0, -0.25, 0.5])
        assert odo.name == str(path) and len(odo) == 3
    euroc = tmp_path / "data.csv"  # sim room --format euroc: nanoseconds
    ns = [1403636579763555584, 1403636579863555584]
    euroc.write_text("#timestamp [ns],v [m s^-1],omega [rad s^-1]\n" + "".join(f"{n},0.5,0.25\n" for n in ns))
    odo = read_odometry(euroc)
    np.testing.assert_array_equal(odo.t, np.array(ns, dtype=np.int64) * 1e-9)
    np.testing.assert_array_equal(odo.v, [0.5, 0.5])


@pytest.mark.parametrize("text, match", [
    ("t,v,omega\n0,0,0\n0.1,0.2\n", r"bad\.csv:3: expected 't, v, omega' \(3 columns\); got 2"),
    ("0,0,0\n0.1,fast,0\n", r"bad\.csv:2: 't, v, omega' must be numbers"),
    ("0,0,0\n0.1,0,0\n0.1,0,0\n", r"bad\.csv:3: times must increase"),
    ("0,0,0\n0.1,nan,0\n", r"bad\.csv:2: t, v and omega must be finite"),
    ("#timestamp [ns],v,omega\n1.5e9,0,0\n", r"bad\.csv:2: .*integer time in ns"),
    ("t,v,omega\n# nothing\n", r"bad\.csv: no odometry rows"),
])
def test_read_odometry_errors_name_file_and_line(tmp_path, text, match):
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    with pytest.raises(DatasetError, match=match):
        read_odometry(bad)


def test_read_odometry_missing_file(tmp_path):
    with pytest.raises(DatasetError, match="odometry file not found"):
        read_odometry(tmp_path / "none.csv")


def test_frames_get_the_time_average_of_piecewise_constant_samples():
    # 4 samples per frame at 40 Hz; sample k holds over (t[k-1], t[k]]
    t = np.arange(9) * 0.025
    v = np.array([9.0, 1, 2, 3, 4, 5, 6, 7, 8])
    w = -v / 10
    odo = OdometrySamples(t, v, w)
    fv, fw = odometry_for_frames(odo, [0.0, 0.1, 0.2])
    np.testing.assert_allclose(fv, [0.0, 2.5, 6.5], rtol=1e-15)
    np.testing.assert_allclose(fw, [0.0, -0.25, -0.65], rtol=1e-15)
    # frames between sample times: (0.0125, 0.1125] = half of 1, 2, 3, 4, half of 5
    fv, _ = odometry_for_frames(odo, [0.0125, 0.1125])
    np.testing.assert_allclose(fv, [0.0, (0.5 * 1 + 2 + 3 + 4 + 0.5 * 5) / 4], rtol=1e-14)
    # a frame interval inside one sample's span gets the sample itself
    fv, _ = odometry_for_frames(odo, [0.030, 0.040, 0.045])
    np.testing.assert_array_equal(fv, [0.0, 2.0, 2.0])


def test_per_frame_samples_come_back_bit_for_bit_even_with_rounded_times():
    rng = np.random.default_rng(3)
    t = np.arange(40) / 7.0  # 7 Hz: times a text file rounds
    v, w = rng.normal(size=40), rng.normal(size=40)
    v[0] = w[0] = 0.0
    for times in (t, np.round(t, 6)):
        fv, fw = odometry_for_frames(OdometrySamples(times, v, w), t)
        np.testing.assert_array_equal(fv, v)
        np.testing.assert_array_equal(fw, w)
    fv, _ = odometry_for_frames(OdometrySamples(t, v + 1.0, w), t)
    assert fv[0] == 0.0  # frame 0: no motion before the first frame
    with pytest.raises(DatasetError, match=r"used covers 0.000000 to 5.571429 s but the frames span"):
        odometry_for_frames(OdometrySamples(t, v, w, "used"), t + 0.5)
    with pytest.raises(InputError, match="strictly increasing"):
        odometry_for_frames(OdometrySamples(t, v, w), [0.0, 0.2, 0.1])


SPEC = "sim:room?frames=6&size=64x48&rate=7&seed=1&odom_noise=0.1"


@pytest.fixture(scope="module")
def sim():
    from stereoslam.sim.source import open_sim

    return open_sim(SPEC)


@pytest.mark.parametrize("fmt", ["kitti", "euroc"])
def test_sim_exports_carry_the_simulators_odometry_and_poses(sim, tmp_path, fmt):
    from stereoslam.sim.export import export_dataset
    from stereoslam.slam.fastslam.frames import observations_from_frames

    back = open_source(export_dataset(sim, tmp_path, fmt))
    odo_file = tmp_path / ("odometry/00.txt" if fmt == "kitti" else "mav0/odometry0/data.csv")
    written = np.loadtxt(odo_file, delimiter=None if fmt == "kitti" else ",", comments="#")
    T0_inv = np.linalg.inv(sim.T_world_cam[0]) if fmt == "kitti" else np.eye(4)  # KITTI: relative to frame 0
    for i in range(len(sim)):
        pair = back[i]
        # the file's values exactly (its times are rounded: 7 Hz), which are the simulator's to 13 digits
        assert pair.gt.extra["odometry"] == (written[i, 1], written[i, 2])
        np.testing.assert_allclose(pair.gt.extra["odometry"], (sim.odometry.v[i], sim.odometry.omega[i]),
                                   rtol=1e-12, atol=1e-300)
        # EuRoC: T_world_body @ T_BS(cam0) is the simulator's T_world_cam
        np.testing.assert_allclose(pair.gt.T_world_cam, T0_inv @ sim.T_world_cam[i], rtol=0, atol=1e-11)
    log = observations_from_frames(back)  # FastSLAM's image chain takes the odometry from the pairs
    np.testing.assert_array_equal(log.v, written[:, 1])
    np.testing.assert_array_equal(log.omega, written[:, 2])

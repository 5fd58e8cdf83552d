import json

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.io.pfm import read_disparity
from stereoslam.io.sources import open_source
from stereoslam.sim.export import export_dataset
from stereoslam.sim.source import open_sim

SPEC = "sim:room?frames=5&size=96x72&path=figure8&seed=2&noise=1.5"


@pytest.fixture(scope="module")
def sim():
    return open_sim(SPEC)


def test_kitti_round_trip_images_poses_baseline(sim, tmp_path):
    seq = export_dataset(sim, tmp_path, "kitti", disparity=True)
    assert seq == tmp_path / "sequences" / "00"
    back = open_source(str(tmp_path))  # root with one sequence
    assert len(back) == len(sim) == 5
    assert back.rig.baseline == pytest.approx(sim.rig.baseline, rel=1e-12)
    assert back.rig.f == pytest.approx(sim.rig.f) and back.rig.cx == pytest.approx(sim.rig.cx)
    T0_inv = np.linalg.inv(sim.T_world_cam[0])
    for a, b in zip(sim, back, strict=True):
        assert np.array_equal(a.left, b.left) and np.array_equal(a.right, b.right)
        assert b.timestamp == pytest.approx(a.timestamp, abs=1e-9)
        # KITTI poses are relative to the first left camera
        np.testing.assert_allclose(b.gt.T_world_cam, T0_inv @ a.gt.T_world_cam, atol=1e-11)
    d = read_disparity(seq / "disp_0" / "000003.pfm")
    np.testing.assert_array_equal(d, sim[3].gt.disparity)
    meta = json.loads((tmp_path / "sim.json").read_text())
    np.testing.assert_allclose(meta["T_world_cam0_first"], sim.T_world_cam[0])
    # the recorded spec reproduces the data
    assert np.array_equal(open_sim(meta["spec"])[4].left, sim[4].left)
    odo = np.loadtxt(tmp_path / "odometry" / "00.txt")
    np.testing.assert_allclose(odo[:, 1], sim.odometry.v, rtol=1e-11)
    # calib.txt has P0..P3 and Tr lines of 12 numbers
    lines = (seq / "calib.txt").read_text().splitlines()
    assert [ln.split(":")[0] for ln in lines] == ["P0", "P1", "P2", "P3", "Tr"]
    assert all(len(ln.split(":")[1].split()) == 12 for ln in lines)


def test_euroc_round_trip(sim, tmp_path):
    root = export_dataset(sim, tmp_path, "euroc")
    back = open_source(str(root))
    assert len(back) == len(sim)
    assert back.rig.baseline == pytest.approx(sim.rig.baseline, rel=1e-12)
    np.testing.assert_allclose(back.rig.left.K, sim.rig.left.K)
    for a, b in zip(sim, back, strict=True):
        assert np.array_equal(a.left, b.left) and np.array_equal(a.right, b.right)
        assert b.timestamp == pytest.approx(a.timestamp, abs=1e-9)
        # EuRoC ground truth is in the room frame: body pose @ T_BS(cam0)
        np.testing.assert_allclose(b.gt.T_world_cam, a.gt.T_world_cam, atol=1e-10)
    odo = np.loadtxt(root / "mav0" / "odometry0" / "data.csv", delimiter=",", comments="#")
    np.testing.assert_allclose(odo[:, 0] * 1e-9, sim.path.t, atol=1e-9)
    np.testing.assert_allclose(odo[:, 2], sim.odometry.omega, rtol=1e-11, atol=1e-15)


def test_export_rejects_bad_arguments(sim, tmp_path):
    with pytest.raises(InputError, match="kitti, euroc"):
        export_dataset(sim, tmp_path, "tum")
    with pytest.raises(InputError, match="two digits"):
        export_dataset(sim, tmp_path, "kitti", sequence="7")
    with pytest.raises(InputError, match="simulated source"):
        export_dataset([1, 2], tmp_path, "kitti")
    export_dataset(sim.with_frames(1), tmp_path, "kitti")
    with pytest.raises(InputError, match="already holds data"):
        export_dataset(sim.with_frames(1), tmp_path, "kitti")
    export_dataset(sim.with_frames(3), tmp_path, "kitti", overwrite=True)
    assert len(open_source(str(tmp_path))) == 3
    export_dataset(sim.with_frames(2), tmp_path, "kitti", overwrite=True)  # no stale frame left
    assert len(open_source(str(tmp_path))) == 2


def test_cli_sim_room_writes_a_dataset(tmp_path, capsys):
    from stereoslam.cli.main import main

    out = tmp_path / "ds"
    rc = main(["sim", "room", "--frames", "3", "--path", "straight", "--size", "64x48", "--out", str(out),
               "--format", "kitti"])
    assert rc == 0
    back = open_source(str(out))
    assert len(back) == 3 and back[0].left.shape == (48, 64)
    rc = main(["sim", "room", "--frames", "2", "--size", "64x48", "--out", str(tmp_path / "eu"),
               "--format", "euroc"])
    assert rc == 0 and len(open_source(str(tmp_path / "eu"))) == 2


@pytest.mark.parametrize(
    "args",
    [
        ["--frames", "0"],
        ["--frames", "-3"],
        ["--size", "0x48"],
        ["--size", "abc"],
        ["--path", "spiral"],
        ["--format", "tum"],
        ["--baseline", "0"],
    ],
)
def test_cli_rejects_bad_parameters(tmp_path, args, capsys):
    from stereoslam.cli.main import main

    rc = main(["sim", "room", "--out", str(tmp_path / "x"), "--size", "64x48", *args])
    assert rc == 2
    assert not (tmp_path / "x" / "sequences").exists()

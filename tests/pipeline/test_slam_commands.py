"""``stereoslam vo``, ``slam``, ``fastslam`` and ``run`` on real users' data: ``--rig`` on sources
without calibration (rectifying an unrectified rig), wheel odometry from dataset folders and
``--odometry``, ``groundtruth.tum`` that evo reads to the ATE the command reports, and the
conventions (``--max-frames``, ``--variant``, ``-o``, ``-q``, ``--json``, progress lines)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from stereoslam.cli.main import main
from stereoslam.io.tum import read_tum

REAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real"
SPEC = "sim:room?frames={n}&size=160x120"


def _strict_json(text: str):
    def refuse(name):
        raise AssertionError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def _evo_ate(gt_file: Path, est_file: Path) -> float:
    """ATE RMSE (m) as ``evo_ape tum gt est -a`` computes it (SE(3) Umeyama, no scale)."""
    from evo.core import metrics, sync
    from evo.tools import file_interface

    ref = file_interface.read_tum_trajectory_file(str(gt_file))
    est = file_interface.read_tum_trajectory_file(str(est_file))
    ref, est = sync.associate_trajectories(ref, est)
    est.align(ref, correct_scale=False)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    return float(ape.get_statistic(metrics.StatisticsType.rmse))


def _write_folder(root: Path, pairs, warp=None) -> Path:
    """``root/left``, ``root/right`` PNGs of ``pairs`` (a folder source: no rig, no truth, t = 0, 1, ...)."""
    from stereoslam.io.images import write_image

    for i, p in enumerate(pairs):
        left, right = (p.left, p.right) if warp is None else warp(p.left, p.right)
        write_image(root / "left" / f"{i:06d}.png", left)
        write_image(root / "right" / f"{i:06d}.png", right)
    return root


@pytest.fixture(scope="module")
def sim20():
    from stereoslam.io.sources import open_source

    src = open_source(SPEC.format(n=20))
    return src, list(src)


@pytest.fixture(scope="module")
def folder20(sim20, tmp_path_factory):
    """The 20 rendered frames as a left/right folder, the rig file, and the wheel odometry as a
    CSV ``t,v,omega`` on the folder's clock (frame i at t = i s, so the speeds are per frame)."""
    from stereoslam.io.rig_yaml import write_rig

    src, pairs = sim20
    root = _write_folder(tmp_path_factory.mktemp("folder20"), pairs)
    write_rig(root / "rig.yaml", src.rig)
    dt = 1.0 / 10  # the spec's rate
    per_frame = zip(src.odometry.v * dt, src.odometry.omega * dt, strict=True)
    rows = "".join(f"{i},{float(v)!r},{float(w)!r}\n" for i, (v, w) in enumerate(per_frame))
    (root / "odometry.csv").write_text("t,v,omega\n" + rows)
    return root


# -- ground truth beside the trajectory -------------------------------------------------------

@pytest.mark.parametrize("cmd", ["vo", "slam"])
def test_groundtruth_tum_gives_the_reported_ate_in_evo(cmd, tmp_path, capsys):
    out = tmp_path / cmd
    assert main([cmd, "-s", SPEC.format(n=10), "-o", str(out), "--json"]) == 0
    cap = capsys.readouterr()
    summary = _strict_json(cap.out)  # --json: one strict JSON document on stdout, nothing else
    assert cap.err == ""  # --json silences the progress lines too
    assert summary["tracked"] == summary["frames"] == 10
    ate = summary["accuracy"]["ate_rmse_m"]
    assert 0 < ate < 0.01
    assert _evo_ate(out / "groundtruth.tum", out / "trajectory.tum") == pytest.approx(ate, rel=1e-6, abs=1e-8)
    # the estimate's frame: both files start at the same pose, at the same timestamps
    t_gt, T_gt = read_tum(out / "groundtruth.tum")
    t_est, T_est = read_tum(out / "trajectory.tum")
    np.testing.assert_array_equal(t_gt, t_est)
    np.testing.assert_allclose(T_gt[0], T_est[0], atol=1e-8)
    assert not np.allclose(T_gt[-1], T_est[-1], atol=1e-6)  # the truth is not the estimate copied


def test_progress_lines_on_stderr_and_quiet(tmp_path, capsys):
    assert main(["vo", "-s", SPEC.format(n=4), "-o", str(tmp_path / "a")]) == 0
    cap = capsys.readouterr()
    assert cap.err.strip().splitlines()[-1].startswith("vo: 4/4 frames")  # not a terminal: plain lines
    assert "4/4 frames tracked" in cap.out
    assert main(["vo", "-s", SPEC.format(n=4), "-o", str(tmp_path / "b"), "-q"]) == 0
    assert capsys.readouterr() == ("", "")


def test_vo_on_real_kitti_writes_groundtruth_that_evo_reads_to_the_printed_ate(tmp_path, capsys):
    seq = REAL / "kitti_odometry"
    if not seq.is_dir():
        pytest.skip(f"real KITTI odometry data not found at {seq} (only in the project's shared folder)")
    from stereoslam.errors import DatasetWarning
    from stereoslam.io.sources import open_source

    out = tmp_path / "kitti"
    with pytest.warns(DatasetWarning, match="times.txt"):  # this excerpt has none: KITTI's 10 Hz
        assert main(["vo", "-s", str(seq), "-o", str(out), "--max-frames", "5", "--json"]) == 0
        truth = np.array([p.gt.T_world_cam for _, p in zip(range(5), open_source(str(seq)), strict=False)])
    summary = _strict_json(capsys.readouterr().out)
    assert summary["frames"] == 5
    ate = summary["accuracy"]["ate_rmse_m"]
    assert _evo_ate(out / "groundtruth.tum", out / "trajectory.tum") == pytest.approx(ate, rel=1e-6)
    # KITTI's poses are already relative to the first left camera, which is the estimate's frame
    t_gt, T_gt = read_tum(out / "groundtruth.tum")
    np.testing.assert_allclose(t_gt, 0.1 * np.arange(5), atol=1e-9)
    np.testing.assert_allclose(T_gt[:, :3, 3], truth[:, :3, 3], atol=1e-6)


# -- --rig -------------------------------------------------------------------------------------

def test_vo_rig_option_rectifies_an_unrectified_folder(sim20, tmp_path):
    """The rendered frames seen through slightly turned cameras (a raw, unrectified rig):
    ``vo --rig`` rectifies them and tracks the true path."""
    import cv2
    from scipy.spatial.transform import Rotation

    from stereoslam.camera.model import Camera, StereoRig
    from stereoslam.geometry.trajectory import trajectory_error
    from stereoslam.io.rig_yaml import write_rig
    from stereoslam.pipeline.runs._sources import open_with_rig

    src, pairs = sim20
    rig = src.rig
    K, (w, h) = rig.left.K, rig.size
    R_a = Rotation.from_euler("xyz", [1.0, -1.5, 0.6], degrees=True).as_matrix()  # left camera turned
    R_b = Rotation.from_euler("xyz", [-0.8, 1.2, -0.5], degrees=True).as_matrix()  # right camera turned

    def turn(left, right):  # a pure rotation about the optical centre is the homography K R K^-1
        return tuple(cv2.warpPerspective(img, K @ R @ np.linalg.inv(K), (w, h), flags=cv2.INTER_LINEAR)
                     for img, R in ((left, R_a), (right, R_b)))

    root = _write_folder(tmp_path / "raw", pairs[:12], turn)
    T = np.eye(4)
    T[:3, :3] = R_b @ R_a.T
    T[:3, 3] = R_b @ rig.T_right_left[:3, 3]
    raw = StereoRig(Camera(K.copy(), size=(w, h)), Camera(K.copy(), size=(w, h)), T, rectified=False)
    write_rig(root / "rig.yaml", raw)

    opened = open_with_rig(str(root), root / "rig.yaml")
    first = next(iter(opened))
    assert opened.rig.rectified and first.rig is opened.rig
    assert opened.rig.baseline == pytest.approx(rig.baseline, rel=1e-9)

    out = tmp_path / "vo"
    assert main(["vo", "-s", str(root), "--rig", str(root / "rig.yaml"), "-o", str(out), "-q"]) == 0
    t, T_est = read_tum(out / "trajectory.tum")
    assert len(t) == 12
    # rotating a camera about its centre leaves the centre where it was: compare positions
    err = trajectory_error(T_est, src.T_world_cam[:12])
    assert err.ate_rmse_m < 0.01, err


def test_a_source_without_calibration_names_itself_and_rig(folder20, tmp_path, capsys):
    for cmd in ("vo", "slam", "fastslam"):
        assert main([cmd, "-s", str(folder20), "-o", str(tmp_path / cmd)]) == 2
        err = capsys.readouterr().err
        assert str(folder20) in err and "--rig FILE" in err and len(err.strip().splitlines()) == 1, err


def test_middlebury_2001_folder_says_it_has_no_calib_txt(tmp_path, capsys):
    scene = REAL / "middlebury2001" / "tsukuba"
    if not scene.is_dir():
        pytest.skip(f"real Middlebury 2001 data not found at {scene} (only in the project's shared folder)")
    assert main(["vo", "-s", str(scene), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "calib.txt" in err and "--rig FILE" in err and len(err.strip().splitlines()) == 1, err


# -- FastSLAM on dataset folders ---------------------------------------------------------------

@pytest.mark.parametrize("fmt", ["kitti", "euroc"])
def test_fastslam_on_a_sim_room_export_runs_with_its_odometry(fmt, sim20, tmp_path, capsys):
    from stereoslam.slam.fastslam.observations import read_observation_csv

    src, _ = sim20
    data = tmp_path / fmt
    assert main(["sim", "room", "--frames", "20", "--size", "160x120", "--format", fmt, "-o", str(data)]) == 0
    capsys.readouterr()
    out = tmp_path / "fs"
    assert main(["fastslam", "-s", str(data), "-o", str(out), "--json"]) == 0
    metrics = _strict_json(capsys.readouterr().out)
    assert metrics["frames"] == 20 and metrics["map_rmse"] is None  # no true map: null, not NaN
    # the export's wheel odometry drove the filter
    np.testing.assert_allclose(read_observation_csv(out / "observations.csv").omega[1:], src.odometry.omega[1:],
                               rtol=1e-9, atol=1e-12)
    assert metrics["ate_mean"] < 0.03
    assert _evo_ate(out / "groundtruth.tum", out / "trajectory_mean.tum") == pytest.approx(metrics["ate_mean"],
                                                                                           rel=1e-6)


def test_fastslam_odometry_file_for_a_folder_without_it(folder20, sim20, tmp_path, capsys):
    from stereoslam.geometry.trajectory import trajectory_error

    src, _ = sim20
    rig = str(folder20 / "rig.yaml")
    assert main(["fastslam", "-s", str(folder20), "--rig", rig, "-o", str(tmp_path / "no")]) == 2
    err = capsys.readouterr().err
    assert (f"frame 0 of {folder20} carries no wheel odometry; FastSLAM needs motion input: "
            "give --odometry FILE (CSV t,v,omega)") in err and len(err.strip().splitlines()) == 1, err
    out = tmp_path / "yes"
    assert main(["fastslam", "-s", str(folder20), "--rig", rig, "--odometry", str(folder20 / "odometry.csv"),
                 "-o", str(out), "-q"]) == 0
    t, T = read_tum(out / "trajectory_mean.tum")
    np.testing.assert_array_equal(t, np.arange(20.0))
    assert trajectory_error(T, src.T_world_cam).ate_rmse_m < 0.03
    assert not (out / "groundtruth.tum").exists()  # a folder has no truth


def test_run_program_fastslam_refuses_without_odometry_or_says_static(folder20, sim20, tmp_path, capsys):
    base = ["run", "-p", "fastslam", "-s", str(folder20), "--rig", str(folder20 / "rig.yaml"), "-n", "6", "-q"]
    assert main(base + ["-o", str(tmp_path / "no")]) == 2
    err = capsys.readouterr().err
    assert f"frame 0 of {folder20} carries no wheel odometry; FastSLAM needs motion input" in err
    assert "fastslam.assume_static=true" in err and len(err.strip().splitlines()) == 1, err

    with warnings.catch_warnings():
        warnings.simplefilter("always")  # the CLI prints it as one line
        assert main(base + ["-o", str(tmp_path / "static"), "--set", "fastslam.assume_static=true"]) == 0
    assert "stereoslam: warning: fastslam: no wheel odometry; assuming a static robot" in capsys.readouterr().err
    summary = json.loads((tmp_path / "static" / "summary.json").read_text())
    assert summary["stages"]["fastslam"]["motion"] == "static robot assumed"

    out = tmp_path / "odo"
    assert main(base + ["-o", str(out), "--set", f"fastslam.odometry={folder20 / 'odometry.csv'}"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stages"]["fastslam"]["motion"] == "odometry file"
    from stereoslam.geometry.trajectory import trajectory_error

    _, T = read_tum(out / "trajectory.tum")
    _, T_static = read_tum(tmp_path / "static" / "trajectory.tum")
    truth = sim20[0].T_world_cam[:6]
    # driven by the file's odometry: 1.4 mm ATE, where standing still (vision only) gives 9 mm
    assert trajectory_error(T, truth).ate_rmse_m < 0.003 < trajectory_error(T_static, truth).ate_rmse_m


# -- run --program vo writes what vo writes -----------------------------------------------------

def test_run_program_vo_writes_the_file_names_of_vo(tmp_path):
    spec = SPEC.format(n=6)
    assert main(["vo", "-s", spec, "-o", str(tmp_path / "vo"), "-q"]) == 0
    assert main(["run", "-p", "vo", "-s", spec, "-o", str(tmp_path / "run"), "-q"]) == 0
    vo = {p.name for p in (tmp_path / "vo").iterdir()}
    run = {p.name for p in (tmp_path / "run").iterdir()}
    # .lock and frames.commit: the folder's lock and per-frame commit record (stereoslam.io.commit)
    assert {"trajectory.tum", "groundtruth.tum", "keyframes.tum", "cloud.ply", "timing.json",
            "config.json", ".lock", "frames.commit"} == vo
    # every run also writes its own record of the pipeline (config.toml, timings, summary)
    assert run - vo == {"config.toml", "summary.json", "timings.csv", "timing.md"}
    assert vo <= run


# -- option names ---------------------------------------------------------------------------

def test_option_names(tmp_path, capsys):
    spec = "landmarks:room?frames=20"
    assert main(["fastslam", "-s", spec, "--variant", "1", "--max-frames", "10", "-o", str(tmp_path / "a"),
                 "--json"]) == 0
    m = _strict_json(capsys.readouterr().out)
    assert m["frames"] == 10
    assert json.loads((tmp_path / "a" / "config.json").read_text())["version"] == 1
    for old in (["--version", "2"], ["--frames", "5"]):
        assert main(["fastslam", "-s", spec, "-o", str(tmp_path / "b"), *old]) == 2
        assert "No such option" in capsys.readouterr().err

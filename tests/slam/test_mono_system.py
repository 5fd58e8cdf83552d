"""Monocular direct VO/SLAM (LSD-SLAM's monocular mode): random initialisation converging on the
simulated room, scale normalisation, direct Sim(3) alignment, Sim(3) evaluation, CLI and pipeline."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.slam.direct import depth_filter as DF
from stereoslam.slam.direct.config import VOConfig
from stereoslam.slam.direct.keyframe import Frame, Keyframe
from stereoslam.slam.direct.mono import (
    MonoConfig,
    MonoDirectSLAM,
    align_sim3,
    idepth_error,
    rigid_part,
    run_mono_vo,
    sim3_ate,
)

ROOM = "sim:room?frames={n}&size=320x240&path=circle&rounds=2&rate=10"


@pytest.fixture(scope="module")
def room31():
    from stereoslam.io.sources import open_source

    return list(open_source(ROOM.format(n=31)))


@pytest.fixture(scope="module")
def init_run(room31):
    """31 frames of the room, monocular, from random depth: per-frame inverse-depth error of the
    current keyframe and the mean inverse depth of each keyframe when it was made."""
    system = MonoDirectSLAM(room31[0].rig, MonoConfig(), room31[0].gt.T_world_cam)
    depth_of = {p.index: p.gt.depth for p in room31}
    errors, new_means, tracked = [], [], []
    for p in room31:
        o = system.process(p)
        tracked.append(o.tracked)
        if o.new_keyframe:
            new_means.append(system.kf.mean_idepth)
        errors.append(system.current_idepth_error(depth_of[system.kf.frame.index]))
    return system, errors, new_means, tracked


def test_random_initialisation_converges_within_30_frames(init_run):
    _, errors, _, tracked = init_run
    assert all(tracked)
    first, last = errors[0], errors[30]
    # the random start is far off (uniform inverse depth in [0.5, 1.5] against the room) ...
    assert first["median_rel"] > 0.3, first
    # ... and temporal stereo alone brings it below 10 % (after the best scale) within 30 frames
    assert last["median_rel"] < 0.10, last
    assert last["n"] > 20000  # semi-dense: most of the 320x240 pixels carry a hypothesis
    assert min(e["median_rel"] for e in errors[:31]) < 0.10


def test_new_keyframes_are_scale_normalised(init_run):
    system, _, new_means, _ = init_run
    assert len(new_means) >= 3
    np.testing.assert_allclose(new_means[1:], 1.0, rtol=1e-4)  # LSD-SLAM's rescaleFactor
    # each keyframe's pose is a similarity; its scale changed by 1/m at every new keyframe
    scales = [np.cbrt(np.linalg.det(k.T_world_kf[:3, :3])) for k in system.keyframes]
    assert scales[0] == pytest.approx(1.0, abs=1e-12)
    assert len(set(np.round(scales, 6))) == len(scales)
    # finished keyframes are retired (their pixel state dropped; cloud points kept)
    assert all(k.retired for k in system.keyframes[:-1]) and not system.keyframes[-1].retired
    assert system.result().n_cloud_points > 10000


def test_trajectory_is_rigid_and_matches_the_truth_after_sim3(init_run, room31):
    system, _, _, _ = init_run
    res = system.result()
    R = res.T_world_cam[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    gt = np.array([p.gt.T_world_cam for p in room31])
    e = sim3_ate(res.T_world_cam, gt)
    assert e["n"] == 31
    # the first frames are tracked on the random depth: a few cm over this 45 cm start (4.0 cm
    # measured); over two whole rounds the bench reports about 0.6 % of the path
    assert e["ate_rmse_m"] < 0.06, e
    assert 0.5 < e["scale"] < 4.0  # metres per map unit (1.32 here; 2.7 over two rounds, as the room is ~2.5 m deep)


def test_idepth_error_after_the_best_scale(room31):
    p = room31[0]
    kf = Keyframe.empty(0, Frame.from_images(p.left, index=0), np.eye(4))
    DF.init_from_depth(kf, 3.0 * p.gt.depth)  # right shape, wrong scale
    e = idepth_error(kf, p.gt.depth, smoothed=False)
    assert e["scale"] == pytest.approx(3.0, rel=1e-6)
    assert e["median_rel"] < 1e-6 and e["n"] == kf.n_valid
    with pytest.raises(InputError, match="keyframe's shape"):
        idepth_error(kf, p.gt.depth[:10])


def test_direct_sim3_alignment_recovers_scale_and_motion(room31):
    a, b = room31[0], room31[12]
    ref = Keyframe.empty(0, Frame.from_images(a.left, index=0), np.eye(4))
    new = Keyframe.empty(1, Frame.from_images(b.left, index=12), np.eye(4))
    DF.init_from_depth(ref, a.gt.depth)
    DF.init_from_depth(new, 0.5 * b.gt.depth)  # the new keyframe's units are half metres
    T_ref_new = np.linalg.inv(a.gt.T_world_cam) @ b.gt.T_world_cam
    S0 = T_ref_new.copy()
    S0[:3, :3] *= 1.5  # start 25 % off in scale and 2 cm off in position
    S0[:3, 3] += (0.02, 0.0, 0.0)
    rig = a.rig
    al = align_sim3(ref, new, S0, (rig.f, rig.f, rig.cx, rig.cy), MonoConfig())
    assert al.ok
    assert al.scale == pytest.approx(2.0, rel=0.01)
    np.testing.assert_allclose(al.S_ref_new[:3, 3], T_ref_new[:3, 3], atol=0.005)
    np.testing.assert_allclose(rigid_part(al.S_ref_new)[:3, :3], T_ref_new[:3, :3], atol=2e-3)


def test_sim3_ate_is_zero_for_a_scaled_rotated_copy():
    rng = np.random.default_rng(1)
    G = np.tile(np.eye(4), (20, 1, 1))
    G[:, :3, 3] = np.cumsum(rng.normal(size=(20, 3)), axis=0)
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    E = G.copy()
    E[:, :3, 3] = (G[:, :3, 3] @ R.T) / 4.0 + (1.0, 2.0, 3.0)
    E[:, :3, :3] = R @ G[:, :3, :3]
    E[3] = np.nan  # an untracked frame is left out
    e = sim3_ate(E, G)
    assert e["ate_rmse_m"] < 1e-9 and e["scale"] == pytest.approx(4.0, rel=1e-9) and e["n"] == 19


def test_sim3_pose_graph_loop_closure_corrects_scale_drift():
    """The gtsam Sim(3) graph as the monocular system builds it: a loop of keyframes whose
    odometry edges each lose 2 % of scale, then one loop edge saying the last keyframe has the
    first one's scale; after optimisation the last keyframe's scale error shrinks."""
    pytest.importorskip("gtsam")
    from stereoslam.slam.direct.pose_graph import PoseGraph

    n = 12
    g = PoseGraph(sim3=True)
    T = np.eye(4)
    true_pos = []
    for i in range(n):
        a = 2 * np.pi * i / n
        true_pos.append(np.array([np.cos(a), 0.0, np.sin(a)]))
    g.add_vertex(0, np.eye(4))
    for i in range(1, n):
        rel = np.eye(4)
        rel[:3, 3] = true_pos[i] - true_pos[i - 1]
        rel[:3, :3] *= 0.98  # each keyframe's units 2 % larger than its parent's
        T = T @ rel
        g.add_vertex(i, T)
        g.add_edge(i - 1, i, rel, (0.01, 0.005, 0.01))
    drift_before = np.cbrt(np.linalg.det(g.poses[n - 1][:3, :3])) - 1.0
    loop = np.eye(4)
    loop[:3, 3] = true_pos[n - 1] - true_pos[0]
    g.add_edge(0, n - 1, loop, (0.01, 0.005, 0.01), loop=True)
    g.optimize()
    drift_after = np.cbrt(np.linalg.det(g.poses[n - 1][:3, :3])) - 1.0
    assert drift_before == pytest.approx(0.98 ** (n - 1) - 1.0)
    assert abs(drift_after) < 0.25 * abs(drift_before)


def test_mono_config_checks_its_fields():
    with pytest.raises(ConfigError, match="init_idepth"):
        MonoConfig(init_idepth=(1.0, 0.5))
    with pytest.raises(ConfigError, match="init_var"):
        MonoConfig(init_var=0.0)
    with pytest.raises(ConfigError, match="odometry_sigmas"):
        MonoConfig(odometry_sigmas=(0.01, 0.01))
    with pytest.raises(ConfigError, match="base must be a VOConfig"):
        MonoConfig(base="x")
    assert MonoConfig(base=replace(VOConfig(), slam=True)).slam


def test_run_mono_vo_refuses_a_source_without_intrinsics(room31):
    from stereoslam.types import StereoPair

    p = room31[0]
    with pytest.raises(InputError, match="intrinsics"):
        run_mono_vo([StereoPair(p.left, p.right, 0.0, None, None, 0)])


# -- CLI and pipeline --------------------------------------------------------------------------

def _poses(path):
    return [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]


def _main(args):
    from stereoslam.cli.main import main

    return main(args)


def test_cli_vo_mono_writes_the_files_of_vo_and_a_sim3_ate(tmp_path, capsys):
    out = tmp_path / "mono"
    assert _main(["vo", "--mono", "-s", ROOM.format(n=12), "-o", str(out), "--json", "-q"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["mono"] is True and summary["frames"] == 12 and summary["tracked"] == 12
    acc = summary["accuracy"]
    assert acc["n"] == 12 and acc["ate_rmse_m"] < 0.02 and acc["scale"] > 0
    names = {p.name for p in out.iterdir()}
    assert {"trajectory.tum", "groundtruth.tum", "keyframes.tum", "cloud.ply", "timing.json",
            "config.json"} <= names
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["init_var"] == 0.125 and cfg["base"]["slam"] is False
    assert len(_poses(out / "trajectory.tum")) == 12


def test_cli_slam_mono_runs_the_sim3_graph(tmp_path, capsys):
    out = tmp_path / "slam"
    assert _main(["slam", "--mono", "-s", ROOM.format(n=12), "-o", str(out), "-q"]) == 0
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["base"]["slam"] is True


def test_cli_mono_on_a_source_without_intrinsics_is_one_line(room31, tmp_path, capsys):
    from stereoslam.io.images import write_image

    root = tmp_path / "folder"
    for i, p in enumerate(room31[:3]):
        write_image(root / "left" / f"{i:06d}.png", p.left)
        write_image(root / "right" / f"{i:06d}.png", p.right)
    for cmd in ("vo", "slam"):
        assert _main([cmd, "--mono", "-s", str(root), "-o", str(tmp_path / cmd)]) == 2
        err = capsys.readouterr().err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "--mono" in err and "intrinsics" in err and "--rig FILE" in err, err


def test_pipeline_vo_stage_mono(tmp_path):
    out = tmp_path / "run"
    assert _main(["run", "-p", "vo", "-s", ROOM.format(n=8), "-o", str(out), "--set", "vo.mono=true", "-q"]) == 0
    cfg = json.loads((out / "config.json").read_text())
    assert "init_idepth" in cfg and cfg["base"]["slam"] is False
    assert len(_poses(out / "trajectory.tum")) == 8


def test_clean_sim3_restores_an_exact_similarity():
    from stereoslam.geometry.lie import so3_exp
    from stereoslam.slam.direct.mono import clean_sim3

    S = np.eye(4)
    S[:3, :3] = 0.7 * so3_exp([0.1, -0.2, 0.3])
    S[:3, 3] = (1.0, 2.0, 3.0)
    noisy = S.copy()
    noisy[:3, :3] += 1e-4 * np.random.default_rng(0).normal(size=(3, 3))
    C = clean_sim3(noisy)
    s = np.cbrt(np.linalg.det(C[:3, :3]))
    np.testing.assert_allclose((C[:3, :3] / s) @ (C[:3, :3] / s).T, np.eye(3), atol=1e-12)
    assert s == pytest.approx(0.7, rel=1e-3)
    np.testing.assert_array_equal(C[:3, 3], S[:3, 3])
    with pytest.raises(InputError, match="positive determinant"):
        clean_sim3(np.diag([1.0, 1.0, -1.0, 1.0]))

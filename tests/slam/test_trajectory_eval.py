"""stereoslam.slam.trajectory_eval: readers, association, alignment, ATE/RPE equal to evo's on the
same files, KITTI t_rel/r_rel equal to a line-by-line port of the devkit, and bad input in one line.

evo is used here only, as the reference (never in the library)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stereoslam.errors import ConfigError, DatasetError, InputError
from stereoslam.io.tum import write_tum
from stereoslam.slam.trajectory_eval import (
    KITTI_LENGTHS_M,
    associate,
    evaluate_files,
    evaluate_trajectory,
    kitti_metrics,
    read_trajectory,
)

evo_sync = pytest.importorskip("evo.core.sync")
from evo.core import metrics as evo_metrics  # noqa: E402
from evo.tools import file_interface  # noqa: E402

TOL = dict(rel=1e-9, abs=1e-9)


def _se3(R, t):
    T = np.tile(np.eye(4), (len(t), 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = t
    return T


def _ground_truth(rng, n=300, step=0.5):
    """A smooth seeded path (``step`` m per pose on average) with turning, pitching orientations."""
    rotvec = np.cumsum(rng.normal(0, 0.02, (n, 3)), axis=0)
    R = Rotation.from_rotvec(rotvec).as_matrix()
    heading = np.cumsum(rng.normal(0, 0.05, n))
    v = np.column_stack([np.cos(heading), 0.1 * np.sin(3 * heading), np.sin(heading)]) * step
    v *= rng.uniform(0.8, 1.2, (n, 1))
    return _se3(R, np.cumsum(v, axis=0))


def _estimate(rng, G, scale=0.8):
    """``G`` moved by a Sim(3) ``(scale, R, t)``, with drift and noise in rotation and translation."""
    n = len(G)
    Rs = Rotation.from_rotvec(rng.normal(0, 0.5, 3)).as_matrix()
    ts = rng.normal(0, 3, 3)
    dR = Rotation.from_rotvec(rng.normal(0, 0.01, (n, 3)) + np.linspace(0, 0.05, n)[:, None]).as_matrix()
    t = G[:, :3, 3] + rng.normal(0, 0.05, (n, 3)) + np.linspace(0, 1, n)[:, None] * [0.5, -0.2, 0.3]
    return _se3(Rs @ G[:, :3, :3] @ dR, scale * t @ Rs.T + ts)


def _write_kitti(path: Path, T) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(" ".join(f"{x:.12e}" for x in Ti[:3].ravel()) for Ti in T) + "\n")
    return path


def _files(tmp_path, rng, *, fmt="tum", n=300, drop=0.1, jitter=0.004):
    """Ground truth and estimate files of one seeded case; the estimate misses ``drop`` of the
    frames and its times are off by up to ``jitter`` s."""
    G = _ground_truth(rng, n)
    E = _estimate(rng, G)
    t = 1000.0 + 0.05 * np.arange(n)
    keep = np.sort(rng.choice(n, int(n * (1 - drop)), replace=False)) if fmt == "tum" else np.arange(n)
    if fmt == "tum":
        gt = write_tum(tmp_path / "gt.tum", t, G)
        est = write_tum(tmp_path / "est.tum", t[keep] + rng.uniform(-jitter, jitter, len(keep)), E[keep])
    else:
        gt = _write_kitti(tmp_path / "gt.txt", G)
        est = _write_kitti(tmp_path / "est.txt", E)
    return est, gt


def _evo(est, gt, fmt, align, *, max_diff=0.01, delta_m=1.0):
    """evo's figures (its Python API, as ``evo_ape``/``evo_rpe`` run it) on the same files."""
    if fmt == "tum":
        ref, traj = file_interface.read_tum_trajectory_file(gt), file_interface.read_tum_trajectory_file(est)
        ref, traj = evo_sync.associate_trajectories(ref, traj, max_diff=max_diff)
    else:
        ref, traj = file_interface.read_kitti_poses_file(gt), file_interface.read_kitti_poses_file(est)
    scale = 1.0
    if align != "none":
        scale = traj.align(ref, correct_scale=align == "sim3")[2]
    out = {"n": ref.num_poses, "scale": scale}
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref, traj))
    out["ate"] = ape.get_all_statistics()
    for key, delta, unit in (("frames", 1, evo_metrics.Unit.frames), ("m", delta_m, evo_metrics.Unit.meters)):
        for rel, name in ((evo_metrics.PoseRelation.translation_part, "trans"),
                          (evo_metrics.PoseRelation.rotation_angle_deg, "rot")):
            rpe = evo_metrics.RPE(rel, delta, unit)
            rpe.process_data((ref, traj))
            out[f"rpe_{key}_{name}"] = rpe.get_all_statistics()
            out[f"rpe_{key}_n"] = len(rpe.error)
    return out


def _assert_stats(ours, theirs):
    for k in ("rmse", "mean", "median", "std", "min", "max"):
        assert getattr(ours, k) == pytest.approx(theirs[k], **TOL), k


@pytest.mark.parametrize("fmt", ["tum", "kitti"])
@pytest.mark.parametrize("align", ["se3", "sim3", "none"])
def test_ate_rpe_and_scale_equal_evo(fmt, align, tmp_path):
    rng = np.random.default_rng(20 + ["tum", "kitti"].index(fmt))
    est, gt = _files(tmp_path, rng, fmt=fmt)
    r = evaluate_files(est, gt, align=align)
    ref = _evo(est, gt, fmt, align)
    assert r.n_matched == ref["n"] and r.n_matched == (270 if fmt == "tum" else 300)
    assert r.scale == pytest.approx(ref["scale"], **TOL)
    if align == "sim3":
        assert r.scale == pytest.approx(1 / 0.8, rel=0.05) and r.sim3_scale == r.scale  # est is at 0.8 scale
    _assert_stats(r.ate_m, ref["ate"])
    _assert_stats(r.rpe_frames.trans_m, ref["rpe_frames_trans"])
    _assert_stats(r.rpe_frames.rot_deg, ref["rpe_frames_rot"])
    assert r.rpe_metres.trans_m.n == ref["rpe_m_n"] > 50
    _assert_stats(r.rpe_metres.trans_m, ref["rpe_m_trans"])
    _assert_stats(r.rpe_metres.rot_deg, ref["rpe_m_rot"])
    assert r.ate_percent == pytest.approx(100 * r.ate_m.rmse / r.path_length_m)


def test_sim3_scale_is_reported_under_se3_too_and_recovers_a_known_scale(tmp_path):
    rng = np.random.default_rng(3)
    G = _ground_truth(rng, 100)
    E = G.copy()
    E[:, :3, 3] *= 0.5  # a monocular-like estimate at half scale, otherwise exact
    t = np.arange(100) * 0.1
    est, gt = write_tum(tmp_path / "e.tum", t, E), write_tum(tmp_path / "g.tum", t, G)
    se3 = evaluate_files(est, gt, align="se3")
    sim3 = evaluate_files(est, gt, align="sim3")
    assert se3.scale == 1.0 and se3.sim3_scale == pytest.approx(2.0, rel=1e-8)
    assert sim3.scale == pytest.approx(2.0, rel=1e-8) and sim3.ate_m.rmse < 1e-7
    assert se3.ate_m.rmse > 1.0


def test_association_equals_evo_with_jitter_gaps_and_unsorted_times():
    rng = np.random.default_rng(5)
    a = np.sort(rng.uniform(0, 10, 200))
    b = np.sort(np.concatenate([a[::2] + rng.uniform(-0.012, 0.012, 100), rng.uniform(0, 10, 30)]))
    for s1, s2 in ((a, b), (b, a), (a, rng.permutation(b)), (a[:50], a[:50])):
        mine = associate(s1, s2, 0.01)  # (i into s1 = "gt", i into s2 = "est")
        # evo associate_trajectories(traj_1=gt, traj_2=est) starts from the shorter one
        if len(s2) > len(s1):
            i1, i2 = evo_sync.matching_time_indices(s1, s2, 0.01)
        else:
            i2, i1 = evo_sync.matching_time_indices(s2, s1, 0.01)
        np.testing.assert_array_equal(mine[0], i1)
        np.testing.assert_array_equal(mine[1], i2)
        assert len(i1) > 0


def _devkit_reference(G, P, lengths=KITTI_LENGTHS_M, step=10):
    """evaluate_odometry.cpp's calcSequenceErrors, line by line (float64)."""
    dist = [0.0]
    for i in range(1, len(G)):
        dist.append(dist[-1] + float(np.linalg.norm(G[i, :3, 3] - G[i - 1, :3, 3])))
    errs = []
    for first in range(0, len(G), step):
        for L in lengths:
            last = next((i for i in range(first, len(dist)) if dist[i] > dist[first] + L), -1)
            if last == -1:
                continue
            dg = np.linalg.inv(G[first]) @ G[last]
            dr = np.linalg.inv(P[first]) @ P[last]
            e = np.linalg.inv(dr) @ dg
            d = 0.5 * (e[0, 0] + e[1, 1] + e[2, 2] - 1.0)
            errs.append((np.arccos(max(min(d, 1.0), -1.0)) / L, np.linalg.norm(e[:3, 3]) / L))
    r, t = np.mean(errs, axis=0)
    return 100 * t, 100 * np.degrees(r), len(errs)


def test_kitti_t_rel_r_rel_equal_the_devkit():
    rng = np.random.default_rng(11)
    G = _ground_truth(rng, 2000, step=0.6)  # ~1.2 km: every segment length fits
    P = _estimate(rng, G, scale=1.0)
    P = np.linalg.inv(P[0]) @ P  # KITTI's estimates start at the identity; alignment does not matter
    k = kitti_metrics(G, P)
    t_ref, r_ref, n_ref = _devkit_reference(G, P)
    assert k.n_segments == n_ref > 800
    assert k.t_rel_percent == pytest.approx(t_ref, rel=1e-12)
    assert k.r_rel_deg_per_100m == pytest.approx(r_ref, rel=1e-12)


def test_kitti_t_rel_of_a_known_scale_error():
    # straight line, 0.5 m a frame, identity rotations; the estimate 2 % too long: t_rel = 2 % x d / L
    n = 500
    G = _se3(np.eye(3), np.column_stack([np.zeros(n), np.zeros(n), 0.5 * np.arange(n)]))
    P = G.copy()
    P[:, :3, 3] *= 1.02
    k = kitti_metrics(G, P)
    lengths = [L for f in range(0, n, 10) for L in KITTI_LENGTHS_M if 0.5 * f + L + 0.5 <= 0.5 * (n - 1)]
    expected = np.mean([2.0 * (L + 0.5) / L for L in lengths])  # the segment ends on the first frame past L
    assert k.n_segments == len(lengths)
    assert k.t_rel_percent == pytest.approx(expected, rel=1e-9)
    assert k.r_rel_deg_per_100m == 0.0


def test_short_path_says_kitti_figures_need_100_m(tmp_path):
    rng = np.random.default_rng(2)
    est, gt = _files(tmp_path, rng, n=60)  # ~30 m
    r = evaluate_files(est, gt)
    assert r.kitti.t_rel_percent is None and r.kitti.r_rel_deg_per_100m is None and r.kitti.n_segments == 0
    assert "need a segment of 100 m" in r.kitti.note and f"{r.path_length_m:.1f} m" in r.kitti.note


def test_rpe_per_metre_longer_than_the_path_is_none_with_a_note(tmp_path):
    rng = np.random.default_rng(4)
    est, gt = _files(tmp_path, rng, n=40)
    r = evaluate_files(est, gt, delta_m=1000.0)
    assert r.rpe_metres.trans_m is None and "1000 m" in r.rpe_metres.note
    assert r.rpe_frames.trans_m.n > 0


def test_kitti_times_txt_beside_the_poses_or_in_the_dataset_layout(tmp_path):
    rng = np.random.default_rng(6)
    G = _ground_truth(rng, 20)
    p = _write_kitti(tmp_path / "poses" / "07.txt", G)
    tr = read_trajectory(p)
    assert tr.fmt == "kitti" and np.allclose(tr.t, np.arange(20) / 10.0) and "10 Hz" in tr.times_from
    np.testing.assert_allclose(tr.T_world_cam, G, atol=1e-11)
    seq = tmp_path / "sequences" / "07"
    seq.mkdir(parents=True)
    (seq / "times.txt").write_text("".join(f"{0.103 * i:.6e}\n" for i in range(20)))
    tr = read_trajectory(p)
    assert tr.times_from == str(seq / "times.txt") and tr.t[5] == pytest.approx(0.515)
    (seq / "times.txt").write_text("0\n1\n")
    with pytest.raises(DatasetError, match="2 times for the 20 poses"):
        read_trajectory(p)


def test_euroc_ground_truth_is_the_camera_pose_through_T_BS(tmp_path):
    from stereoslam.io.euroc import EurocSource
    from stereoslam.io.sources import open_source
    from stereoslam.sim.export import export_euroc

    src = open_source("sim:room?frames=6&size=64x48")
    export_euroc(src, tmp_path / "eu")
    csv = tmp_path / "eu" / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    tr = read_trajectory(csv)
    assert tr.fmt == "euroc" and len(tr) == 6
    source = EurocSource(tmp_path / "eu")
    for i in range(6):
        pair = source[i]
        assert tr.t[i] == pytest.approx(pair.timestamp, abs=1e-9)
        np.testing.assert_allclose(tr.T_world_cam[i], pair.gt.T_world_cam, atol=1e-9)
        np.testing.assert_allclose(tr.T_world_cam[i], src[i].gt.T_world_cam, atol=1e-6)
    from stereoslam.io.euroc import read_euroc_groundtruth

    _, T_world_body = read_euroc_groundtruth(csv)
    assert np.abs(T_world_body - tr.T_world_cam).max() > 0.1  # T_BS moved it: the body is not the camera
    est = write_tum(tmp_path / "est.tum", tr.t, tr.T_world_cam)
    r = evaluate_files(est, csv, align="none")
    assert r.n_matched == 6 and r.ate_m.max < 1e-8
    (tmp_path / "eu" / "mav0" / "cam0" / "sensor.yaml").unlink()
    with pytest.raises(DatasetError, match="T_BS"):
        read_trajectory(csv)


# ----------------------------------------------------------------------------------------- bad input

def test_no_common_timestamps_is_one_line(tmp_path):
    rng = np.random.default_rng(8)
    G = _ground_truth(rng, 10)
    a = write_tum(tmp_path / "a.tum", np.arange(10.0), G)
    b = write_tum(tmp_path / "b.tum", 100 + np.arange(10.0), G)
    with pytest.raises(InputError, match=r"no common timestamps.*within 0.01 s") as e:
        evaluate_files(a, b)
    assert "\n" not in str(e.value) and "100.000000 to 109.000000 s" in str(e.value)


def test_kitti_wrong_column_count_names_file_line_and_count(tmp_path):
    rng = np.random.default_rng(9)
    p = _write_kitti(tmp_path / "p.txt", _ground_truth(rng, 5))
    lines = p.read_text().splitlines()
    lines[3] = " ".join(lines[3].split()[:11])
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=r"p.txt:4: a pose has 12 numbers; got 11"):
        read_trajectory(p)
    q = tmp_path / "q.txt"
    q.write_text(" ".join(["1"] * 13) + "\n")
    with pytest.raises(DatasetError, match=r"q.txt:1: expected 8 numbers .*12 .*got 13"):
        read_trajectory(q)
    with pytest.raises(DatasetError, match=r"q.txt:1: a pose has 12 numbers; got 13"):
        read_trajectory(q, "kitti")


@pytest.mark.parametrize("text", ["", "\n\n", "# timestamp tx ty tz qx qy qz qw\n"])
def test_empty_files(text, tmp_path):
    p = tmp_path / "e.txt"
    p.write_text(text)
    with pytest.raises(DatasetError, match="no poses"):
        read_trajectory(p)
    for fmt in ("tum", "kitti"):
        with pytest.raises(DatasetError, match="no poses"):
            read_trajectory(p, fmt)


def test_a_non_rotation_matrix_is_refused_with_its_line(tmp_path):
    T = np.tile(np.eye(4), (4, 1, 1))
    T[2, :3, :3] = [[1, 0, 0], [0, 2, 0], [0, 0, 1]]
    p = _write_kitti(tmp_path / "p.txt", T)
    with pytest.raises(DatasetError, match=r"p.txt:3: the 3x3 part is not a rotation.*det 2"):
        read_trajectory(p)
    T[2, :3, :3] = np.diag([1.0, 1.0, -1.0])  # a reflection
    _write_kitti(p, T)
    with pytest.raises(DatasetError, match=r"p.txt:3: .*det -1"):
        read_trajectory(p)


def test_tum_zero_quaternion_and_nan_are_one_line(tmp_path):
    p = tmp_path / "z.tum"
    p.write_text("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 0\n")
    with pytest.raises(DatasetError, match=r"z.tum:2: expected finite numbers and a unit quaternion"):
        read_trajectory(p)
    p.write_text("0 0 0 nan 0 0 0 1\n")
    with pytest.raises(DatasetError, match=r"z.tum:1: expected finite numbers"):
        read_trajectory(p)


def test_missing_file_folder_and_bad_options(tmp_path):
    with pytest.raises(DatasetError, match="not found"):
        read_trajectory(tmp_path / "nope.txt")
    with pytest.raises(DatasetError, match="is a folder"):
        read_trajectory(tmp_path)
    rng = np.random.default_rng(1)
    est, gt = _files(tmp_path, rng, n=30)
    with pytest.raises(ConfigError, match="format must be one of"):
        read_trajectory(est, "csv")
    e, g = read_trajectory(est), read_trajectory(gt)
    with pytest.raises(ConfigError, match=r"align must be one of .se3., .sim3., .none.; got .sim\(3\)."):
        evaluate_trajectory(e, g, align="sim(3)")
    with pytest.raises(ConfigError, match="delta_frames"):
        evaluate_trajectory(e, g, delta_frames=0)
    with pytest.raises(ConfigError, match="max_diff"):
        evaluate_trajectory(e, g, max_diff=-1)


def test_degenerate_positions_for_alignment_are_one_line(tmp_path):
    n = 10
    G = _se3(np.eye(3), np.column_stack([np.arange(n), np.zeros(n), np.zeros(n)]))  # one straight line
    t = np.arange(n) * 0.1
    a, b = write_tum(tmp_path / "a.tum", t, G), write_tum(tmp_path / "b.tum", t, G)
    with pytest.raises(InputError, match="degenerate"):
        evaluate_files(a, b, align="se3")
    assert evaluate_files(a, b, align="none").ate_m.max == 0.0
    c = write_tum(tmp_path / "c.tum", t[:2], G[:2])
    with pytest.raises(InputError, match="at least 3 associated poses; got 2"):
        evaluate_files(c, b)


REAL = Path(__file__).resolve().parents[3] / "shared" / "data" / "real" / "kitti_odometry"


@pytest.mark.skipif(not (REAL / "poses" / "01.txt").is_file(), reason="../shared/data/real is not present")
def test_real_kitti_poses_against_a_perturbed_copy_equal_evo(tmp_path):
    gt = REAL / "poses" / "01.txt"
    G = read_trajectory(gt).T_world_cam
    assert len(G) == 51
    rng = np.random.default_rng(12)
    est = _write_kitti(tmp_path / "est.txt", _estimate(rng, G, scale=1.0))
    for align in ("se3", "sim3"):
        r = evaluate_files(est, gt, align=align)
        ref = _evo(est, gt, "kitti", align)
        _assert_stats(r.ate_m, ref["ate"])
        _assert_stats(r.rpe_frames.trans_m, ref["rpe_frames_trans"])
        assert r.scale == pytest.approx(ref["scale"], **TOL)
        assert r.kitti.t_rel_percent is None and r.path_length_m == pytest.approx(51.76, abs=0.01)


_NASTY = ["nan", "inf", "-inf", "1e309", "", "abc", "#", ",", "0x10", "1e13", "\x00", "1 2", "\xff"]


def test_fuzzed_files_give_a_trajectory_or_one_line(tmp_path):
    """Mutated TUM and KITTI files: a valid trajectory or a DatasetError, never another exception."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from stereoslam.errors import StereoSLAMError

    rng = np.random.default_rng(13)
    G = _ground_truth(rng, 4)
    tum = write_tum(tmp_path / "v.tum", np.arange(4) * 0.1, G).read_text()
    kitti = _write_kitti(tmp_path / "v.txt", G).read_text()

    @settings(max_examples=120, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(data=st.data())
    def run(data):
        text = data.draw(st.sampled_from([tum, kitti]))
        tokens = text.replace("\n", " \n ").split(" ")
        for _ in range(data.draw(st.integers(1, 3))):
            i = data.draw(st.integers(0, len(tokens) - 1))
            tokens[i] = data.draw(st.sampled_from(_NASTY))
        p = tmp_path / "f.txt"
        p.write_bytes(" ".join(tokens).replace(" \n ", "\n").encode("utf-8", "surrogateescape"))
        try:
            tr = read_trajectory(p, data.draw(st.sampled_from(["auto", "tum", "kitti"])))
        except StereoSLAMError as exc:
            assert isinstance(exc, DatasetError) and "\n" not in str(exc)
            return
        assert len(tr) >= 1 and np.isfinite(tr.T_world_cam).all() and np.isfinite(tr.t).all()

    run()

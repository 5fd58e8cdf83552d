"""``stereoslam eval-trajectory EST GT``: the report, --json and -o equal the library's figures (which
tests/slam/test_trajectory_eval.py checks against evo), and bad input is one line with exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stereoslam.cli.main import main
from stereoslam.io.tum import write_tum
from stereoslam.slam.trajectory_eval import evaluate_files

REAL = Path(__file__).resolve().parents[3] / "shared" / "data" / "real" / "kitti_odometry"


def _pair(tmp_path, n=80, seed=0):
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.02, (n, 3)), axis=0)).as_matrix()
    T[:, :3, 3] = np.cumsum(rng.normal([0.5, 0, 0.3], 0.1, (n, 3)), axis=0)
    E = T.copy()
    E[:, :3, 3] = 0.9 * T[:, :3, 3] + rng.normal(0, 0.05, (n, 3))
    t = 10 + 0.1 * np.arange(n)
    return write_tum(tmp_path / "est.tum", t + 0.003, E), write_tum(tmp_path / "gt.tum", t, T)


def _kitti(path: Path, T) -> Path:
    path.write_text("\n".join(" ".join(f"{x:.12e}" for x in Ti[:3].ravel()) for Ti in T) + "\n")
    return path


def _one_error_line(capsys, rc, part):
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert rc == 2, cap.err
    assert len(err) == 1 and err[0].startswith("stereoslam: error: ") and part in err[0], cap.err
    assert "Traceback" not in cap.err and cap.out == ""


@pytest.mark.parametrize("align", ["se3", "sim3", "none"])
def test_json_equals_the_library(align, tmp_path, capsys):
    est, gt = _pair(tmp_path)
    assert main(["eval-trajectory", str(est), str(gt), "--align", align, "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    ref = evaluate_files(est, gt, align=align)
    assert got["align"] == align and got["n_matched"] == ref.n_matched == 80
    assert got["ate_m"]["rmse"] == ref.ate_m.rmse and got["ate_m"]["max"] == ref.ate_m.max
    assert got["rpe_frames"]["trans_m"]["rmse"] == ref.rpe_frames.trans_m.rmse
    assert got["rpe_metres"]["rot_deg"]["mean"] == ref.rpe_metres.rot_deg.mean
    assert got["scale"] == ref.scale and got["sim3_scale"] == pytest.approx(1 / 0.9, rel=0.02)
    assert (got["scale"] == got["sim3_scale"]) == (align == "sim3")
    assert got["kitti"]["t_rel_percent"] is None and "100 m" in got["kitti"]["note"]


def test_report_out_file_and_quiet(tmp_path, capsys):
    est, gt = _pair(tmp_path)
    out = tmp_path / "r" / "eval.json"
    assert main(["eval-trajectory", str(est), str(gt), "-a", "sim3", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    ref = evaluate_files(est, gt, align="sim3")
    assert f"80 pairs within 0.01 s; alignment sim3 (scale {ref.scale:.6f})" in text
    ate_row = next(ln for ln in text.splitlines() if ln.startswith("ATE (m)"))
    assert ate_row.split()[2:4] == [f"{ref.ate_m.rmse:.4f}", f"{ref.ate_m.mean:.4f}"]
    assert "RPE 1 frame (deg)" in text and "RPE 1 m (m)" in text and f"wrote {out}" in text
    assert "KITTI t_rel, r_rel: none" in text
    saved = json.loads(out.read_text())
    assert saved["ate_m"]["rmse"] == ref.ate_m.rmse and saved["files"]["estimate_format"] == "tum"
    assert main(["eval-trajectory", str(est), str(gt), "-q"]) == 0
    assert capsys.readouterr().out == ""


def test_kitti_figures_on_a_long_path(tmp_path, capsys):
    n = 400  # 2 m a frame: 800 m
    G = np.tile(np.eye(4), (n, 1, 1))
    G[:, 2, 3] = 2.0 * np.arange(n)
    P = G.copy()
    P[:, 2, 3] *= 1.01
    gt, est = _kitti(tmp_path / "gt.txt", G), _kitti(tmp_path / "est.txt", P)
    # a straight line has no unique Umeyama rotation: evaluate unaligned, as KITTI does
    assert main(["eval-trajectory", str(est), str(gt), "--align", "none", "--json"]) == 0
    k = json.loads(capsys.readouterr().out)["kitti"]
    assert k["n_segments"] > 100 and k["t_rel_percent"] == pytest.approx(1.0, rel=0.02)
    assert k["r_rel_deg_per_100m"] == 0.0
    assert main(["eval-trajectory", str(est), str(gt), "--align", "se3"]) == 2
    assert "degenerate" in capsys.readouterr().err


def test_no_common_timestamps(tmp_path, capsys):
    est, gt = _pair(tmp_path)
    far = write_tum(tmp_path / "far.tum", 500 + np.arange(5.0), np.tile(np.eye(4), (5, 1, 1)))
    _one_error_line(capsys, main(["eval-trajectory", str(far), str(gt)]), "no common timestamps")


def test_kitti_wrong_column_count(tmp_path, capsys):
    p = _kitti(tmp_path / "poses.txt", np.tile(np.eye(4), (6, 1, 1)))
    lines = p.read_text().splitlines()
    lines[4] += " 0.5"
    p.write_text("\n".join(lines) + "\n")
    est, _ = _pair(tmp_path)
    _one_error_line(capsys, main(["eval-trajectory", str(est), str(p)]), "poses.txt:5: a pose has 12 numbers; got 13")


def test_empty_file_non_rotation_missing_file_and_bad_options(tmp_path, capsys):
    est, gt = _pair(tmp_path)
    empty = tmp_path / "empty.txt"
    empty.write_text("")
    _one_error_line(capsys, main(["eval-trajectory", str(empty), str(gt)]), "no poses")
    T = np.tile(np.eye(4), (3, 1, 1))
    T[1, :3, :3] *= 1.5
    bad = _kitti(tmp_path / "scaled.txt", T)
    _one_error_line(capsys, main(["eval-trajectory", str(est), str(bad)]),
                    "scaled.txt:2: the 3x3 part is not a rotation")
    _one_error_line(capsys, main(["eval-trajectory", str(est), str(tmp_path / "nope.tum")]), "not found")
    _one_error_line(capsys, main(["eval-trajectory", str(est), str(gt), "--align", "sim(3)"]), "align must be one of")
    _one_error_line(capsys, main(["eval-trajectory", str(est), str(gt), "--delta", "0"]), "delta_frames")
    _one_error_line(capsys, main(["eval-trajectory", str(est), str(gt), "--gt-format", "csv"]), "format must be one of")
    # the output path is refused before any work
    _one_error_line(capsys, main(["eval-trajectory", str(empty), str(gt), "-o", str(tmp_path / "r.csv")]), ".json")


@pytest.mark.skipif(not (REAL / "poses" / "01.txt").is_file(), reason="../shared/data/real is not present")
def test_real_kitti_ground_truth_against_itself(capsys):
    gt = REAL / "poses" / "01.txt"
    assert main(["eval-trajectory", str(gt), str(gt), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["n_matched"] == 51 and got["ate_m"]["max"] < 1e-9 and got["rpe_frames"]["trans_m"]["max"] < 1e-9
    assert got["path_length_m"] == pytest.approx(51.76, abs=0.01) and got["kitti"]["t_rel_percent"] is None
    assert "10 Hz" in got["files"]["ground_truth_times"]

"""The demo job end to end on a short sequence, its report in a browser, and a real SIGINT."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from stereoslam.io.ply import read_ply
from stereoslam.io.tum import read_tum
from stereoslam.pipeline.runs.demo import DemoConfig, run_demo

from ._browser import chromium, images_loaded, screenshot


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    steps = []
    metrics = run_demo(out, DemoConfig(rounds=1, max_frames=12, motorcycle=False),
                       progress=lambda done, total: steps.append((done, total)))
    return out, metrics, steps


def test_demo_writes_everything(demo_run):
    out, metrics, _ = demo_run
    for name in ("report.html", "map_and_path.png", "metrics.json", "fastslam_sad/trajectory.tum",
                 "fastslam_mldp/trajectory.tum", "fastslam_mldp/groundtruth.tum", "fastslam_mldp/map.ply",
                 "vo/trajectory.tum", "fastslam_sad/disparity/000000.png"):
        assert (out / name).is_file(), name
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["fastslam_mldp"]["frames"] == 12
    t, T = read_tum(out / "fastslam_mldp" / "trajectory.tum")
    assert len(t) == 12
    # Twelve frames from the true start pose: the estimate stays within a few cm of the truth.
    assert metrics["fastslam_sad"]["ate_rmse_cm"] < 5.0
    assert metrics["fastslam_mldp"]["ate_rmse_cm"] < 5.0
    assert metrics["vo"]["ate_rmse_cm"] < 5.0
    xyz, _ = read_ply(out / "fastslam_mldp" / "map.ply")
    assert len(xyz) == metrics["fastslam_mldp"]["landmarks"] > 20


def test_demo_progress_counts_every_frame_of_its_three_runs(demo_run):
    _, _, steps = demo_run  # 12 frames each of FastSLAM-SAD, FastSLAM-ML-DP and VO, total known throughout
    assert steps == [(i, 36) for i in range(1, 37)]


def test_demo_report_in_chromium(demo_run, tmp_path):
    chromium()
    out, _, _ = demo_run
    n, ok = images_loaded(out / "report.html", tmp_path)
    assert n >= 4 and ok == n
    shot = screenshot(out / "report.html", tmp_path / "shot.png", size=(1200, 1600))
    assert len(np.unique(shot.reshape(-1, 3), axis=0)) > 500
    assert (shot.min(axis=2) < 200).mean() > 0.05


def test_sigint_mid_run_leaves_valid_trajectory_and_cloud(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "stereoslam.cli.main", "run", "--source", "sim:room?frames=300&size=160x120",
           "--stages", "disparity,cloud,vo,write_trajectory,write_cloud", "--set", "disparity.method=\"sad\"",
           "--set", "disparity.max_disparity=32", "--out", str(out), "--quiet"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    traj = out / "trajectory.tum"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        if traj.is_file() and len(traj.read_text().splitlines()) >= 1 + 8:
            break
        if proc.poll() is not None:
            pytest.fail(f"run ended early: {proc.stderr.read()[-800:]}")
        time.sleep(0.2)
    else:
        proc.kill()
        pytest.fail("the run did not reach 8 frames in time")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-800:]
    assert "interrupted after" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    n = summary["frames"]
    assert summary["interrupted"] and 8 <= n < 300
    t, T = read_tum(traj)
    assert len(t) == n  # every finished frame, nothing torn
    xyz, rgb = read_ply(out / "cloud.ply")
    assert len(xyz) > 100 and rgb is not None and np.isfinite(xyz).all()

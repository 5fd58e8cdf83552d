"""The image chain (rendered room -> corners -> sparse disparity -> FastSLAM) and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stereoslam.cli.main import main
from stereoslam.errors import ConfigError, DatasetError, InputError
from stereoslam.io.sources import open_source
from stereoslam.pipeline.runs.fastslam import load_observation_log
from stereoslam.slam.fastslam.evaluate import evaluate_fastslam
from stereoslam.slam.fastslam.filter import FastSLAMConfig, run_fastslam
from stereoslam.slam.fastslam.frames import FrameObservationConfig, frame_observations, observations_from_frames


@pytest.fixture(scope="module")
def chain_log():
    return observations_from_frames(open_source("sim:room?frames=25"))


def test_frame_observations_match_true_disparity():
    src = open_source("sim:room?frames=3")
    pair = src[1]
    obs = frame_observations(pair)
    assert len(obs) >= 15
    u = np.round(obs.z[:, 0]).astype(int)
    v = np.round(obs.z[:, 1]).astype(int)
    gt = pair.gt.disparity[v, u]
    err = np.abs(obs.z[:, 2] - gt)
    assert np.mean(err < 1.0) >= 0.9, np.sort(err)[-5:]
    assert obs.descriptors.shape == (len(obs), 8) and obs.descriptors.dtype == np.uint8
    assert np.all(obs.ids == -1)
    w, h = pair.rig.size
    assert np.all((obs.z[:, 0] >= 6) & (obs.z[:, 0] <= w - 7) & (obs.z[:, 0] - obs.z[:, 2] >= 6))


def test_chain_log_carries_odometry_and_truth(chain_log):
    src = open_source("sim:room?frames=25")
    assert len(chain_log) == 25
    np.testing.assert_allclose(chain_log.v, src.odometry.v)
    np.testing.assert_allclose(chain_log.T_world_base_true, src.path.T_world_base)
    assert chain_log.rig == src.rig


def test_images_to_fastslam_ml(chain_log):
    res = run_fastslam(chain_log, FastSLAMConfig(n_particles=10, version=2, association="ml"))
    acc = evaluate_fastslam(res, chain_log)
    assert acc.ate_mean < 0.03
    assert np.isnan(acc.map_rmse)  # no true map for rendered images
    # the landmarks lie in the room (walls, furniture), not at random depths
    xyz = res.landmarks.xyz
    inside = (xyz[:, 0] > -0.2) & (xyz[:, 0] < 5.7) & (xyz[:, 1] > -0.2) & (xyz[:, 1] < 4.4)
    assert np.mean(inside) > 0.9


def test_chain_errors():
    with pytest.raises(DatasetError, match="odometry"):
        observations_from_frames(open_source("middlebury:motorcycle"))
    with pytest.raises(ConfigError, match="detector"):
        FrameObservationConfig(detector="fast")
    with pytest.raises(ConfigError, match="min_disparity"):
        FrameObservationConfig(min_disparity=10, max_disparity=5)
    with pytest.raises(InputError, match="non-empty"):
        load_observation_log("")


def test_cli_landmarks_run(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["fastslam", "--source", "landmarks:room?frames=150", "--particles", "10", "--variant", "2",
               "--association", "known", "--out", str(out)])
    assert rc == 0
    assert "ATE" in capsys.readouterr().out
    m = json.loads((out / "metrics.json").read_text())
    assert m["ate_mean"] < 0.03 and m["map_rmse"] < 0.05
    for name in ("trajectory_mean.tum", "trajectory_best.tum", "map.csv", "map.ply", "map_and_path.png",
                 "config.json", "observations.csv"):
        assert (out / name).is_file()
    # the written observations replay to the same filter result
    out2 = tmp_path / "replay"
    assert main(["fastslam", "--source", str(out / "observations.csv"), "--particles", "10",
                 "--out", str(out2)]) == 0
    a = np.loadtxt(out / "trajectory_mean.tum")
    b = np.loadtxt(out2 / "trajectory_mean.tum")
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_cli_errors_are_one_line_exit_2(tmp_path, capsys):
    rc = main(["fastslam", "--source", "landmarks:room?bogus=1", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "bogus" in err and len(err.strip().splitlines()) == 1
    rc = main(["fastslam", "--source", "landmarks:room?frames=5", "--dof", "4", "--out", str(tmp_path)])
    assert rc == 2 and "dof" in capsys.readouterr().err
    rc = main(["fastslam", "--source", "sim:room?frames=2", "--association", "known", "--out", str(tmp_path)])
    assert rc == 2 and "association ml" in capsys.readouterr().err
    rc = main(["fastslam", "--source", str(tmp_path / "missing.csv"), "--out", str(tmp_path)])
    assert rc == 2 and "not found" in capsys.readouterr().err

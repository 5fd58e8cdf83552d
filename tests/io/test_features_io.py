"""The per-frame feature stream: CSV and NPZ round trips, streaming, bad files."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.camera.model import StereoRig
from stereoslam.errors import DatasetError, InputError
from stereoslam.features import Features
from stereoslam.geometry.triangulation import triangulate
from stereoslam.io.features_io import (
    FeatureCsvWriter,
    FeatureFrame,
    read_features_csv,
    read_features_npz,
    write_features_csv,
    write_features_npz,
)


def _frames(n_frames=3, seed=0, full=True):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n_frames):
        n = int(rng.integers(0, 30)) if k else 25
        kw = {}
        if full:
            kw = dict(d=rng.uniform(1, 60, n), X=rng.normal(size=n), Y=rng.normal(size=n),
                      Z=rng.uniform(0.5, 9, n),
                      descriptor=rng.integers(0, 2**62, n, dtype=np.uint64) | np.uint64(2**63))
        out.append(FeatureFrame(k * 2, 0.1 * k + 1e9, rng.uniform(0, 640, n), rng.uniform(0, 480, n),
                                rng.uniform(0, 1, n), **kw))
    return out


@pytest.mark.parametrize("full", [True, False])
def test_csv_round_trip_is_exact(tmp_path, full):
    frames = _frames(full=full)
    p = write_features_csv(tmp_path / "f.csv", frames)
    back = read_features_csv(p)
    assert [len(f) for f in back] == [len(f) for f in frames if len(f)]
    for a, b in zip([f for f in frames if len(f)], back, strict=True):
        assert a == b
    header = p.read_text().splitlines()[0]
    assert header == ("frame,timestamp,u,v,d,X,Y,Z,score,descriptor" if full else "frame,timestamp,u,v,score")


def test_npz_round_trip_keeps_empty_frames(tmp_path):
    frames = _frames(4, seed=1)
    p = write_features_npz(tmp_path / "f.npz", frames)
    back = read_features_npz(p)
    assert back == frames
    assert back[0].descriptor.dtype == np.uint64 and back[0].X.dtype == np.float64


def test_streaming_writer_flushes_each_frame(tmp_path):
    p = tmp_path / "s.csv"
    frames = _frames(2, seed=2)
    w = FeatureCsvWriter(p)
    w.write(frames[0])
    # readable before close: an interrupted run keeps this frame
    assert read_features_csv(p) == [frames[0]]
    with pytest.raises(InputError, match="columns"):
        w.write(_frames(1, full=False)[0])
    w.close()


def test_from_matches_triangulates():
    from stereoslam.stereo.sparse import SparseMatches

    rig = StereoRig.from_rectified(500.0, 320.0, 240.0, 0.1, (640, 480))
    uv = np.array([[100.0, 50.0], [400.0, 300.0]], np.float32)
    d = np.array([10.0, 25.0], np.float32)
    m = SparseMatches(uv, d, np.zeros(2, np.int32), np.zeros(2, np.int32), np.ones(2, np.float32),
                      np.array([1, 2], np.uint64), np.arange(2), 2, {})
    fr = FeatureFrame.from_matches(m, rig, frame=5, timestamp=1.5)
    np.testing.assert_allclose(fr.xyz, triangulate(uv, d, rig))
    assert fr.columns == ("frame", "timestamp", "u", "v", "d", "X", "Y", "Z", "score", "descriptor")
    assert FeatureFrame.from_matches(m).X is None
    f = FeatureFrame.from_features(Features(uv, [0.5, 0.25]))
    assert f.columns == ("frame", "timestamp", "u", "v", "score")


def test_bad_frames_and_files(tmp_path):
    with pytest.raises(InputError, match="values like u"):
        FeatureFrame(0, 0.0, [1, 2], [1], [1, 2])
    with pytest.raises(InputError, match="X, Y, Z"):
        FeatureFrame(0, 0.0, [1], [1], [1], X=[1.0])
    with pytest.raises(InputError, match="no frames"):
        write_features_csv(tmp_path / "x.csv", [])
    with pytest.raises(InputError, match="same columns"):
        write_features_npz(tmp_path / "x.npz", _frames(1) + _frames(1, full=False))
    with pytest.raises(DatasetError, match="not found"):
        read_features_csv(tmp_path / "missing.csv")
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(DatasetError, match="not a feature CSV"):
        read_features_csv(tmp_path / "bad.csv")
    (tmp_path / "bad2.csv").write_text("frame,timestamp,u,v,score\n0,0,x,1,1\n")
    with pytest.raises(DatasetError, match="malformed"):
        read_features_csv(tmp_path / "bad2.csv")
    np.savez(tmp_path / "bad.npz", a=np.zeros(3))
    with pytest.raises(DatasetError, match="not a feature NPZ"):
        read_features_npz(tmp_path / "bad.npz")

"""write_features keeps the coordinates of every observation the triangulate stage triangulated,
also in frames where it dropped some (invalid disparity, behind the camera, beyond max_depth)."""

from __future__ import annotations

import csv
from dataclasses import dataclass

import numpy as np
import pytest

from stereoslam.camera.model import StereoRig
from stereoslam.errors import DatasetError
from stereoslam.geometry.triangulation import triangulate
from stereoslam.io.sources import open_source
from stereoslam.pipeline.config import PipelineConfig
from stereoslam.pipeline.programs import PROGRAMS, Program
from stereoslam.pipeline.record import FrameRecord
from stereoslam.pipeline.runner import Pipeline
from stereoslam.pipeline.sinks import WriteFeatures
from stereoslam.pipeline.stage import RunContext, Stage, register_stage
from stereoslam.pipeline.stages_vision import TriangulateStage

CAPTURED: list = []


@register_stage
class _CaptureObservations(Stage):
    """Test stage: keeps each frame's observations and rig as the sink receives them."""

    name = "_capture_observations"
    requires = ("observations", "rig")

    @dataclass(frozen=True)
    class Params:
        pass

    def process(self, rec):
        CAPTURED.append((rec.index, np.array(rec["observations"], np.float64), rec.rig))
        return rec


def _read_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _expected_xyz(obs, rig, max_depth):
    """What the rows must hold: the stage's float32 triangulation, NaN where it keeps no point."""
    xyz = triangulate(obs[:, :2], obs[:, 2], rig).astype(np.float32)
    bad = ~(np.isfinite(xyz).all(1) & (xyz[:, 2] > 0) & (xyz[:, 2] < max_depth))
    xyz[bad] = np.nan
    return xyz, bad


def _check_rows(rows, captured, max_depth):
    """Every row's X, Y, Z are exactly the triangulated point of its (u, v, d), or nan where none.

    Returns the numbers of rows with a point and without, and of frames holding both."""
    by_frame: dict[int, list] = {}
    for r in rows:
        by_frame.setdefault(int(r["frame"]), []).append(r)
    n_point = n_nan = mixed = 0
    for index, obs, rig in captured:
        frame_rows = by_frame.pop(index, [])
        assert len(frame_rows) == len(obs)
        xyz, bad = _expected_xyz(obs, rig, max_depth)
        for r, p, (u, v, d) in zip(frame_rows, xyz, obs, strict=True):
            assert (r["u"], r["v"], r["d"]) == (f"{u:.3f}", f"{v:.3f}", f"{d:.4f}")
            assert (r["X"], r["Y"], r["Z"]) == tuple(f"{c:.5f}" for c in p), (index, r)
        n_point += int((~bad).sum())
        n_nan += int(bad.sum())
        mixed += bool(bad.any() and (~bad).any())
    assert not by_frame  # no rows of frames the sink never saw
    return n_point, n_nan, mixed


def test_rows_of_a_frame_with_dropped_points_keep_their_coordinates(tmp_path):
    rig = StereoRig.from_rectified(100.0, 31.5, 23.5, 0.1, (64, 48))
    obs = np.array([
        [10.0, 12.0, 8.0],     # Z = 1.25 m
        [20.0, 30.0, np.nan],  # no disparity
        [30.5, 5.25, 0.0],     # d + doffs <= 0: no point
        [40.0, 40.0, -3.0],    # negative disparity
        [50.0, 20.0, 0.25],    # Z = 40 m, beyond max_depth (20 m)
        [60.0, 47.0, 16.5],
    ])
    rec = FrameRecord(3, 0.3, {"observations": obs, "rig": rig})
    tri, sink = TriangulateStage(), WriteFeatures()
    ctx = RunContext(out_dir=tmp_path)
    tri.start(ctx)
    sink.start(ctx)
    sink.process(tri.process(rec))
    sink.finish()
    assert rec["point_index"].tolist() == [0, 5]
    assert rec["points"].shape == (2, 3)
    rows = _read_rows(tmp_path / "features.csv")
    assert [r["X"] == "nan" for r in rows] == [False, True, True, True, True, False]
    assert _check_rows(rows, [(3, obs, rig)], 20.0) == (2, 4, 1)
    assert (rows[0]["X"], rows[0]["Y"], rows[0]["Z"]) == ("-0.26875", "-0.14375", "1.25000")


def test_points_without_an_index(tmp_path):
    """A stage giving one point per observation without ``point_index`` is taken row for row;
    points that cannot be matched to the observations leave the rows nan."""
    obs = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    pts = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]], np.float32)
    sink = WriteFeatures()
    sink.start(RunContext(out_dir=tmp_path))
    sink.process(FrameRecord(0, 0.0, {"observations": obs, "points": pts}))
    sink.process(FrameRecord(1, 0.1, {"observations": obs, "points": pts[:1]}))
    sink.finish()
    rows = _read_rows(tmp_path / "features.csv")
    assert [(r["X"], r["Z"]) for r in rows] == [("0.10000", "0.30000"), ("0.40000", "0.60000"),
                                               ("nan", "nan"), ("nan", "nan")]


def _run_program(program, spec, tmp_path, max_depth):
    """Run ``program`` with the capture stage just before write_features."""
    try:
        source = open_source(spec)
    except DatasetError as exc:  # the scikit-image data set may be missing
        pytest.skip(f"{spec} is not available: {exc}")
    stages = list(PROGRAMS[program].stages)
    at = [s for s, _ in stages].index("write_features")
    stages.insert(at, ("_capture_observations", {}))
    cfg = PipelineConfig(program="p", programs={"p": Program("p", "p", tuple(stages))},
                         stage_options={"triangulate": {"max_depth": max_depth}})
    CAPTURED.clear()
    Pipeline(cfg).run(source, tmp_path)
    return _read_rows(tmp_path / "features.csv"), list(CAPTURED)


def test_simulated_features_run(tmp_path):
    # the room's features lie 0.6 to 15 m away (median 2.5 m): a 2 m limit drops some in every frame
    rows, captured = _run_program("features", "sim:room?frames=6&size=320x240", tmp_path, 2.0)
    n_point, n_nan, mixed = _check_rows(rows, captured, 2.0)
    assert len(captured) == 6 and n_point > 100 and n_nan > 100 and mixed == 6


def test_middlebury_motorcycle_sparse_run(tmp_path):
    rows, captured = _run_program("sparse", "middlebury:motorcycle", tmp_path, 3.0)
    n_point, n_nan, mixed = _check_rows(rows, captured, 3.0)
    assert len(captured) == 1 and n_point > 100 and n_nan > 10 and mixed == 1

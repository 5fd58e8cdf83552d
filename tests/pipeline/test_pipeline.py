"""The streaming pipeline: configuration errors, stage order, program switching without dropped
frames, interruption safety and per-stage timing."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from stereoslam.camera.model import StereoRig
from stereoslam.errors import ConfigError
from stereoslam.io.ply import read_ply
from stereoslam.io.sources import FrameSource
from stereoslam.io.tum import read_tum
from stereoslam.pipeline.config import PipelineConfig, load_config, parse_override
from stereoslam.pipeline.programs import Program, ProgramSwitcher
from stereoslam.pipeline.runner import Pipeline
from stereoslam.pipeline.stage import Stage, make_stage, register_stage
from stereoslam.types import GroundTruth, StereoPair


class ToySource(FrameSource):
    """n frames of random texture; the right image is the left shifted by 4 px."""

    name = "toy"

    def __init__(self, n=8, rig=True, shape=(32, 48)):
        self.n, self.shape = n, shape
        h, w = shape
        self.rig = StereoRig.from_rectified(100.0, w / 2, h / 2, 0.1, (w, h)) if rig else None

    def __len__(self):
        return self.n

    def __iter__(self):
        for i in range(self.n):
            left = np.random.default_rng(i).integers(0, 256, self.shape, dtype=np.uint8)
            right = np.roll(left, -4, axis=1)
            T = np.eye(4)
            T[0, 3] = 0.1 * i
            yield StereoPair(left, right, 0.1 * i, self.rig, GroundTruth(T_world_cam=T), i)


@register_stage
class _TagStage(Stage):
    """Test stage: marks which program processed a frame and emits a pose and two points."""

    name = "_tag"
    provides = ("detections", "T_world_cam", "points")

    @dataclass(frozen=True)
    class Params:
        tag: str = "a"

    def process(self, rec):
        rec["detections"] = {"tag": self.params.tag}
        rec["T_world_cam"] = rec.gt.T_world_cam
        rec["points"] = np.array([[0, 0, 1.0], [rec.index, 0, 2.0]], np.float32)
        return rec


def _cfg(programs, initial, **kw):
    progs = {n: Program(n, n, tuple(stages)) for n, stages in programs.items()}
    return PipelineConfig(program=initial, programs=progs, **kw)


def test_unknown_stage_and_parameter_are_named():
    with pytest.raises(ConfigError, match=r"unknown stage 'dispraity'.*known stages: .*disparity"):
        make_stage("dispraity")
    with pytest.raises(ConfigError, match=r"stage 'disparity' has no parameter 'blocksize'; allowed: method"):
        make_stage("disparity", {"blocksize": 5})
    with pytest.raises(ConfigError, match="max_disparity must exceed min_disparity"):
        make_stage("disparity", {"min_disparity": 10, "max_disparity": 5})


def test_stage_order_that_cannot_work():
    cfg = _cfg({"p": [("triangulate", {}), ("disparity", {})]}, "p")
    msg = r"'triangulate' \(position 1\) needs 'observations'.*put one of \[.*consistency"
    with pytest.raises(ConfigError, match=msg):
        Pipeline(cfg).check(ToySource())
    cfg = _cfg({"p": [("disparity", {}), ("cloud", {})]}, "p")
    with pytest.raises(ConfigError, match=r"'cloud' \(position 2\) needs 'rig'.*--rig rig.yaml"):
        Pipeline(cfg).check(ToySource(rig=False))


def test_toml_file_and_overrides(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('source = "middlebury:motorcycle"\nstages = ["disparity", "write_disparity"]\n'
                 '[disparity]\nmethod = "sad"\nmax_disparity = 48\n')
    cfg = load_config(f, overrides=["disparity.max_disparity=32", "write_disparity.png=false"])
    assert cfg.source == "middlebury:motorcycle" and cfg.program == "custom"
    assert cfg.stage_options["disparity"] == {"method": "sad", "max_disparity": 32}
    assert cfg.stage_options["write_disparity"] == {"png": False}
    text = cfg.to_toml()
    import tomllib

    doc = tomllib.loads(text)
    first = doc["resolved"]["custom"]["stages"][0]
    assert first == {"name": "disparity", "options": {"method": "sad", "max_disparity": 32}}
    (tmp_path / "again.toml").write_text(text)  # the saved configuration loads back the same
    again = load_config(tmp_path / "again.toml")
    assert again.stage_options == cfg.stage_options and again.programs == cfg.programs
    f.write_text('sauce = "x"\n')
    with pytest.raises(ConfigError, match="unknown key 'sauce'.*allowed: source, program, stages"):
        load_config(f)
    with pytest.raises(ConfigError, match="unknown program 'nope'; known programs: disparity"):
        load_config(program="nope")
    with pytest.raises(ConfigError, match="stage.param=value"):
        parse_override("method=sad")
    assert parse_override("disparity.method=sad") == ("disparity", "method", "sad")


def test_switching_program_mid_run_changes_stages_from_next_frame(tmp_path):
    cfg = _cfg({"a": [("_tag", {"tag": "a"})], "b": [("_tag", {"tag": "b"}), ("write_images", {})]}, "a")
    control = tmp_path / "control"
    seen = []

    def on_frame(rec):
        seen.append((rec.index, rec["detections"]["tag"], rec.program))
        if rec.index == 2:
            control.write_text("b\n")  # as an operator would, while frame 3 is being read

    summary = Pipeline(cfg).run(ToySource(8), tmp_path / "out", on_frame=on_frame,
                                switcher=ProgramSwitcher("a", ["a", "b"], control))
    assert summary.frames == 8  # no frame dropped
    assert [t for _, t, _ in seen] == ["a"] * 3 + ["b"] * 5
    assert summary.program_log == [(0, "a"), (3, "b")]
    written = sorted(p.name for p in (tmp_path / "out" / "images").iterdir())
    assert written[0] == "000003_left.png" and len(written) == 10
    timing = json.loads((tmp_path / "out" / "summary.json").read_text())["timings"]
    assert {r["stage"] for r in timing} == {"source", "_tag", "write_images"}
    assert next(r for r in timing if r["stage"] == "_tag")["frames"] == 8


def test_unknown_program_in_control_file_is_logged_not_fatal(tmp_path):
    sw = ProgramSwitcher("a", ["a", "b"], tmp_path / "control")
    (tmp_path / "control").write_text("zzz")
    assert sw.at_frame(0) == "a" and sw.rejected == ["zzz"]


def test_interrupted_run_keeps_valid_outputs(tmp_path):
    cfg = _cfg({"a": [("_tag", {}), ("write_trajectory", {}), ("write_cloud", {})]}, "a")
    n_stop = 5

    def on_frame(rec):
        if rec.index == n_stop - 1:
            raise KeyboardInterrupt

    out = tmp_path / "out"
    summary = Pipeline(cfg).run(ToySource(20), out, on_frame=on_frame)
    assert summary.interrupted and summary.frames == n_stop
    t, T = read_tum(out / "trajectory.tum")
    assert len(t) == n_stop
    np.testing.assert_allclose(T[-1][0, 3], 0.1 * (n_stop - 1))
    xyz, _ = read_ply(out / "cloud.ply")
    assert len(xyz) == 2 * n_stop
    # points were moved into the world frame with the frame's pose
    np.testing.assert_allclose(xyz[-1], [n_stop - 1 + 0.1 * (n_stop - 1), 0, 2.0], atol=1e-5)
    assert json.loads((out / "summary.json").read_text())["interrupted"] is True
    assert Path(out / "config.toml").is_file() and (out / "timing.md").read_text().startswith("| stage")


def test_max_frames(tmp_path):
    cfg = _cfg({"a": [("_tag", {})]}, "a", max_frames=3)
    assert Pipeline(cfg).run(ToySource(10)).frames == 3


def test_enhance_stage_smooths_to_uint8():
    from stereoslam.imgproc.gaussian import gaussian_blur
    from stereoslam.pipeline.record import FrameRecord

    pair = next(iter(ToySource(1)))
    rec = make_stage("enhance", {"sigma": 0.7}).process(FrameRecord.from_pair(pair))
    want = np.clip(np.rint(gaussian_blur(pair.left, 0.7)), 0, 255).astype(np.uint8)
    assert rec["left"].dtype == np.uint8
    np.testing.assert_array_equal(rec["left"], want)
    assert not np.array_equal(rec["left"], pair.left)  # it did smooth
    with pytest.raises(ConfigError, match="enhance.sigma must be > 0"):
        make_stage("enhance", {"sigma": 0})

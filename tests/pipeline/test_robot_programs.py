"""The robocup and landmarks programs run inside the pipeline, and can be switched to mid-run."""

from __future__ import annotations

import json

import pytest

from stereoslam.errors import ConfigError
from stereoslam.pipeline.config import PipelineConfig
from stereoslam.pipeline.programs import PROGRAMS, Program, ProgramSwitcher
from stereoslam.pipeline.runner import Pipeline
from stereoslam.pipeline.stage import make_stage
from stereoslam.types import StereoPair


class FieldSource:
    """A few rendered RoboCup field views, the ball moving away from the camera."""

    name = "field"

    def __init__(self, n=4):
        from stereoslam.sim.robocup_field import render_field

        self.scenes = [render_field(ball_xy=(1.0 + 0.5 * i, 0.0), supersample=1, seed=i) for i in range(n)]
        self.rig = self.scenes[0].rig

    def __len__(self):
        return len(self.scenes)

    def __iter__(self):
        for i, s in enumerate(self.scenes):
            yield StereoPair(s.left, s.right, 0.1 * i, s.rig, None, i)


def test_robocup_programs_in_pipeline(tmp_path):
    src = FieldSource()
    stereo = Program("stereo", "", (("robocup", {"program": "stereo-transitions"}),))
    programs = {"robocup": PROGRAMS["robocup"], "stereo": stereo}
    sw = ProgramSwitcher("robocup", list(programs))
    dets = []

    def on_frame(rec):
        dets.append(rec["detections"])
        if rec.index == 1:
            sw.request("stereo")

    summary = Pipeline(PipelineConfig(program="robocup", programs=programs)).run(src, tmp_path, on_frame=on_frame,
                                                                                switcher=sw)
    assert summary.frames == 4
    for d, s in zip(dets[:2], src.scenes[:2], strict=True):
        u, v = d["ball"]["centre_uv"]
        assert abs(u - s.ball_uv[0]) <= 2.0 and abs(v - s.ball_uv[1]) <= 2.0
        assert isinstance(d["lines"], list)  # line accuracy itself is tested in tests/robocup
    for d, s in zip(dets[2:], src.scenes[2:], strict=True):
        assert d["ball_depth_m"] == pytest.approx(s.ball_cam[2], rel=0.05)
    lines = (tmp_path / "detections.jsonl").read_text().splitlines()
    assert [json.loads(x)["program"] for x in lines] == ["robocup", "robocup", "stereo", "stereo"]


def test_robocup_stage_rejects_unknown_program():
    with pytest.raises(ConfigError, match="robocup.program must be 'ball-lines' or 'stereo-transitions'"):
        make_stage("robocup", {"program": "harris3"})


def test_landmarks_program_finds_and_ranges_a_landmark(tmp_path):
    from stereoslam.camera.model import StereoRig
    from stereoslam.sim.landmark_scene import detection_scene

    view = detection_scene(2.0, 10.0, landmark_id=5, seed=3)
    cam = view.camera
    w, h = cam.size
    rig = StereoRig.from_rectified(cam.focal_px, (w - 1) / 2, (h - 1) / 2, 0.1, (w, h))

    class One:
        name = "one"

        def __init__(self):
            self.rig = rig

        def __len__(self):
            return 1

        def __iter__(self):
            yield StereoPair(view.image, view.image, 0.0, rig, None, 0)

    got = []
    Pipeline(PipelineConfig(program="landmarks", programs={"landmarks": PROGRAMS["landmarks"]})).run(
        One(), tmp_path, on_frame=lambda r: got.append(r["detections"]))
    (lm,) = got[0]["landmarks"]
    assert lm["id"] == 5
    true_z = view.visible[5]["centre_cam"][2]
    assert lm["depth_m"] == pytest.approx(true_z, rel=0.03)

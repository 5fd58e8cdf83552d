"""Robot-vision stages: RoboCup colour programs (ChipVision2) and self-similar landmarks
("Real-Time 3D Environment Perception: An Application for Small Humanoid Robots").

Both put their results in the record's ``detections`` and append them, one JSON object per frame,
to ``detections.jsonl`` in the run folder (flushed every frame)."""

from __future__ import annotations

from dataclasses import dataclass

from stereoslam.errors import ConfigError
from stereoslam.io.jsonfile import dumps_json
from stereoslam.pipeline.record import FrameRecord
from stereoslam.pipeline.stage import LineFile, Stage, register_stage


class _JsonLines(Stage):
    """Shared: append ``rec["detections"]`` to ``detections.jsonl``."""

    def __init__(self, params=None):
        super().__init__(params)
        self._jsonl = LineFile("a")  # both robot stages may write to the one file

    def _append(self, rec: FrameRecord) -> None:
        path = self.out_path("detections.jsonl")
        if path is None:
            return
        self._jsonl.write(path, dumps_json({"frame": rec.index, "t": rec.timestamp, "program": rec.program,
                                            **rec["detections"]}, indent=None) + "\n")

    def finish(self) -> dict:
        self._jsonl.close()
        return {}


@register_stage
class RoboCupStage(_JsonLines):
    """A ChipVision2 program on the (RGB) frame: ``ball-lines`` (left image) or
    ``stereo-transitions`` (both images, ball distance with a rectified rig)."""

    name = "robocup"
    requires = ("left", "right")
    provides = ("detections",)

    @dataclass(frozen=True)
    class Params:
        program: str = "ball-lines"
        colour_table: str | None = None

        def __post_init__(self):
            if self.program not in ("ball-lines", "stereo-transitions"):
                raise ConfigError(
                    f"robocup.program must be 'ball-lines' or 'stereo-transitions'; got {self.program!r}"
                )

    def start(self, ctx):
        super().start(ctx)
        from stereoslam.robocup.colour_table import load_colour_table
        from stereoslam.robocup.programs import RoboCupConfig

        table = None if self.params.colour_table is None else load_colour_table(self.params.colour_table)
        self.config = RoboCupConfig() if table is None else RoboCupConfig(table=table)

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.robocup.programs import ball_lines, stereo_transitions

        if self.params.program == "ball-lines":
            res = ball_lines(rec["left"], self.config)
            rec["detections"] = {"ball": res.ball.to_dict(), "lines": res.lines.to_list()}
        else:
            rig = rec.rig
            kw = ({"focal_px": rig.f, "baseline_m": rig.baseline, "doffs_px": rig.doffs}
                  if rig is not None and rig.rectified else {})
            res = stereo_transitions(rec["left"], rec["right"], self.config, **kw)
            rec["detections"] = {"ball": res.ball.to_dict(), "ball_disparity": res.ball_disparity,
                                 "ball_depth_m": res.ball_depth_m, "transitions": len(res.matches)}
        self._append(rec)
        return rec


@register_stage
class LandmarksStage(_JsonLines):
    """Scharstein-Briggs self-similar landmarks: detection, bar-code IDs, range from the stripe
    length, and the robot's (x, y, theta) when a landmark map is given."""

    name = "landmarks"
    requires = ("left",)
    provides = ("detections",)

    @dataclass(frozen=True)
    class Params:
        map: str | None = None

    def start(self, ctx):
        super().start(ctx)
        from stereoslam.landmarks.localise import load_landmark_map

        self.landmark_map = None if self.params.map is None else load_landmark_map(self.params.map)

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.landmarks.detect import detect_landmarks

        rig = rec.rig
        kw = {"focal_px": rig.f, "principal_point": (rig.cx, rig.cy)} if rig is not None and rig.rectified else {}
        found = detect_landmarks(rec.gray("left"), **kw)
        det = {"landmarks": [d.to_dict() for d in found]}
        if self.landmark_map is not None and sum(d.landmark_id in self.landmark_map for d in found) >= 2:
            from stereoslam.landmarks.localise import localise

            pose = localise(found, self.landmark_map)
            det["pose"] = pose.to_dict()
        rec["detections"] = det
        self._append(rec)
        return rec

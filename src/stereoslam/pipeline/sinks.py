"""Sinks: stages that write what the record holds, frame by frame, so that an interrupted run
leaves every file valid up to the last finished frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_float
from stereoslam.errors import ConfigError
from stereoslam.pipeline.record import FrameRecord
from stereoslam.pipeline.stage import LineFile, Stage, register_stage


def _every(params_every: int, name: str):
    if params_every < 1:
        raise ConfigError(f"{name}.every must be >= 1; got {params_every}")


@register_stage
class WriteDisparity(Stage):
    """``disparity/NNNNNN.pfm`` (Middlebury PFM) and a colour PNG beside it.

    Options: ``every`` (write every n-th frame), ``pfm``, ``png``, and the PNG's colour-map limits
    ``vmin`` / ``vmax`` in pixels (``vmax`` None: the 99th percentile of the frame). These are
    colour limits only, not the searched disparity range.
    """

    name = "write_disparity"
    requires = ("disparity",)
    sink = True

    @dataclass(frozen=True)
    class Params:
        every: int = 1
        pfm: bool = True
        png: bool = True
        vmin: float = 0
        vmax: float | None = None

        def __post_init__(self):
            _every(self.every, "write_disparity")
            check_float("write_disparity.vmin", self.vmin)
            if self.vmax is not None:
                check_float("write_disparity.vmax", self.vmax, self.vmin, lo_open=True)

    def process(self, rec: FrameRecord) -> FrameRecord:
        if not self.writes(rec, self.params.every):
            return rec
        from stereoslam.io.colormap import write_disparity_png
        from stereoslam.io.pfm import write_disparity

        if self.params.pfm:
            write_disparity(self.out_path("disparity", f"{rec.index:06d}.pfm"), rec["disparity"])
        if self.params.png:
            write_disparity_png(self.out_path("disparity", f"{rec.index:06d}.png"), rec["disparity"],
                                vmin=self.params.vmin, vmax=self.params.vmax)
        return rec


@register_stage
class WriteImages(Stage):
    """``images/NNNNNN_left.png`` and ``_right.png`` (rectified, where a rectify stage ran)."""

    name = "write_images"
    requires = ("left", "right")
    sink = True

    @dataclass(frozen=True)
    class Params:
        every: int = 1

        def __post_init__(self):
            _every(self.every, "write_images")

    def process(self, rec: FrameRecord) -> FrameRecord:
        if not self.writes(rec, self.params.every):
            return rec
        from stereoslam.io.images import write_image

        write_image(self.out_path("images", f"{rec.index:06d}_left.png"), rec["left"])
        write_image(self.out_path("images", f"{rec.index:06d}_right.png"), rec["right"])
        return rec


@register_stage
class WriteFeatures(Stage):
    """One CSV of features for the whole run (``features.csv``: frame, u, v, d, X, Y, Z, score),
    appended and flushed every frame."""

    name = "write_features"
    requires = ("observations",)
    sink = True

    @dataclass(frozen=True)
    class Params:
        filename: str = "features.csv"

    def __init__(self, params=None):
        super().__init__(params)
        self._csv = LineFile("w", header="frame,timestamp,u,v,d,X,Y,Z\n")

    def process(self, rec: FrameRecord) -> FrameRecord:
        path = self.out_path(self.params.filename)
        if path is None:
            return rec
        obs = rec["observations"]
        pts = rec.get("points")
        if pts is None or len(pts) != len(obs):
            pts = np.full((len(obs), 3), np.nan)
        self._csv.write(path, "".join(
            f"{rec.index},{rec.timestamp:.6f},{u:.3f},{v:.3f},{d:.4f},{X:.5f},{Y:.5f},{Z:.5f}\n"
            for (u, v, d), (X, Y, Z) in zip(obs, pts, strict=True)
        ))
        return rec

    def finish(self) -> dict:
        self._csv.close()
        return {}


@register_stage
class WriteTrajectory(Stage):
    """``trajectory.tum`` (estimated ``T_world_cam``) and, where the source has it,
    ``groundtruth.tum``; one flushed line per frame."""

    name = "write_trajectory"
    requires = ("T_world_cam",)
    sink = True

    @dataclass(frozen=True)
    class Params:
        filename: str = "trajectory.tum"

    def __init__(self, params=None):
        super().__init__(params)
        self._est = self._gt = None

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.io.tum import TumWriter

        if self.out_path(self.params.filename) is None:
            return rec
        if self._est is None:
            self._est = TumWriter(self.out_path(self.params.filename))
        self._est.write(rec.timestamp, rec["T_world_cam"])
        gt = rec.gt
        if gt is not None and gt.T_world_cam is not None:
            if self._gt is None:
                self._gt = TumWriter(self.out_path("groundtruth.tum"))
            self._gt.write(rec.timestamp, gt.T_world_cam)
        return rec

    def finish(self) -> dict:
        for w in (self._est, self._gt):
            if w is not None:
                w.close()
        return {"poses_written": 0 if self._est is None else self._est.count}


@register_stage
class WriteCloud(Stage):
    """``cloud.ply``: the record's points, moved into the world frame when a pose is known,
    appended every ``every`` frames; valid after each append."""

    name = "write_cloud"
    requires = ("points",)
    sink = True

    @dataclass(frozen=True)
    class Params:
        filename: str = "cloud.ply"
        every: int = 1
        max_points_per_frame: int = 20000

        def __post_init__(self):
            _every(self.every, "write_cloud")

    def __init__(self, params=None):
        super().__init__(params)
        self._w = None
        self._rng = np.random.default_rng(0)

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.io.ply import PlyWriter

        if not self.writes(rec, self.params.every):
            return rec
        path = self.out_path(self.params.filename)
        pts = np.asarray(rec["points"], dtype=np.float64).reshape(-1, 3)
        col = rec.get("point_colors")
        if self._w is None:
            self._w = PlyWriter(path, with_rgb=col is not None)
        if len(pts) > self.params.max_points_per_frame:
            sel = self._rng.choice(len(pts), self.params.max_points_per_frame, replace=False)
            pts = pts[sel]
            col = None if col is None else col[sel]
        T = rec.get("T_world_cam")
        if T is not None:
            pts = pts @ T[:3, :3].T + T[:3, 3]
        if self._w.with_rgb and col is None:
            col = np.full((len(pts), 3), 200, np.uint8)
        self._w.append(pts, col if self._w.with_rgb else None)
        return rec

    def finish(self) -> dict:
        if self._w is not None:
            self._w.close()
            return {"cloud_points": self._w.count}
        return {}


@register_stage
class RerunSink(Stage):
    """A Rerun recording (``recording.rrd``) with images, disparity, points and trajectory
    (extra ``viz``)."""

    name = "rerun"
    requires = ("left",)
    sink = True

    @dataclass(frozen=True)
    class Params:
        filename: str = "recording.rrd"

    def start(self, ctx):
        super().start(ctx)
        from stereoslam.errors import require_extra

        self._rr = require_extra("rerun", "viz")
        self._rr.init("stereoslam", spawn=False)
        path = self.out_path(self.params.filename)
        if path is not None:
            self._rr.save(str(path))
        self._path = []

    def process(self, rec: FrameRecord) -> FrameRecord:
        rr = self._rr
        rr.set_time("frame", sequence=rec.index)
        rr.log("camera/left", rr.Image(rec["left"]))
        if rec.has("disparity"):
            d = np.nan_to_num(rec["disparity"], nan=0.0)
            rr.log("camera/disparity", rr.DepthImage(d))
        if rec.has("points"):
            rr.log("world/points", rr.Points3D(rec["points"], colors=rec.get("point_colors")))
        if rec.has("T_world_cam"):
            self._path.append(rec["T_world_cam"][:3, 3].copy())
            rr.log("world/trajectory", rr.LineStrips3D([np.asarray(self._path)]))
        return rec

"""Sinks: stages that write what the record holds, frame by frame, so that an interrupted run
leaves every file valid up to the last finished frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_bool, check_float
from stereoslam.errors import ConfigError
from stereoslam.pipeline.record import FrameRecord
from stereoslam.pipeline.stage import LineFile, Stage, register_stage


def _every(params_every: int, name: str):
    if params_every < 1:
        raise ConfigError(f"{name}.every must be >= 1; got {params_every}")


@register_stage
class WriteDisparity(Stage):
    """``disparity/NNNNNN.pfm`` (Middlebury PFM) and a colour PNG beside it.

    Options: ``every`` (write every n-th frame), ``pfm``, ``png``, the PNG's colour-map limits
    ``vmin`` / ``vmax`` in pixels (``vmax`` None: the 99th percentile of the frame; colour limits
    only, not the searched disparity range), and ``colorbar`` (the PNG's colour bar in pixels,
    with its ticks and the black mark of invalid pixels, below the map).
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
        colorbar: bool = True

        def __post_init__(self):
            _every(self.every, "write_disparity")
            check_bool("write_disparity.colorbar", self.colorbar)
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
                                vmin=self.params.vmin, vmax=self.params.vmax, colorbar=self.params.colorbar)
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


def _observation_points(rec: FrameRecord, n: int) -> np.ndarray:
    """``(n, 3)``: the record's point of each of its ``n`` observations, NaN where it has none.

    The triangulate stage keeps only the points it could triangulate and names their
    observations in ``point_index``; points without an index are taken to be one per observation.
    """
    out = np.full((n, 3), np.nan)
    pts = rec.get("points")
    if pts is None:
        return out
    pts = np.asarray(pts).reshape(-1, 3)
    rows = rec.get("point_index")
    if rows is None:
        rows = np.arange(n) if len(pts) == n else None
    if rows is None:
        return out
    rows = np.asarray(rows, np.intp).reshape(-1)
    if len(rows) == len(pts) and (not len(rows) or (rows.min() >= 0 and rows.max() < n)):
        out[rows] = pts
    return out


@register_stage
class WriteFeatures(Stage):
    """One CSV of features for the whole run (``features.csv``: frame, timestamp, u, v, d, X, Y, Z),
    appended and flushed every frame. ``X, Y, Z`` are the observation's triangulated point (left
    camera frame, metres), ``nan`` where the record has none for it."""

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
        pts = _observation_points(rec, len(obs))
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


#: Timestamps from this many seconds on are Unix times (after September 2001: bags, EuRoC) and go
#: on Rerun's ``time`` timeline as dates; smaller ones are times since the start of a sequence.
UNIX_TIME_MIN_S = 1e9


@register_stage
class RerunSink(Stage):
    """A Rerun recording (``recording.rrd``; extra ``viz``, rerun-sdk >= 0.23).

    Entities: ``world/camera`` moves with ``T_world_cam`` where the record has a pose;
    ``world/camera/left`` is the left camera's pinhole from the rig (OpenCV axes: x right, y
    down, z forward), with the left image (``.../image``) and, on a rectified rig, the depth in
    metres (``.../depth``, ``Z = f B / (d + doffs)``, 0 where invalid), which the viewer
    back-projects into 3-D; ``disparity`` is the disparity in pixels as a depth image with the
    colour map and its range ``[vmin, vmax]`` (0 where invalid); ``world/camera/points`` the
    record's points (camera frame); ``world/trajectory`` the camera path. Timelines: ``frame``
    (the index) and ``time`` (the pair's timestamp in seconds: a date for Unix times, see
    :data:`UNIX_TIME_MIN_S`, else a duration since the start).

    Options: ``filename``; ``vmin`` / ``vmax``, the disparity colour range in pixels (``vmax``
    None: the first frame's largest valid disparity, kept for the run so that colours mean the
    same disparity in every frame).
    """

    name = "rerun"
    requires = ("left",)
    sink = True

    @dataclass(frozen=True)
    class Params:
        filename: str = "recording.rrd"
        vmin: float = 0
        vmax: float | None = None

        def __post_init__(self):
            check_float("rerun.vmin", self.vmin)
            if self.vmax is not None:
                check_float("rerun.vmax", self.vmax, self.vmin, lo_open=True)

    def start(self, ctx):
        super().start(ctx)
        from stereoslam.errors import require_extra

        self._rr = require_extra("rerun", "viz")
        self._rr.init("stereoslam", spawn=False)
        path = self.out_path(self.params.filename)
        if path is not None:
            self._rr.save(str(path))
        self._path = []
        self._rig = None
        self._vmax = self.params.vmax

    def process(self, rec: FrameRecord) -> FrameRecord:
        rr = self._rr
        rr.set_time("frame", sequence=rec.index)
        t = float(rec.timestamp)
        rr.set_time("time", **({"timestamp": t} if t >= UNIX_TIME_MIN_S else {"duration": t}))
        rig = rec.rig
        if rig is not None and rig is not self._rig:
            cam = rig.left
            rr.log("world/camera/left", rr.Pinhole(image_from_camera=cam.K, resolution=[cam.width, cam.height],
                                                   camera_xyz=rr.ViewCoordinates.RDF), static=True)
            self._rig = rig
        if rec.has("T_world_cam"):
            T = np.asarray(rec["T_world_cam"], np.float64)
            rr.log("world/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
            self._path.append(T[:3, 3].copy())
            rr.log("world/trajectory", rr.LineStrips3D([np.asarray(self._path)]))
        rr.log("world/camera/left/image", rr.Image(rec["left"]))
        if rec.has("disparity"):
            d = np.asarray(rec["disparity"], np.float32)
            if self._vmax is None:
                valid = d[np.isfinite(d)]
                self._vmax = max(float(valid.max()) if valid.size else 0.0, self.params.vmin + 1.0)
            rr.log("disparity", rr.DepthImage(np.nan_to_num(d, nan=0.0, posinf=0.0, neginf=0.0), colormap="turbo",
                                              depth_range=(float(self.params.vmin), float(self._vmax))))
            if rig is not None and rig.rectified:
                z = np.nan_to_num(rig.depth_from_disparity(d), nan=0.0).astype(np.float32)
                rr.log("world/camera/left/depth", rr.DepthImage(z, meter=1.0))
        if rec.has("points"):
            rr.log("world/camera/points", rr.Points3D(rec["points"], colors=rec.get("point_colors")))
        return rec

    def finish(self) -> dict:
        # flush and close the file now: a recording left to the interpreter's exit, or replaced by
        # the next run's, can hang the process
        self._rr.disconnect()
        return {}

"""SLAM stages: FastSLAM on stereo corner observations (seed 000) and semi-dense direct VO/SLAM
(seed 004). Both keep their state across frames (and across program switches)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import ConfigError, InputError
from stereoslam.pipeline.record import FrameRecord
from stereoslam.pipeline.stage import Stage, register_stage


def _source_odometry(ctx):
    """``(t, v, omega)`` arrays from the source (the simulator's wheel odometry), or None."""
    src = None if ctx is None else ctx.extras.get("source")
    odo = getattr(src, "odometry", None)
    if odo is None:
        return None
    return np.asarray(odo.t, float), np.asarray(odo.v, float), np.asarray(odo.omega, float)


@register_stage
class FastSLAMStage(Stage):
    """FastSLAM 1.0/2.0 over the frame's ``(u, v, d)`` observations, moved by the source's wheel
    odometry (or standing still where the source has none). The pose emitted is
    ``T_world_cam`` of the weighted-mean particle."""

    name = "fastslam"
    requires = ("observations", "rig")
    provides = ("T_world_cam",)

    @dataclass(frozen=True)
    class Params:
        particles: int = 10
        version: int = 2
        association: str = "ml"
        pixel_sigma: float = 0.5
        use_descriptors: bool = True
        seed: int = 0

        def __post_init__(self):
            if self.particles < 1:
                raise ConfigError(f"fastslam.particles must be >= 1; got {self.particles}")
            if self.association not in ("ml",):
                raise ConfigError(
                    "fastslam.association must be 'ml' in a pipeline (image features carry no landmark ids); "
                    f"got {self.association!r}"
                )

    def __init__(self, params=None):
        super().__init__(params)
        self.slam = None
        self._odo = None
        self._last_t = None
        self.T_base_cam = None

    def start(self, ctx):
        super().start(ctx)
        self._odo = _source_odometry(ctx)
        src = ctx.extras.get("source")
        self.T_base_cam = getattr(src, "T_base_cam", None)
        self._T_world_base0 = getattr(src, "T_world_base0", None)

    def _odometry_at(self, t: float):
        if self._odo is None or self._last_t is None:
            return 0.0, 0.0, 0.0 if self._last_t is None else t - self._last_t
        ts, v, w = self._odo
        k = int(np.clip(np.searchsorted(ts, t - 1e-9), 0, len(ts) - 1))
        return float(v[k]), float(w[k]), t - self._last_t

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.slam.fastslam import FastSLAM, FastSLAMConfig

        p = self.params
        if self.slam is None:
            if not rec.rig.rectified:
                raise InputError("fastslam needs a rectified rig; put a 'rectify' stage before it")
            cfg = FastSLAMConfig(n_particles=p.particles, version=p.version, association=p.association,
                                 pixel_sigma=p.pixel_sigma, seed=p.seed,
                                 descriptor_max_distance=12 if p.use_descriptors else None)
            self.slam = FastSLAM(rec.rig, cfg, T_base_cam=self.T_base_cam, T_world_base0=self._T_world_base0)
        v, w, dt = self._odometry_at(rec.timestamp)
        obs = np.asarray(rec["observations"], dtype=np.float64).reshape(-1, 3)
        desc = None
        feats = rec.get("consistent")
        if p.use_descriptors and feats is not None and feats.descriptor is not None and len(feats) == len(obs):
            desc = feats.descriptor.view(np.uint8).reshape(-1, 8)
        self.slam.step(obs, descriptors=desc, v=v, omega=w, dt=max(dt, 0.0))
        self._last_t = rec.timestamp
        rec["T_world_cam"] = self.slam.mean_pose() @ self.slam.T_base_cam
        return rec

    def finish(self) -> dict:
        if self.slam is None:
            return {}
        self.result_map = self.slam.best_map()
        return {"landmarks": len(self.result_map), "updates_per_s": round(self.slam.updates_per_s(), 1)
                if hasattr(self.slam, "updates_per_s") else None}


@register_stage
class VOStage(Stage):
    """Semi-dense direct stereo VO (``slam = true``: with the keyframe pose graph and loop
    closure). Emits each frame's ``T_world_cam`` as tracked; the final, graph-corrected
    trajectory and the semi-dense cloud are written at the end (``vo_final.tum``, ``vo_cloud.ply``)."""

    name = "vo"
    requires = ("left", "right", "rig")
    provides = ("T_world_cam",)

    @dataclass(frozen=True)
    class Params:
        slam: bool = False
        stereo_init: str = "line"

        def __post_init__(self):
            if self.stereo_init not in ("line", "sgm", "sad", "gt"):
                raise ConfigError(f"vo.stereo_init must be one of line, sgm, sad, gt; got {self.stereo_init!r}")

    def __init__(self, params=None):
        super().__init__(params)
        self.system = None

    def process(self, rec: FrameRecord) -> FrameRecord:
        from dataclasses import replace

        from stereoslam.slam.direct.config import VOConfig
        from stereoslam.slam.direct.system import DirectStereoSLAM
        from stereoslam.types import StereoPair

        if self.system is None:
            cfg = replace(VOConfig(), slam=self.params.slam, stereo_init=self.params.stereo_init)
            gt = rec.gt
            T0 = None if gt is None else gt.T_world_cam
            self.system = DirectStereoSLAM(rec.rig, cfg, T_world_cam0=T0)
        pair = StereoPair(rec.gray("left"), rec.gray("right"), rec.timestamp, rec.rig, rec.gt, rec.index)
        out = self.system.process(pair)
        if out.T_world_cam is not None:
            rec["T_world_cam"] = out.T_world_cam
        rec.values["vo_tracked"] = out.tracked
        return rec

    def finish(self) -> dict:
        if self.system is None:
            return {}
        summary = {"keyframes": len(self.system.keyframes)}
        path = self.out_path("vo_final.tum")
        if path is not None:
            from stereoslam.io.ply import write_ply
            from stereoslam.io.tum import write_tum

            t, T, ok = self.system.trajectory()
            if ok.any():
                write_tum(path, t[ok], T[ok])
            xyz, rgb = self.system.point_cloud()
            if len(xyz):
                write_ply(self.out_path("vo_cloud.ply"), xyz, rgb)
            summary["tracked"] = int(ok.sum())
            summary["cloud_points"] = len(xyz)
        return summary

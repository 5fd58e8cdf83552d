"""SLAM stages: FastSLAM on stereo corner observations (Kalomiros and Lygouras) and semi-dense direct
VO/SLAM (Boikos and Bouganis, "Semi-Dense SLAM on an FPGA SoC"). Both keep their state across frames
(and across program switches)."""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from stereoslam.errors import ConfigError, InputError
from stereoslam.pipeline.record import FrameRecord
from stereoslam.pipeline.stage import Stage, register_stage


@register_stage
class FastSLAMStage(Stage):
    """FastSLAM 1.0/2.0 over the frame's ``(u, v, d)`` observations, moved by wheel odometry: the
    file ``odometry`` (CSV ``t,v,omega``) where given, else the frames' own (``gt.extra["odometry"]``:
    the simulator and the KITTI/EuRoC folders it exports). Without either the stage refuses to
    run, unless ``assume_static = true`` says that the robot stands still (it warns, and the run
    summary's ``motion`` says so). The pose emitted is ``T_world_cam`` of the weighted-mean
    particle."""

    name = "fastslam"
    stateful = True  # a resumed run feeds it the committed frames again (the filter's state)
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
        odometry: str = ""
        assume_static: bool = False

        def __post_init__(self):
            if self.odometry and self.assume_static:
                raise ConfigError("fastslam.odometry and fastslam.assume_static exclude each other")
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
        self._motion = None  # where the motion input came from, for the summary
        self._last_t = None
        self.T_base_cam = None
        self._t: list[float] = []
        self._mean: list[np.ndarray] = []
        self._n_eff: list[float] = []
        self._slots: list[int] = []
        self._refs: list[int] = []
        self._elapsed = 0.0
        self.result = None

    def start(self, ctx):
        super().start(ctx)
        if self.params.odometry:
            from stereoslam.io.odometry import read_odometry

            self._odo = read_odometry(self.params.odometry)
        self.T_base_cam = getattr(ctx.source, "T_base_cam", None)

    def _odometry_at(self, rec: FrameRecord):
        """``(v, omega, dt)`` driving the robot from the previous frame to ``rec``."""
        extra = rec.gt.extra if rec.gt is not None else {}
        if self._odo is not None:
            from stereoslam.io.odometry import odometry_for_frames

            times = [rec.timestamp] if self._last_t is None else [self._last_t, rec.timestamp]
            v, w = (float(a[-1]) for a in odometry_for_frames(self._odo, np.asarray(times)))
            self._motion = "odometry file"
        elif "odometry" in extra:
            v, w = (float(a) for a in extra["odometry"])
            self._motion = "the frames' wheel odometry"
        elif self.params.assume_static:  # stand still, with the motion noise of the interval
            if self._motion is None:
                warnings.warn("fastslam: no wheel odometry; assuming a static robot (fastslam.assume_static)",
                              stacklevel=2)
            v, w = 0.0, 0.0
            self._motion = "static robot assumed"
        else:
            name = getattr(self.ctx.source, "name", None) or "the source"
            raise InputError(
                f"frame {rec.index} of {name} carries no wheel odometry; FastSLAM needs motion input: "
                "give --set fastslam.odometry=FILE (CSV t,v,omega), or --set fastslam.assume_static=true "
                "to assume a static robot"
            )
        if self._last_t is None:  # first frame: no motion yet
            return 0.0, 0.0, 0.0
        return v, w, rec.timestamp - self._last_t

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.slam.fastslam.filter import FastSLAM, FastSLAMConfig

        p = self.params
        if self.slam is None:
            if not rec.rig.rectified:
                raise InputError("fastslam needs a rectified rig; put a 'rectify' stage before it")
            cfg = FastSLAMConfig(n_particles=p.particles, version=p.version, association=p.association,
                                 pixel_sigma=p.pixel_sigma, seed=p.seed,
                                 descriptor_max_distance=12 if p.use_descriptors else None)
            # The map frame is the start pose: the true one where the source knows it (simulator),
            # so that map and path are drawn in room coordinates as in Kalomiros and Lygouras's Fig. 5.
            gt = rec.gt
            T0 = None if gt is None else gt.extra.get("T_world_base")
            self.slam = FastSLAM(rec.rig, cfg, T_base_cam=self.T_base_cam, T_world_base0=T0)
        v, w, dt = self._odometry_at(rec)
        obs = np.asarray(rec["observations"], dtype=np.float64).reshape(-1, 3)
        desc = None
        feats = rec.get("consistent")
        if p.use_descriptors and feats is not None and feats.descriptor is not None and len(feats) == len(obs):
            desc = feats.descriptor.view(np.uint8).reshape(-1, 8)
        t0 = time.perf_counter()
        self.slam.step(obs, descriptors=desc, v=v, omega=w, dt=max(dt, 0.0))
        self._elapsed += time.perf_counter() - t0
        self._last_t = rec.timestamp
        mean = self.slam.mean_pose()
        self._t.append(rec.timestamp)
        self._mean.append(mean)
        self._n_eff.append(self.slam.last_n_eff)
        self._slots.append(self.slam.slots_in_use())
        self._refs.append(self.slam.landmark_references())
        rec["T_world_cam"] = mean @ self.slam.T_base_cam
        return rec

    def finish(self) -> dict:
        """Build :attr:`result` (a :class:`~stereoslam.slam.fastslam.filter.FastSLAMResult`) and write the
        map (``map.csv``, ``map.ply``) and the best particle's path (``fastslam_best.tum``)."""
        if self.slam is None:
            return {}
        from stereoslam.slam.fastslam.filter import FastSLAMResult

        slam, Tbc = self.slam, self.slam.T_base_cam
        mean = np.asarray(self._mean)
        best = slam.best_trajectory() if slam.config.keep_history else mean.copy()
        self.result = FastSLAMResult(
            t=np.asarray(self._t), T_world_base_mean=mean, T_world_base_best=best,
            T_world_cam_mean=mean @ Tbc, T_world_cam_best=best @ Tbc, landmarks=slam.best_map(),
            n_eff=np.asarray(self._n_eff), slots_in_use=np.asarray(self._slots, dtype=np.int64),
            landmark_refs=np.asarray(self._refs, dtype=np.int64), n_updates=slam.n_updates,
            n_resamples=slam.n_resamples, elapsed_s=self._elapsed, config=slam.config,
        )
        if self.out_path("map.csv") is not None:
            from stereoslam.io.landmark_map import write_map_csv
            from stereoslam.io.ply import write_ply
            from stereoslam.io.tum import write_tum

            write_map_csv(self.out_path("map.csv"), self.result.landmarks)
            write_ply(self.out_path("map.ply"), self.result.landmarks.xyz)
            write_tum(self.out_path("fastslam_best.tum"), self.result.t, self.result.T_world_cam_best)
        return {"landmarks": len(self.result.landmarks), "resamples": slam.n_resamples,
                "updates_per_s": round(self.result.updates_per_s, 1), "motion": self._motion}


@register_stage
class VOStage(Stage):
    """Semi-dense direct stereo VO (``slam = true``: with the keyframe pose graph and loop
    closure; ``mono = true``: the monocular LSD-SLAM of :mod:`stereoslam.slam.direct.mono` on the
    left images, poses in an arbitrary scale). Emits each frame's ``T_world_cam`` as tracked,
    starting from the first ground-truth pose where the source has one. Writes the files of ``stereoslam vo``
    (:func:`~stereoslam.pipeline.runs.vo.write_vo_outputs`): ``config.json`` first, and at the
    end ``keyframes.tum``, ``cloud.ply``, ``timing.json`` and the final trajectory (graph-corrected
    with ``slam = true``, rescaled where the disparity offset became known late) over
    ``trajectory.tum`` (which ``write_trajectory`` streams)."""

    name = "vo"
    stateful = True  # a resumed run feeds it the committed frames again (the tracker's state)
    requires = ("left", "right", "rig")
    provides = ("T_world_cam",)

    @dataclass(frozen=True)
    class Params:
        slam: bool = False
        stereo_init: str = "line"
        mono: bool = False  # monocular LSD-SLAM on the left images (stereoslam.slam.direct.mono)

        def __post_init__(self):
            if not isinstance(self.mono, bool):
                raise ConfigError(f"vo.mono must be true or false; got {self.mono!r}")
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
            if self.params.mono:
                from stereoslam.slam.direct.mono import MonoConfig, MonoDirectSLAM

                cfg = MonoConfig(base=cfg)
                self.system = MonoDirectSLAM(rec.rig, cfg, T_world_cam0=T0)
            else:
                self.system = DirectStereoSLAM(rec.rig, cfg, T_world_cam0=T0)
            if self.ctx is not None and self.ctx.out_dir is not None:
                from dataclasses import asdict

                from stereoslam.io.jsonfile import write_json

                write_json(self.out_path("config.json"), asdict(cfg))
        pair = StereoPair(rec.gray("left"), rec.gray("right"), rec.timestamp, rec.rig, rec.gt, rec.index)
        out = self.system.process(pair)
        if out.T_world_cam is not None:
            rec["T_world_cam"] = out.T_world_cam
        rec.values["vo_tracked"] = out.tracked
        return rec

    def finish(self) -> dict:
        if self.system is None:
            return {}
        from stereoslam.pipeline.runs.vo import vo_result, write_vo_outputs

        res = vo_result(self.system)
        if self.ctx.out_dir is not None:
            write_vo_outputs(self.ctx.out_dir, res, self.system.cfg)
        return {"keyframes": res.n_keyframes, "tracked": int(res.tracked.sum()),
                "cloud_points": res.n_cloud_points}

"""Semi-dense direct stereo visual odometry and SLAM after LSD-SLAM, as
accelerated by Boikos and Bouganis (FPL 2016).

:class:`DirectStereoSLAM` processes rectified stereo pairs one at a time:

1. **Tracking** - the left image is aligned to the active keyframe by coarse-to-fine SE(3)
   Levenberg-Marquardt (:mod:`.tracker`) with the frame's affine brightness (gain, offset),
   started from a constant-velocity prediction; when that fails, or leaves a residual well
   above the last frame's, the last pose and half / twice the predicted motion are tried too
   and the best result kept. The pyramid is chosen from the image width (coarsest tracking
   level 40-80 px wide).
   Failure (good/all < 0.04 or good/(good+bad) < 0.5, or divergence) marks the frame lost;
   later frames are **relocalised** against the most recent keyframes (from the extrapolated
   pose and from each keyframe's own pose) until one aligns.
2. **Depth update** - the keyframe's inverse-depth hypotheses are refined by temporal stereo
   against the tracked frame (:mod:`.depth_filter`).
3. **Keyframe creation** - when LSD-SLAM's distance/usage score exceeds its threshold, the
   frame becomes a keyframe: the old depth is propagated into it and fused with static stereo
   from its right image at full resolution (metric scale, as Stereo LSD-SLAM). The static
   stereo of consecutive keyframes also self-calibrates the rig's disparity offset
   (:mod:`.disparity_offset`), which a slightly wrong calibration turns into a scale error.
4. **Graph optimisation** (SLAM mode) - keyframes form a gtsam pose graph (SE(3), or Sim(3));
   loop-closure constraints come from direct alignment (both directions, checked for
   consistency) against older keyframes found by proximity; the graph is re-optimised when a
   constraint is added.

Each frame's pose is stored relative to its keyframe, so pose-graph corrections move the whole
trajectory. Keyframes older than the last ``reloc_candidates`` are retired
(:meth:`~stereoslam.slam.direct.keyframe.Keyframe.retire`): their cloud points and, in SLAM mode,
their tracking data move to a temporary file, so memory does not grow with the keyframes.
Per-stage wall time is recorded for every frame (tracking, depth update, keyframe creation, graph
optimisation, other) as in Boikos and Bouganis's Tables II/III.

References
----------
.. [1] J. Engel, T. Schoeps and D. Cremers, "LSD-SLAM: Large-Scale Direct Monocular SLAM", ECCV
   2014: tracking, the keyframe score and the pose graph with loop closures.
.. [2] J. Engel, J. Stueckler and D. Cremers, "Large-Scale Direct SLAM with Stereo Cameras", IROS
   2015: metric scale from each keyframe's right image.
.. [3] K. Boikos and C.-S. Bouganis, "Semi-Dense SLAM on an FPGA SoC", FPL 2016: the accelerated
   system and the per-stage timing of its Tables II/III.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import ConfigError, InputError
from stereoslam.geometry.lie import se3_exp, se3_inverse, se3_log
from stereoslam.slam.direct import _kernels as K
from stereoslam.slam.direct import depth_filter as DF
from stereoslam.slam.direct.config import VOConfig
from stereoslam.slam.direct.disparity_offset import (
    MAX_PER_PAIR,
    DisparityOffsetEstimator,
    keyframe_correspondences,
)
from stereoslam.slam.direct.keyframe import DISP_SAMPLE, Frame, Keyframe, Spill, keyframe_score
from stereoslam.slam.direct.pose_graph import PoseGraph
from stereoslam.slam.direct.tracker import TrackResult, track

__all__ = ["STAGES", "DirectStereoSLAM", "FrameOutput", "VOResult", "run_vo"]

STAGES = ("tracking", "depth_update", "keyframe_creation", "graph_optimisation", "other")
MIN_KF_POINTS = 200
MIN_LEVEL_WIDTH = 16  # coarsest tracking level must be at least this wide (px)
#: step of the first frame's forward / backward start poses, as a fraction of the keyframe's mean
#: depth (:meth:`DirectStereoSLAM._forward_hypotheses`)
FORWARD_STEP = 0.05


@dataclass
class FrameOutput:
    """What :meth:`DirectStereoSLAM.process` returns for one frame."""

    index: int
    timestamp: float
    tracked: bool
    T_world_cam: np.ndarray | None
    new_keyframe: bool
    relocalised: bool
    timings_ms: dict
    track: TrackResult | None = None


@dataclass
class _Record:
    index: int
    timestamp: float
    tracked: bool
    kf_id: int = -1
    T_kf_frame: np.ndarray | None = None


def motion_scale(disp, doff_old: float, doff_new: float) -> float:
    """How much a motion tracked against depth of disparity offset ``doff_old`` shrinks when the
    offset is ``doff_new`` instead: the median of ``(d + doff_old) / (d + doff_new)`` over the
    measured disparities ``disp`` (px, before any offset) where both are positive; 1.0 when none.

    A keyframe's depth ``Z = f B / (d + c)`` changes by that ratio per point, and a motion
    aligned to its points by about their typical ratio.
    """
    d = np.asarray(disp, np.float64)
    ok = (d + doff_old > 0) & (d + doff_new > 0)
    if not ok.any():
        return 1.0
    return float(np.median((d[ok] + doff_old) / (d[ok] + doff_new)))


def _shift_idepth(kf: Keyframe, shift: float) -> None:
    """Move the valid inverse depths of a keyframe's selected pixels by ``shift`` (1/m; a change
    of the disparity offset over ``f B``), kept above 1e-6."""
    K.shift_idepth_list(kf.state, kf.sel[0], kf.sel[1], np.float32(shift))
    kf.invalidate_reference()


def _rot_angle_deg(R) -> float:
    c = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    return float(np.degrees(np.arccos(c)))


class VOSystemOutputs:
    """The outputs stereo and monocular direct VO share: per-frame timings, the trajectory, the
    cloud and the :class:`VOResult`.

    A subclass holds ``records`` (one ``_Record`` per frame), ``keyframes``, ``timings`` (stage ->
    list of ms), ``intr`` ``(fx, fy, cx, cy)`` and ``n_loop_closures``, and gives
    :attr:`_max_point_var`; it may override :meth:`_rigid` (a monocular map holds similarities)
    and :meth:`_before_result`.
    """

    def _rigid(self, T: np.ndarray) -> np.ndarray:
        """The pose reported for a keyframe or frame pose ``T`` (as it is, for a stereo map)."""
        return T

    def _before_result(self) -> None:
        """Work left to do before :meth:`result` (nothing for stereo)."""

    def _finish(self, out: FrameOutput, tm: dict, t_all: float) -> FrameOutput:
        """Close a frame's timings (seconds -> ms, the rest as ``other``) into ``out``."""
        total = time.perf_counter() - t_all
        tm["other"] = max(0.0, total - sum(tm[s] for s in STAGES if s != "other"))
        for s in STAGES:
            tm[s] *= 1e3
            self.timings[s].append(tm[s])
        out.timings_ms = tm
        return out

    def trajectory(self):
        """Final trajectory of every processed frame.

        Returns
        -------
        t : (N,) float64
        T_world_cam : (N, 4, 4) float64
            Rigid poses; NaN for frames that were not tracked.
        tracked : (N,) bool
        """
        n = len(self.records)
        t = np.array([r.timestamp for r in self.records], dtype=np.float64)
        T = np.full((n, 4, 4), np.nan)
        ok = np.zeros(n, bool)
        for i, r in enumerate(self.records):
            if r.tracked:
                T[i] = self._rigid(self.keyframes[r.kf_id].T_world_kf @ r.T_kf_frame)
                ok[i] = True
        return t, T, ok

    def point_cloud(self):
        """Semi-dense world points of all keyframes, at their current poses.

        Returns
        -------
        xyz : (M, 3) float64
            World points (metres for stereo, map units for monocular).
        rgb : (M, 3) uint8
        """
        n = sum(k.n_points(self._max_point_var) for k in self.keyframes)
        xyz, rgb = np.empty((n, 3)), np.empty((n, 3), np.uint8)
        i = 0
        for x, c in self._cloud_blocks():
            xyz[i:i + len(x)], rgb[i:i + len(x)] = x, c
            i += len(x)
        return xyz, rgb

    def _cloud_blocks(self):
        for k in self.keyframes:
            yield k.points_world(*self.intr, max_var=self._max_point_var)

    def write_cloud(self, path) -> int:
        """Stream :meth:`point_cloud` into a PLY file, one keyframe at a time (memory stays at
        one keyframe's points, however long the run).

        Parameters
        ----------
        path : str or Path
            The binary PLY written (``x y z`` float32 and ``red green blue``).

        Returns
        -------
        int
            Points written.
        """
        from stereoslam.io.ply import PlyWriter

        with PlyWriter(path, with_rgb=True) as w:
            for x, c in self._cloud_blocks():
                w.append(x, c)
            return w.count

    def result(self, gt_T_world_cam=None, cloud_path=None) -> VOResult:
        """What the system did so far, as :func:`run_vo` returns it.

        Parameters
        ----------
        gt_T_world_cam : (N, 4, 4) float64, optional
            The source's ground truth per frame (NaN rows where a frame has none).
        cloud_path : str or Path, optional
            Stream the cloud into this PLY (:meth:`write_cloud`) instead of holding it.

        Returns
        -------
        VOResult
        """
        self._before_result()
        t, T, ok = self.trajectory()
        if cloud_path is None:
            xyz, rgb = self.point_cloud()
            n_cloud = len(xyz)
        else:
            n_cloud = self.write_cloud(cloud_path)
            xyz, rgb = np.zeros((0, 3)), np.zeros((0, 3), np.uint8)
        return VOResult(
            t=t, T_world_cam=T, tracked=ok,
            timings={s: np.asarray(v, dtype=np.float64) for s, v in self.timings.items()},
            cloud_xyz=xyz, cloud_rgb=rgb, n_keyframes=len(self.keyframes),
            n_loop_closures=self.n_loop_closures,
            T_world_kf=np.array([self._rigid(k.T_world_kf) for k in self.keyframes]).reshape(-1, 4, 4),
            gt_T_world_cam=gt_T_world_cam, cloud_path=None if cloud_path is None else Path(cloud_path),
            n_cloud_points=n_cloud, disparity_offset=float(getattr(self, "_doff", 0.0)),
        )


class DirectStereoSLAM(VOSystemOutputs):
    """Stereo LSD-SLAM-style direct VO / SLAM.

    Parameters
    ----------
    rig : StereoRig
        Rectified rig of the input pairs.
    config : VOConfig
    T_world_cam0 : (4, 4) float64, optional
        World pose of the first tracked frame (identity by default).
    """

    def __init__(self, rig: StereoRig, config: VOConfig | None = None, T_world_cam0=None):
        if not isinstance(rig, StereoRig):
            raise InputError(f"rig must be a StereoRig; got {type(rig).__name__}")
        if not rig.rectified:
            raise InputError("direct stereo VO needs a rectified rig; rectify the images first")
        self.rig = rig
        cfg = config or VOConfig()
        if not isinstance(cfg, VOConfig):
            raise InputError(f"config must be a VOConfig; got {type(cfg).__name__}")
        w = rig.size[0]
        top = cfg.tracker.max_level
        # the coarsest tracking level: at least min_coarse_width (auto_levels) or
        # MIN_LEVEL_WIDTH pixels wide
        min_w = cfg.min_coarse_width if cfg.auto_levels else MIN_LEVEL_WIDTH
        while top > cfg.tracker.min_level and (w >> top) < min_w:
            top -= 1
        if top != cfg.tracker.max_level:
            cfg = replace(cfg, tracker=replace(cfg.tracker, max_level=top))
        self._n_levels = top + 1 if cfg.auto_levels else cfg.levels
        if cfg.stereo_init == "line" and cfg.depth.static_stereo == "line" and rig.doffs != 0:
            # the epipolar-line search projects into the right image with the LEFT intrinsics
            raise ConfigError(
                "static_stereo='line' needs equal principal points in the rectified pair; this rig has "
                f"doffs {rig.doffs:g} px: use static_stereo='rectified', or stereo_init='sgm' or 'sad'"
            )
        self.cfg = cfg
        self.intr = (rig.f, rig.f, rig.cx, rig.cy)
        self.T_world_cam0 = np.eye(4) if T_world_cam0 is None else np.array(T_world_cam0, dtype=np.float64)
        self.keyframes: list[Keyframe] = []
        self.kf: Keyframe | None = None
        self.records: list[_Record] = []
        self.timings: dict[str, list] = {s: [] for s in STAGES}
        self.graph = PoseGraph(sim3=self.cfg.sim3) if self.cfg.slam else None
        self.lost = False
        self.n_loop_closures = 0
        self._T_kf_last = np.eye(4)
        self._V = np.eye(4)  # T_prev_last: last inter-frame motion
        self._ab = (1.0, 0.0)  # last frame's gain and offset relative to the current keyframe
        self._last_residual = np.inf
        self._since_tracked = 0
        self._t_last = None  # timestamp of the last tracked frame
        self._dt_V = None  # time span of self._V (s), None when unknown
        self._motion_known = False  # whether self._V was measured (a frame tracked after another)
        self._spill = Spill()  # retired keyframes' cloud points and loop-closure data
        self._n_retired = 0
        self._doff = float(rig.doffs)  # disparity offset applied to static stereo (px)
        self._doff_est = None
        if cfg.calibrate_doffs and cfg.stereo_init in ("line", "sgm", "sad"):
            self._doff_est = DisparityOffsetEstimator(rig.f * rig.baseline)

    # ------------------------------------------------------------------ helpers
    def _steps(self, timestamp: float) -> float:
        """How many of the last inter-frame motions ``self._V`` fit between the last tracked
        frame and one at ``timestamp``: the ratio of the time gaps when the timestamps increase
        (a dropped or skipped frame is predicted at its real distance), else the frame count."""
        n = self._since_tracked + 1
        if self._t_last is None or self._dt_V is None:
            return float(n)
        dt = float(timestamp) - self._t_last
        if not (np.isfinite(dt) and dt > 0):
            return float(n)
        steps = dt / self._dt_V
        # a gap within 0.1 % of a whole number of frames is that number: seconds since 1970 in
        # float64 carry ~0.2 us of rounding, and clock jitter must not move the prediction
        return float(round(steps)) if round(steps) >= 1 and abs(steps - round(steps)) < 1e-3 * steps else steps

    def _predict(self, steps: float = 1) -> np.ndarray:
        """Predicted ``T_kf_frame`` (current keyframe) ``steps`` inter-frame motions after the
        last tracked frame."""
        if not self.cfg.motion_model:
            return self._T_kf_last.copy()
        V = self._V if steps == 1 else se3_exp(steps * se3_log(self._V))
        return self._T_kf_last @ V

    def _ref(self, kf: Keyframe):
        return kf.reference(*self.intr, min_level=self.cfg.tracker.min_level, max_points=self.cfg.tracker.max_points)

    def _init_depth(self, kf: Keyframe, pair) -> None:
        cfg = self.cfg
        if cfg.stereo_init == "line":
            DF.init_from_static_stereo(kf, self.rig.T_right_left, self.intr, cfg.depth, doffs=self._doff)
        elif cfg.stereo_init == "gt":
            if pair.gt is None or pair.gt.depth is None:
                raise InputError("stereo_init='gt' needs ground-truth depth in the source's frames")
            DF.init_from_depth(kf, pair.gt.depth, cfg.depth)
        else:
            try:
                from stereoslam.stereo.dense import compute_disparity
            except ImportError as exc:  # pragma: no cover - depends on the dense-stereo module
                raise ConfigError(
                    f"stereo_init={cfg.stereo_init!r} needs stereoslam.stereo.compute_disparity, "
                    "which is not available; use stereo_init='line'"
                ) from exc
            disp = compute_disparity(pair.left, pair.right, method=cfg.stereo_init,
                                     max_disparity=int(cfg.depth.stereo_search_length))
            DF.init_from_disparity(kf, disp, self.rig.f, self.rig.baseline, cfg.depth, doffs=self._doff)
            if self._doff_est is not None:
                ys, xs, _ = DF.selection(kf, cfg.depth)
                kf.static_disp = np.ascontiguousarray(disp[ys, xs], dtype=np.float32)

    def _add_keyframe(self, frame: Frame, pair, T_world_kf, parent: Keyframe | None, T_new_old,
                      affine=(1.0, 0.0)):
        kf = Keyframe.empty(len(self.keyframes), frame, T_world_kf)
        if parent is not None and self.cfg.stereo_init == "line":
            DF.propagate(parent, kf, T_new_old, self.intr, self.cfg.depth, affine)
        self._init_depth(kf, pair)
        kf.parent = -1 if parent is None else parent.id
        kf.doff = self._doff
        if kf.static_disp is not None:
            d = kf.static_disp[np.isfinite(kf.static_disp)]
            if len(d) > DISP_SAMPLE:
                d = d[np.linspace(0, len(d) - 1, DISP_SAMPLE).astype(np.int64)]
            kf.disp_sample = np.ascontiguousarray(d, dtype=np.float32)
        return kf

    @property
    def disparity_offset(self) -> float:
        """The disparity offset (px) static stereo applies now: the rig's ``doffs``, or the
        self-calibrated one where it differs significantly (``VOConfig.calibrate_doffs``)."""
        return self._doff

    def _calibrate_doffs(self, old: Keyframe, new: Keyframe, T_new_old) -> None:
        """Add the keyframe pair to the disparity-offset self-calibration; once its estimate is
        precise (``sigma <= cfg.doffs_max_sigma`` px) and significant
        (:meth:`DisparityOffsetEstimator.significant`; else 0) static stereo uses it from now
        on (updated when it moves by more than ``sigma``), and the new keyframe's inverse depths
        move by the change (``d + c`` over ``f B``)."""
        est = self._doff_est
        if est is None or old.static_disp is None or new.static_disp is None or old.sel is None:
            return
        ys_n, xs_n, _ = new.sel
        img = np.full(new.frame.shape, np.nan, np.float32)
        img[ys_n, xs_n] = new.static_disp
        # the old keyframe's measured pixels, evenly thinned to a few times what a pair keeps
        idx = np.flatnonzero(np.isfinite(old.static_disp))
        if len(idx) > 4 * MAX_PER_PAIR:
            idx = idx[np.linspace(0, len(idx) - 1, 4 * MAX_PER_PAIR).astype(np.int64)]
        ys_o, xs_o = old.sel[0][idx], old.sel[1][idx]
        st = old.state[ys_o, xs_o]
        idep = np.where(st[:, K.S_VALID] > 0.5, st[:, K.S_IDEPTH_S], np.nan).astype(np.float32)
        d_o, d_n, w = keyframe_correspondences(xs_o, ys_o, old.static_disp[idx], idep, img,
                                               np.asarray(T_new_old, np.float64), self.intr)
        est.add(d_o, d_n, w, float(T_new_old[2, 3]))
        c, sigma = est.estimate()
        # the fit is of the whole offset (from the raw disparities): used once precise, and only
        # where it differs significantly from the rig's own doffs
        if not (sigma <= self.cfg.doffs_max_sigma):
            return
        new_doff = c if est.significant(float(self.rig.doffs)) else float(self.rig.doffs)
        delta = new_doff - self._doff
        if abs(delta) <= sigma and (new_doff == self.rig.doffs) == (self._doff == self.rig.doffs):
            return  # a move within the estimate's own error is not worth re-deriving the depth
        self._doff = new_doff
        if delta != 0.0:
            _shift_idepth(new, delta / est.fb)
            new.doff = new_doff
            self._rescale_past(old, new, new_doff)

    def _rescale_past(self, current: Keyframe, new: Keyframe, doff: float) -> None:
        """Rescale what was tracked against inverse depths of another disparity offset.

        A run's first keyframes have their depth from the rig's offset until the
        self-calibration is precise (several keyframe pairs later); their motions came out
        scaled by about ``(d + c_true) / (d + c_old)`` (a constant offset error scales near and
        far points differently; on the KITTI 01 slice 4-6 % too long steps). Each keyframe whose
        ``doff`` differs from ``doff`` gets the scale :func:`motion_scale` of its kept
        disparities: the translations of its records, of the keyframe steps from it and of its
        odometry edges are multiplied by it, the keyframe poses re-chained from the first one,
        and the inverse depths of a keyframe still held move to the new offset, as the new
        keyframe's did (:func:`_shift_idepth`).

        Parameters
        ----------
        current : Keyframe
            The keyframe ``new`` was tracked from (``self.kf``, the last one tracked on).
        new : Keyframe
            The keyframe being added (not yet in ``self.keyframes``).
        doff : float
            The offset now in effect (px).
        """
        fb = self.rig.f * self.rig.baseline
        scale = {}
        for k in self.keyframes:
            if k.doff != doff and k.disp_sample is not None and len(k.disp_sample):
                scale[k.id] = motion_scale(k.disp_sample, k.doff, doff)
                if not k.retired:
                    _shift_idepth(k, (doff - k.doff) / fb)
                k.doff = doff
        if not scale:
            return
        old_pose = {k.id: k.T_world_kf.copy() for k in self.keyframes}
        old_pose[new.id] = new.T_world_kf.copy()
        by_id = {k.id: k for k in self.keyframes}
        for k in [*self.keyframes, new]:  # ids increase: a parent is re-placed before its children
            if k.parent < 0 or k.parent not in by_id:
                continue
            step = se3_inverse(old_pose[k.parent]) @ old_pose[k.id]
            step[:3, 3] *= scale.get(k.parent, 1.0)
            k.T_world_kf = by_id[k.parent].T_world_kf @ step
        for r in self.records:
            if r.tracked and r.kf_id in scale:
                r.T_kf_frame = r.T_kf_frame.copy()
                r.T_kf_frame[:3, 3] *= scale[r.kf_id]
        s = scale.get(current.id, 1.0)
        self._V = self._V.copy()
        self._V[:3, 3] *= s
        self._T_kf_last = self._T_kf_last.copy()
        self._T_kf_last[:3, 3] *= s
        if self.graph is not None:
            for k in self.keyframes:
                self.graph.poses[k.id] = k.T_world_kf.copy()
            for n, e in enumerate(self.graph.edges):
                if not e.loop and e.i in scale:
                    T = e.T_i_j.copy()
                    T[:3, 3] *= scale[e.i]
                    self.graph.edges[n] = replace(e, T_i_j=T)

    def _edge_information(self, res: TrackResult):
        """Edge information from the tracking Hessian ``J^T W J`` (scaled by
        ``cfg.hessian_scale``), or None for the fixed sigmas."""
        if self.cfg.edge_information != "hessian":
            return None
        H = res.hessian * self.cfg.hessian_scale
        if not np.all(np.isfinite(H)) or np.linalg.eigvalsh(0.5 * (H + H.T)).min() <= 0:
            return None
        return H

    def _threshold(self) -> float:
        n = len(self.keyframes)
        ph = self.cfg.kf_initial_phase
        v = min(0.2 + n * 0.8 / ph, 1.0)
        return v * 0.7 if n < ph else v

    def _track_on(self, kf: Keyframe, levels: list, T_init, affine=(1.0, 0.0)) -> TrackResult:
        return track(self._ref(kf), levels, T_init, self.cfg.tracker, affine)

    def _track_hypotheses(self, frame: Frame) -> TrackResult | None:
        """Track on the current keyframe from the constant-velocity prediction; when that fails
        or leaves a residual above ``hypothesis_residual`` times the last frame's, also from the
        last pose and from half and twice the predicted motion. The passing result with the
        lowest residual wins (None when none passes)."""
        cfg = self.cfg
        steps = self._steps(frame.timestamp)
        T_pred = self._predict(steps)
        res = self._track_on(self.kf, frame.levels, se3_inverse(T_pred), self._ab)
        best = res if res.ok else None
        unknown_motion = not self._motion_known
        if not cfg.hypotheses or (not unknown_motion and best is not None
                                  and best.residual <= cfg.hypothesis_residual * self._last_residual):
            return best
        tried = [T_pred]
        xi = steps * se3_log(self._V) if cfg.motion_model else np.zeros(6)
        candidates = [self._T_kf_last, self._T_kf_last @ se3_exp(0.5 * xi), self._T_kf_last @ se3_exp(2.0 * xi)]
        if unknown_motion:
            candidates += self._forward_hypotheses()
        for T_kf in candidates:
            if any(np.allclose(T_kf, t, atol=1e-9) for t in tried):
                continue
            tried.append(T_kf)
            r = self._track_on(self.kf, frame.levels, se3_inverse(T_kf), self._ab)
            if r.ok and (best is None or r.residual < best.residual):
                best = r
        return best

    def _forward_hypotheses(self) -> list:
        """Start poses ``T_kf_frame`` for a frame whose motion nothing predicts yet (the first
        tracked frame): moves along the optical axis of +-``FORWARD_STEP`` and +-2 ``FORWARD_STEP``
        times the keyframe's mean depth. From the keyframe's own pose alone the coarse-to-fine
        alignment can settle in a wrong minimum when the camera already moves fast (a car at
        1 m per frame: on the KITTI 01 slice started at frame 20 the first four steps came out
        27-63 % too long at 3x the usual residual, and stayed wrong through the velocity prior)."""
        s = FORWARD_STEP / max(self.kf.mean_idepth, 1e-6)
        out = []
        for k in (1.0, -1.0, 2.0, -2.0):
            T = self._T_kf_last.copy()
            T[2, 3] += k * s
            out.append(T)
        return out

    def _retire_old(self) -> None:
        """Retire the keyframes that relocalisation no longer tries (all but the last
        ``reloc_candidates``) and that are not tracked on: after that only loop closure (SLAM
        mode), the cloud and the trajectory read them."""
        last = len(self.keyframes) - self.cfg.reloc_candidates
        while self._n_retired < last and self.keyframes[self._n_retired] is not self.kf:
            self.keyframes[self._n_retired].retire(
                self._spill, *self.intr, max_var=self.cfg.max_point_var, min_level=self.cfg.tracker.min_level,
                keep_tracking=self.cfg.slam)
            self._n_retired += 1

    def _relocalise(self, frame: Frame):
        steps = self._steps(frame.timestamp)
        T_world_pred = self.kf.T_world_kf @ self._predict(steps)
        best = None
        for kf in reversed(self.keyframes[-self.cfg.reloc_candidates:]):
            if kf.n_valid < MIN_KF_POINTS:
                continue
            for T_init in (se3_inverse(T_world_pred) @ kf.T_world_kf, np.eye(4)):
                res = self._track_on(kf, frame.levels, T_init)
                good = res.ok and res.good_per_good_bad > self.cfg.reloc_min_good
                if good and (best is None or res.good_per_good_bad > best[1].good_per_good_bad):
                    best = (kf, res)
            if best is not None:
                break
        return best

    def _loop_closure(self, new: Keyframe) -> int:
        cfg = self.cfg
        cands = []
        mid = new.mean_idepth
        for k in self.keyframes:
            if k.id > new.id - cfg.loop_min_gap or k.n_valid < MIN_KF_POINTS:
                continue
            T_k_new = se3_inverse(k.T_world_kf) @ new.T_world_kf
            dist = np.linalg.norm(T_k_new[:3, 3]) * mid
            ang = _rot_angle_deg(T_k_new[:3, :3])
            if dist < cfg.loop_max_dist_factor and ang < cfg.loop_max_angle_deg:
                cands.append((dist + ang / 90.0, k, T_k_new))
        cands.sort(key=lambda c: c[0])
        added = 0
        for _, k, T_k_new in cands[: cfg.loop_candidates]:
            r1 = self._track_on(k, new.frame.levels, se3_inverse(T_k_new))  # -> T_new_k
            if not r1.ok:
                continue
            r2 = self._track_on(new, k.tracking_levels(cfg.tracker.min_level),
                                se3_inverse(r1.T_frame_ref))  # -> T_k_new
            if not r2.ok:
                continue
            E = r1.T_frame_ref @ r2.T_frame_ref
            if (np.linalg.norm(E[:3, 3]) > cfg.loop_max_inconsistency
                    or _rot_angle_deg(E[:3, :3]) > cfg.loop_max_inconsistency_deg):
                continue
            self.graph.add_edge(k.id, new.id, se3_inverse(r1.T_frame_ref), cfg.loop_sigmas, loop=True,
                                information=self._edge_information(r1))
            added += 1
            if added >= 3:
                break
        return added

    # ------------------------------------------------------------------ main step
    def process(self, pair) -> FrameOutput:
        """Process one rectified stereo pair (``StereoPair``) and return its outcome."""
        tm = dict.fromkeys(STAGES, 0.0)
        t_all = time.perf_counter()
        frame = Frame.from_images(pair.left, pair.right, index=pair.index, timestamp=pair.timestamp,
                                  levels=self._n_levels)
        if frame.shape != (self.rig.size[1], self.rig.size[0]):
            raise InputError(f"frame {pair.index} has shape {frame.shape}; the rig says {self.rig.size[::-1]}")
        out = FrameOutput(pair.index, pair.timestamp, False, None, False, False, tm)

        if self.kf is None:
            t0 = time.perf_counter()
            kf = self._add_keyframe(frame, pair, self.T_world_cam0, None, None)
            tm["keyframe_creation"] = time.perf_counter() - t0
            if kf.n_valid >= MIN_KF_POINTS:
                self.keyframes.append(kf)
                self.kf = kf
                if self.graph is not None:
                    self.graph.add_vertex(kf.id, kf.T_world_kf)
                self.records.append(_Record(pair.index, pair.timestamp, True, kf.id, np.eye(4)))
                out.tracked, out.new_keyframe = True, True
                out.T_world_cam = kf.T_world_kf.copy()
                self._T_kf_last = np.eye(4)
                self._t_last = float(pair.timestamp)
            else:
                self.records.append(_Record(pair.index, pair.timestamp, False))
            return self._finish(out, tm, t_all)

        # ---- tracking (or relocalisation)
        t0 = time.perf_counter()
        res = None
        if not self.lost:
            res = self._track_hypotheses(frame)
        if res is None:
            found = self._relocalise(frame)
            if found is not None:
                kf, res = found
                if kf is not self.kf or self.lost:
                    out.relocalised = True
                self.kf = kf
        tm["tracking"] = time.perf_counter() - t0
        if res is None:
            self.lost = True
            self._since_tracked += 1
            self.records.append(_Record(pair.index, pair.timestamp, False))
            return self._finish(out, tm, t_all)
        n_steps = self._since_tracked + 1
        dt = pair.timestamp - self._t_last if self._t_last is not None else np.nan
        self.lost = False
        self._since_tracked = 0
        out.track = res
        kf = self.kf
        T_kf_frame = se3_inverse(res.T_frame_ref)
        if not out.relocalised:
            step = se3_inverse(self._T_kf_last) @ T_kf_frame
            self._V = step if n_steps == 1 else se3_exp(se3_log(step) / n_steps)
            self._motion_known = True
            self._dt_V = float(dt) / n_steps if np.isfinite(dt) and dt > 0 else None
        self._t_last = float(pair.timestamp)
        self._T_kf_last = T_kf_frame
        self._ab = res.affine
        self._last_residual = res.residual
        T_world_frame = kf.T_world_kf @ T_kf_frame
        kf.n_tracked += 1

        score = keyframe_score(T_kf_frame[:3, 3], kf.mean_idepth, res.usage,
                               self.cfg.kf_dist_weight, self.cfg.kf_usage_weight)
        if score > self._threshold() and kf.n_tracked >= self.cfg.kf_min_frames and not out.relocalised:
            t0 = time.perf_counter()
            new = self._add_keyframe(frame, pair, T_world_frame, kf, res.T_frame_ref, res.affine)
            if new.n_valid >= MIN_KF_POINTS:
                self._calibrate_doffs(kf, new, res.T_frame_ref)
            tm["keyframe_creation"] = time.perf_counter() - t0
            if new.n_valid >= MIN_KF_POINTS:
                self.keyframes.append(new)
                if self.graph is not None:
                    t0 = time.perf_counter()
                    self.graph.add_vertex(new.id, new.T_world_kf)
                    self.graph.add_edge(kf.id, new.id, T_kf_frame, self.cfg.odometry_sigmas,
                                        information=self._edge_information(res))
                    if self._loop_closure(new):
                        self.n_loop_closures = self.graph.n_loops
                        self.graph.optimize()
                        for k in self.keyframes:
                            k.T_world_kf = self.graph.poses[k.id].copy()
                    tm["graph_optimisation"] = time.perf_counter() - t0
                self.kf = new
                self._retire_old()
                self._T_kf_last = np.eye(4)
                self._ab = (1.0, 0.0)
                out.new_keyframe = True
                self.records.append(_Record(pair.index, pair.timestamp, True, new.id, np.eye(4)))
                out.tracked = True
                out.T_world_cam = new.T_world_kf.copy()
                return self._finish(out, tm, t_all)
        t0 = time.perf_counter()
        DF.observe_frame(kf, frame, res.T_frame_ref, self.intr, self.cfg.depth, res.residual, res.affine)
        tm["depth_update"] = time.perf_counter() - t0
        self.records.append(_Record(pair.index, pair.timestamp, True, kf.id, T_kf_frame))
        out.tracked = True
        out.T_world_cam = kf.T_world_kf @ T_kf_frame
        return self._finish(out, tm, t_all)

    @property
    def _max_point_var(self) -> float:
        return self.cfg.max_point_var


@dataclass
class VOResult:
    """Result of :func:`run_vo`.

    Attributes
    ----------
    t : (N,) float64
        Timestamps (s) of every processed frame.
    T_world_cam : (N, 4, 4) float64
        Final (pose-graph optimised in SLAM mode) pose of each frame; NaN where not tracked.
    tracked : (N,) bool
    timings : dict of str -> (N,) float64
        Milliseconds per frame for each stage of :data:`STAGES`.
    cloud_xyz : (M, 3) float64
        Semi-dense point cloud in world coordinates (metres); empty where it was streamed to
        ``cloud_path``.
    cloud_rgb : (M, 3) uint8
    n_keyframes, n_loop_closures : int
    T_world_kf : (K, 4, 4) float64
        Final keyframe poses.
    gt_T_world_cam : (N, 4, 4) float64 or None
        The source's ground truth, where it has one (NaN rows for frames without).
    cloud_path : Path or None
        The PLY that :func:`run_vo` streamed the cloud into, instead of holding it.
    n_cloud_points : int
        Points of the cloud (``len(cloud_xyz)`` unless it was streamed).
    disparity_offset : float
        The disparity offset (px) static stereo applied at the end: the rig's ``doffs``, or the
        self-calibrated one where it differs significantly (``VOConfig.calibrate_doffs``).
    """

    t: np.ndarray
    T_world_cam: np.ndarray
    tracked: np.ndarray
    timings: dict
    cloud_xyz: np.ndarray
    cloud_rgb: np.ndarray
    n_keyframes: int = 0
    n_loop_closures: int = 0
    T_world_kf: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    gt_T_world_cam: np.ndarray | None = None
    cloud_path: Path | None = None
    n_cloud_points: int | None = None
    disparity_offset: float = 0.0

    def __post_init__(self):
        if self.n_cloud_points is None:
            self.n_cloud_points = len(self.cloud_xyz)

    @property
    def cloud(self):
        """``(xyz (M, 3) float64, rgb (M, 3) uint8)``: the semi-dense world point cloud."""
        return self.cloud_xyz, self.cloud_rgb

    def timing_table(self) -> dict:
        """``{stage: {"mean_ms", "median_ms", "total_s"}}`` over all frames."""
        out = {}
        for s in STAGES:
            a = np.asarray(self.timings[s], dtype=np.float64)
            out[s] = {
                "mean_ms": float(a.mean()) if a.size else 0.0,
                "median_ms": float(np.median(a)) if a.size else 0.0,
                "total_s": float(a.sum() / 1e3),
            }
        tot = sum(np.asarray(self.timings[s], dtype=np.float64) for s in STAGES)
        out["total"] = {
            "mean_ms": float(np.mean(tot)) if np.size(tot) else 0.0,
            "median_ms": float(np.median(tot)) if np.size(tot) else 0.0,
            "total_s": float(np.sum(tot) / 1e3),
        }
        return out

    def format_timing_table(self) -> str:
        """The per-stage table as text (ms per frame, mean and median)."""
        lines = [f"{'stage':<20}{'mean ms':>10}{'median ms':>11}{'total s':>9}"]
        for s, v in self.timing_table().items():
            lines.append(f"{s:<20}{v['mean_ms']:>10.2f}{v['median_ms']:>11.2f}{v['total_s']:>9.2f}")
        return "\n".join(lines)


def _iter_source(source):
    if isinstance(source, str | Path):
        from stereoslam.io.sources import open_source

        return open_source(str(source))
    return source


def run_vo(source, config: VOConfig | None = None, *, max_frames: int | None = None, T_world_cam0=None,
           progress=None, cloud_path=None) -> VOResult:
    """Run semi-dense direct stereo VO (or SLAM, ``config.slam``) over a stereo source.

    Writes nothing but ``cloud_path``: :func:`stereoslam.pipeline.runs.vo.run_vo_to_dir` is the
    run that streams the trajectory and writes the cloud and timings into a folder.

    Parameters
    ----------
    source : str or iterable of StereoPair
        A source spec for :func:`stereoslam.io.sources.open_source` (e.g.
        ``"sim:room?frames=300&size=320x240&path=circle&rounds=2&rate=10"``) or any iterable of
        rectified ``StereoPair`` carrying ``rig``.
    config : VOConfig, optional
        Defaults from LSD-SLAM; ``config.slam`` adds the pose graph with loop closure.
    max_frames : int, optional
        Stop after this many frames.
    T_world_cam0 : (4, 4), optional
        World pose of the first frame (default identity).
    progress : callable, optional
        Called as ``progress(FrameOutput)`` after every frame.
    cloud_path : str or Path, optional
        Stream the point cloud into this PLY, one keyframe at a time
        (:meth:`DirectStereoSLAM.write_cloud`), instead of returning it: memory stays flat
        however many points a long run has.

    Returns
    -------
    VOResult
    """
    cfg = config or VOConfig()
    if not isinstance(cfg, VOConfig):
        raise InputError(f"config must be a VOConfig; got {type(cfg).__name__}")
    return run_system(source, lambda rig: DirectStereoSLAM(rig, cfg, T_world_cam0),
                      "the source gives no calibration (StereoPair.rig); a rectified rig is needed",
                      max_frames=max_frames, progress=progress, cloud_path=cloud_path)


def run_system(source, make_system, no_rig: str, *, max_frames: int | None = None, progress=None,
               cloud_path=None) -> VOResult:
    """Feed a source's pairs to a VO system built from the first pair's rig; its :class:`VOResult`.

    The one frame loop of :func:`run_vo` and the monocular ``run_mono_vo``.

    Parameters
    ----------
    source : str, Path or iterable of StereoPair
    make_system : callable ``(rig) -> system``
        The system: ``process(pair) -> FrameOutput`` and ``result(gt, cloud_path) -> VOResult``.
    no_rig : str
        The error when the first pair has no rig.
    max_frames, progress, cloud_path
        As :func:`run_vo`.

    Returns
    -------
    VOResult

    Raises
    ------
    InputError
        ``max_frames < 1``, a source without a rig or without frames.
    """
    if max_frames is not None and max_frames < 1:
        raise InputError(f"max_frames must be >= 1; got {max_frames}")
    system = None
    gts = []
    for n, pair in enumerate(_iter_source(source)):
        if max_frames is not None and n >= max_frames:
            break
        if system is None:
            if pair.rig is None:
                raise InputError(no_rig)
            system = make_system(pair.rig)
        o = system.process(pair)
        gt = pair.gt.T_world_cam if (pair.gt is not None and pair.gt.T_world_cam is not None) else None
        gts.append(np.full((4, 4), np.nan) if gt is None else np.asarray(gt, dtype=np.float64))
        if progress is not None:
            progress(o)
    if system is None:
        raise InputError("the source gave no frames")
    gt_arr = np.array(gts) if any(np.isfinite(g).all() for g in gts) else None
    return system.result(gt_arr, cloud_path)

"""Monocular semi-dense direct VO / SLAM: LSD-SLAM's monocular system, as Boikos and Bouganis
accelerate it (FPL 2016).

:class:`MonoDirectSLAM` takes the **left image only** of each pair (or any grey image with a
pinhole calibration) and reuses the stereo system's building blocks
(:func:`~stereoslam.slam.direct.tracker.track`, the depth filter of
:mod:`~stereoslam.slam.direct.depth_filter`, :class:`~stereoslam.slam.direct.pose_graph.PoseGraph`):

1. **Initialisation** - the first keyframe's inverse depth is random, uniform in
   ``init_idepth`` (LSD-SLAM: ``0.5 + U(0, 1)``) with the large variance ``init_var``
   (LSD-SLAM's ``VAR_RANDOM_INIT_INITIAL = 0.5 MAX_VAR``); only small-baseline temporal stereo
   against the tracked frames refines it. While the first keyframe is young, a frame that
   passes the divergence test but not the good-point tests is still accepted (the depth is
   still wrong, so the residual is).
2. **Tracking** - each frame is aligned to the current keyframe on SE(3) (no scale), from a
   constant-velocity prediction.
3. **Keyframes** - LSD-SLAM's distance/usage score; the new keyframe gets the old one's
   propagated depth, **normalised** so that its mean inverse depth is 1. Its pose is then a
   similarity: ``T_world_kf = T_world_parent [R / m, t]`` with ``m`` the mean propagated
   inverse depth.
4. **Sim(3) constraints** (SLAM mode) - when a keyframe is finished (the next one is taken), its
   Sim(3) relation to its parent, and to loop-closure candidates found by proximity, comes from
   :func:`align_sim3`: direct photometric SE(3) alignment in both directions (checked for
   consistency) plus a depth residual that fixes the relative scale. The keyframes form a gtsam
   Sim(3) pose graph; a loop closure re-optimises it, which corrects the scale drift.

Frames are stored relative to their keyframe (rigid, in the keyframe's depth units), so graph
corrections move them. The trajectory and the keyframe file carry rigid poses (the rotation of
each similarity, its translation): their overall scale is arbitrary, so compare them with the
truth after a Sim(3) alignment (evo's ``-as``; :func:`sim3_ate`).

Simplifications against LSD-SLAM (documented): the Sim(3) alignment solves the SE(3) part
photometrically and then the scale from the depth residuals (LSD-SLAM's ``Sim3Tracker`` solves
both in one 7-DoF Levenberg-Marquardt); loop-closure candidates come from proximity only (no
appearance-based FAB-MAP); relocalisation is not done (a lost frame stays lost until tracking
against the current keyframe succeeds again).

References
----------
.. [1] J. Engel, T. Schoeps and D. Cremers, "LSD-SLAM: Large-Scale Direct Monocular SLAM", ECCV
   2014: random initialisation, temporal stereo, scale-normalised keyframes, direct Sim(3)
   alignment and the Sim(3) pose graph.
.. [2] J. Engel, J. Sturm and D. Cremers, "Semi-Dense Visual Odometry for a Monocular Camera",
   ICCV 2013: the inverse-depth filter.
.. [3] K. Boikos and C.-S. Bouganis, "Semi-Dense SLAM on an FPGA SoC", FPL 2016: the monocular
   system and its per-stage timing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from stereoslam._validate import check_bool, check_float, check_int
from stereoslam.errors import ConfigError, InputError
from stereoslam.geometry.lie import se3_exp, se3_inverse, se3_log, sim3_inverse
from stereoslam.slam.direct import _kernels as K
from stereoslam.slam.direct import depth_filter as DF
from stereoslam.slam.direct.config import VOConfig
from stereoslam.slam.direct.keyframe import Frame, Keyframe, Spill, keyframe_score
from stereoslam.slam.direct.pose_graph import PoseGraph
from stereoslam.slam.direct.system import (
    STAGES,
    FrameOutput,
    VOResult,
    VOSystemOutputs,
    _Record,
    _rot_angle_deg,
    run_system,
)
from stereoslam.slam.direct.tracker import TrackResult, track

__all__ = [
    "MonoConfig",
    "MonoDirectSLAM",
    "Sim3Alignment",
    "align_sim3",
    "clean_sim3",
    "idepth_error",
    "rigid_part",
    "run_mono_vo",
    "sim3_ate",
]

MIN_KF_POINTS = 200
MIN_LEVEL_WIDTH = 16


def _check_pair_tuple(name, v, lo=None):
    if not (isinstance(v, tuple | list) and len(v) == 2):
        raise ConfigError(f"{name} must be two numbers (low, high); got {v!r}")
    check_float(f"{name}[0]", v[0], lo, 1e6, lo_open=lo is not None)
    check_float(f"{name}[1] (> {name}[0])", v[1], float(v[0]), 1e6, lo_open=True)


@dataclass(frozen=True)
class MonoConfig:
    """The monocular direct VO / SLAM.

    Attributes
    ----------
    base : VOConfig
        Tracker, depth filter, keyframe score, pose-graph and loop-closure settings shared with
        the stereo system (its stereo-only fields are not used). ``base.slam`` turns on the
        Sim(3) pose graph with loop closure.
    init_idepth : (float, float)
        Range of the uniform random inverse depth of the first keyframe (LSD-SLAM: (0.5, 1.5)).
    init_var : float
        Its inverse-depth variance (LSD-SLAM's ``VAR_RANDOM_INIT_INITIAL = 0.5 MAX_VAR`` =
        0.125).
    seed : int
        Seed of the random initialisation.
    init_frames : int
        Frames during which a non-diverged tracking result on the first keyframe is accepted
        even when it fails the good-point tests (the random depth is not converged yet) (30).
    kf_min_frames : int
        Frames tracked on a keyframe before the next may be taken (LSD-SLAM's
        ``MIN_NUM_MAPPED`` = 5).
    odometry_sigmas : (float, float, float)
        Sim(3) pose-graph noise of keyframe-to-parent edges: translation (keyframe depth
        units, i.e. about metres at mean depth 1), rotation (rad), log-scale.
    loop_sigmas : (float, float, float)
        The same for loop-closure edges (with a Huber kernel).
    loop_max_inconsistency : float
        Forward and backward photometric alignment must agree within this translation (in the
        older keyframe's depth units) ...
    loop_max_inconsistency_deg : float
        ... and this rotation (degrees).
    scale_max_spread : float
        A Sim(3) alignment fails when the robust spread (1.4826 MAD) of the per-point log
        depth ratios exceeds this (0.3).
    """

    base: VOConfig = field(default_factory=VOConfig)
    init_idepth: tuple = (0.5, 1.5)
    init_var: float = 0.125
    seed: int = 0
    init_frames: int = 30
    kf_min_frames: int = 5
    odometry_sigmas: tuple = (0.01, 0.005, 0.01)
    loop_sigmas: tuple = (0.01, 0.005, 0.01)
    loop_max_inconsistency: float = 0.05
    loop_max_inconsistency_deg: float = 2.0
    scale_max_spread: float = 0.3

    def __post_init__(self):
        if not isinstance(self.base, VOConfig):
            raise ConfigError(f"base must be a VOConfig; got {type(self.base).__name__}")
        _check_pair_tuple("init_idepth", self.init_idepth, lo=0.0)
        check_float("init_var", self.init_var, 0.0, lo_open=True)
        check_int("seed", self.seed, 0, 2**32 - 1)
        check_int("init_frames", self.init_frames, 0, 10**9)
        check_int("kf_min_frames", self.kf_min_frames, 1, 10**9)
        for name in ("odometry_sigmas", "loop_sigmas"):
            v = getattr(self, name)
            if not (isinstance(v, tuple | list) and len(v) == 3):
                raise ConfigError(f"{name} must be three positive numbers (translation, rotation rad, "
                                  f"log-scale); got {v!r}")
            for i, x in enumerate(v):
                check_float(f"{name}[{i}]", x, 0.0, lo_open=True)
        check_float("loop_max_inconsistency", self.loop_max_inconsistency, 0.0)
        check_float("loop_max_inconsistency_deg", self.loop_max_inconsistency_deg, 0.0)
        check_float("scale_max_spread", self.scale_max_spread, 0.0, lo_open=True)
        check_bool("base.slam", self.base.slam)

    @property
    def slam(self) -> bool:
        """Whether the Sim(3) pose graph with loop closure runs (``base.slam``)."""
        return self.base.slam

    @property
    def mono(self) -> bool:
        return True


# ---------------------------------------------------------------------------- small helpers

def rigid_part(T) -> np.ndarray:
    """The rigid pose of a similarity ``[[s R, t], [0, 1]]``: ``[[R, t], [0, 1]]``.

    Parameters
    ----------
    T : (4, 4) or (N, 4, 4) float64
        Similarities (NaN rows stay NaN).

    Returns
    -------
    (4, 4) or (N, 4, 4) float64
    """
    T = np.array(T, dtype=np.float64)
    one = T.ndim == 2
    A = T[None] if one else T
    ok = np.isfinite(A).all(axis=(1, 2))
    for k in np.flatnonzero(ok):
        u, _, vt = np.linalg.svd(A[k, :3, :3])
        A[k, :3, :3] = u @ vt
    return A[0] if one else A


def _scale(T) -> float:
    return float(np.cbrt(np.linalg.det(np.asarray(T)[:3, :3])))


def clean_sim3(T) -> np.ndarray:
    """The nearest exact similarity ``[[s R, t], [0, 1]]`` to a 4x4 matrix (``R`` orthonormalised
    by SVD, ``s = cbrt(det)``): products of similarities and gtsam's ``Rot3``, which keeps the
    matrix it is given, would otherwise let rounding errors grow over many optimisations.

    Parameters
    ----------
    T : (4, 4) array_like
        A near-similarity.

    Returns
    -------
    (4, 4) float64
        ``[[s R, t], [0, 1]]`` with the same ``t``.

    Raises
    ------
    InputError
        The 3x3 block is not finite or its determinant is not positive.
    """
    T = np.asarray(T, dtype=np.float64)
    d = np.linalg.det(T[:3, :3]) if np.all(np.isfinite(T)) else np.nan
    if not d > 0:
        raise InputError(f"a similarity needs a finite 3x3 block with a positive determinant; got det {d:g}")
    s = float(np.cbrt(d))
    u, _, vt = np.linalg.svd(T[:3, :3] / s)
    out = np.eye(4)
    out[:3, :3] = s * (u @ vt)
    out[:3, 3] = T[:3, 3]
    return out


def _sim3(R, t, s) -> np.ndarray:
    S = np.eye(4)
    S[:3, :3] = s * np.asarray(R)
    S[:3, 3] = t
    return S


def _scale_depth(kf: Keyframe, factor: float) -> None:
    """Multiply the keyframe's inverse depth by ``factor`` (variance by ``factor^2``)."""
    s = kf.state
    for ch in (K.S_IDEPTH, K.S_IDEPTH_S):
        s[..., ch] *= factor
    for ch in (K.S_VAR, K.S_VAR_S):
        s[..., ch] *= factor * factor
    kf.invalidate_reference()


def idepth_error(kf: Keyframe, gt_depth, *, smoothed: bool = True) -> dict:
    """Inverse-depth error of a keyframe against ground-truth depth, after the best scale.

    The scale ``c`` minimising the log error is the median of ``gt_idepth / idepth`` over the
    valid pixels; the error of a pixel is ``|c idepth - gt_idepth| / gt_idepth``.

    Parameters
    ----------
    kf : Keyframe
        Not retired.
    gt_depth : (H, W) float
        Ground-truth z-depth of the keyframe's camera, metres (NaN or <= 0 unknown).
    smoothed : bool
        Use the regularised inverse depth (what tracking uses).

    Returns
    -------
    dict
        ``{"n", "scale", "median_rel", "mean_rel", "rmse_rel"}``: the number of pixels
        compared, ``c`` (metres of depth per keyframe depth unit is ``1 / c``) and the median,
        mean and RMS relative errors (NaN when no pixel is valid).
    """
    gt = np.asarray(gt_depth, dtype=np.float64)
    if gt.shape != kf.frame.shape:
        raise InputError(f"gt_depth must have the keyframe's shape {kf.frame.shape}; got {gt.shape}")
    d = kf.idepth(smoothed).astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(gt > 0, 1.0 / gt, np.nan)
    ok = np.isfinite(d) & (d > 0) & np.isfinite(g)
    n = int(ok.sum())
    if n == 0:
        return {"n": 0, "scale": float("nan"), "median_rel": float("nan"), "mean_rel": float("nan"),
                "rmse_rel": float("nan")}
    c = float(np.median(g[ok] / d[ok]))
    rel = np.abs(c * d[ok] - g[ok]) / g[ok]
    return {"n": n, "scale": c, "median_rel": float(np.median(rel)), "mean_rel": float(rel.mean()),
            "rmse_rel": float(np.sqrt(np.mean(rel * rel)))}


def sim3_ate(T_est, T_gt) -> dict:
    """ATE after a Sim(3) (scale-corrected) Umeyama alignment, as evo's ``evo_ape -as``.

    Uses :func:`stereoslam.slam.trajectory_eval.align_trajectory` where it exists, else
    :func:`stereoslam.geometry.trajectory.umeyama` with scale.

    Parameters
    ----------
    T_est, T_gt : (N, 4, 4) float64
        Poses of the same frames (NaN rows where a frame has none; left out).

    Returns
    -------
    dict
        ``{"ate_rmse_m", "ate_percent", "path_m", "scale", "n"}``; ``scale`` maps the estimate
        onto the truth (``p_gt ~ s R p_est + t``).
    """
    E = np.asarray(T_est, np.float64)
    G = np.asarray(T_gt, np.float64)
    if E.shape != G.shape or E.ndim != 3 or E.shape[1:] != (4, 4):
        raise InputError(f"T_est and T_gt must both be (N, 4, 4); got {E.shape} and {G.shape}")
    ok = np.isfinite(E).all(axis=(1, 2)) & np.isfinite(G).all(axis=(1, 2))
    if ok.sum() < 3:
        raise InputError(f"a Sim(3) alignment needs at least 3 poses valid in both; got {int(ok.sum())}")
    pe, pg = E[ok, :3, 3], G[ok, :3, 3]
    try:
        from stereoslam.slam.trajectory_eval import align_trajectory

        P, _, _, s = align_trajectory(E[ok], G[ok], "sim3")
        pa = P[:, :3, 3]
    except ImportError:  # pragma: no cover - the evaluation module is optional here
        from stereoslam.geometry.trajectory import umeyama

        R, t, s = umeyama(pe, pg, with_scale=True)
        pa = s * pe @ R.T + t
    d = pa - pg
    ate = float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
    gpos = G[np.isfinite(G).all(axis=(1, 2)), :3, 3]
    length = float(np.sum(np.linalg.norm(np.diff(gpos, axis=0), axis=1)))
    return {"ate_rmse_m": ate, "ate_percent": 100.0 * ate / length if length > 0 else float("nan"),
            "path_m": length, "scale": float(s), "n": int(ok.sum())}


# ---------------------------------------------------------------------------- Sim(3) alignment

@dataclass
class Sim3Alignment:
    """Outcome of :func:`align_sim3`.

    Attributes
    ----------
    S_ref_new : (4, 4) float64
        Similarity taking points of the new keyframe's camera, in its depth units, into the
        reference keyframe's camera, in the reference's units: ``[[s R, t], [0, 1]]``.
    ok : bool
        Both photometric alignments passed, agree, and the depth ratios are consistent.
    scale : float
        ``s``.
    scale_spread : float
        Robust spread of the per-point log depth ratios.
    n_depth : int
        Points that entered the scale estimate.
    forward, backward : TrackResult or None
        The photometric alignments (reference points into the new image, and back).
    """

    S_ref_new: np.ndarray
    ok: bool
    scale: float = 1.0
    scale_spread: float = np.inf
    n_depth: int = 0
    forward: TrackResult | None = None
    backward: TrackResult | None = None


def _depth_scale(ref_points, T_new_ref, new_idepth, new_var, intr):
    """Per-point ``log(z_ref_units / z_new_units)`` of reference points seen by the new keyframe."""
    fx, fy, cx, cy = intr
    h, w = new_idepth.shape
    q = ref_points.astype(np.float64) @ T_new_ref[:3, :3].T + T_new_ref[:3, 3]
    z = q[:, 2]
    good = z > 1e-6
    u = np.where(good, fx * q[:, 0] / np.where(good, z, 1) + cx, -1)
    v = np.where(good, fy * q[:, 1] / np.where(good, z, 1) + cy, -1)
    ui, vi = np.rint(u).astype(np.int64), np.rint(v).astype(np.int64)
    inside = good & (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
    d = np.full(len(q), np.nan)
    var = np.full(len(q), np.nan)
    d[inside] = new_idepth[vi[inside], ui[inside]]
    var[inside] = new_var[vi[inside], ui[inside]]
    ok = inside & np.isfinite(d) & (d > 0)
    r = np.log(z[ok] * d[ok])
    wgt = d[ok] ** 2 / np.maximum(var[ok], 1e-12)  # 1 / var(log d)
    return r, wgt


def _weighted_median(x, w):
    o = np.argsort(x)
    c = np.cumsum(w[o])
    return float(x[o][np.searchsorted(c, 0.5 * c[-1])])


def align_sim3(ref: Keyframe, new: Keyframe, S_ref_new_init, intr, config: MonoConfig | None = None,
               *, min_level: int | None = None) -> Sim3Alignment:
    """Direct Sim(3) alignment of two keyframes (LSD-SLAM's keyframe-to-keyframe constraint).

    1. The reference's semi-dense points are aligned photometrically into the new keyframe's
       image on SE(3) (:func:`~stereoslam.slam.direct.tracker.track`): rotation and
       translation, in the reference's depth units.
    2. The scale is the (variance-weighted) median of the depth residuals
       ``log(z_ref / z_new)`` of those points, with ``z_new`` from the new keyframe's own
       inverse depth, refined by three Huber reweightings.
    3. The new keyframe's points are aligned back into the reference image (with the scaled
       initial guess); the two photometric alignments must agree.

    Parameters
    ----------
    ref, new : Keyframe
        Keyframes with depth (``ref`` may be retired with its tracking data; ``new`` must not
        be retired).
    S_ref_new_init : (4, 4) float64
        Initial similarity (from the chained poses).
    intr : (fx, fy, cx, cy)
        Level-0 intrinsics.
    config : MonoConfig
    min_level : int, optional
        Finest tracking level (``config.base.tracker.min_level``).

    Returns
    -------
    Sim3Alignment
    """
    cfg = config or MonoConfig()
    tcfg = cfg.base.tracker
    lo = tcfg.min_level if min_level is None else int(min_level)
    S0 = np.asarray(S_ref_new_init, dtype=np.float64)
    if S0.shape != (4, 4) or not np.all(np.isfinite(S0)):
        raise InputError(f"S_ref_new_init must be a finite 4x4 similarity; got shape {S0.shape}")
    s0 = _scale(S0)
    if not s0 > 0:
        raise InputError(f"S_ref_new_init must have a positive scale; got {s0:g}")
    out = Sim3Alignment(S0.copy(), False, s0)
    T_ref_new0 = rigid_part(S0)  # ref units
    r1 = track(ref.reference(*intr, min_level=lo), new.frame.levels, se3_inverse(T_ref_new0), tcfg)
    out.forward = r1
    if not r1.ok:
        return out
    T_new_ref = r1.T_frame_ref  # ref units
    ref_pts = ref.reference(*intr, min_level=lo).points[lo]
    # level-lo points: compare with the new keyframe's level-0 depth at the projected pixel
    # (the level-lo reference points are in the same camera frame, metric in ref units)
    r, w = _depth_scale(ref_pts, T_new_ref, new.idepth(True), new.idepth_var(True), intr)
    if len(r) < 20:
        return out
    mu = _weighted_median(r, w)
    for _ in range(3):
        e = r - mu
        sig = max(1.4826 * np.median(np.abs(e)), 1e-3)
        hw = np.where(np.abs(e) <= 1.345 * sig, 1.0, 1.345 * sig / np.maximum(np.abs(e), 1e-12))
        ww = w * hw
        mu = float(np.sum(ww * r) / np.sum(ww))
    spread = float(1.4826 * np.median(np.abs(r - mu)))
    s = float(np.exp(mu))
    out.scale, out.scale_spread, out.n_depth = s, spread, int(len(r))
    T_ref_new = se3_inverse(T_new_ref)
    S = _sim3(T_ref_new[:3, :3], T_ref_new[:3, 3], s)
    out.S_ref_new = S
    # backward: new points (new units) into the reference image; T_ref_new in new units
    Tb0 = T_ref_new.copy()
    Tb0[:3, 3] /= s
    r2 = track(new.reference(*intr, min_level=lo), ref.tracking_levels(lo), Tb0, tcfg)
    out.backward = r2
    if not r2.ok:
        return out
    Tb = r2.T_frame_ref.copy()
    Tb[:3, 3] *= s  # back to ref units
    E = T_new_ref @ Tb
    consistent = (np.linalg.norm(E[:3, 3]) <= cfg.loop_max_inconsistency
                  and _rot_angle_deg(E[:3, :3]) <= cfg.loop_max_inconsistency_deg)
    out.ok = bool(consistent and spread <= cfg.scale_max_spread)
    return out


# ---------------------------------------------------------------------------- the system

class MonoDirectSLAM(VOSystemOutputs):
    """Monocular LSD-SLAM-style direct VO / SLAM (see the module docstring).

    Parameters
    ----------
    intrinsics : StereoRig or (fx, fy, cx, cy, width, height)
        The camera of the images: a (rectified) rig's left camera, or pinhole intrinsics in
        pixels and the image size.
    config : MonoConfig
    T_world_cam0 : (4, 4) float64, optional
        World pose of the first frame (identity by default); its translation fixes the
        origin, the map's scale stays arbitrary.
    """

    def __init__(self, intrinsics, config: MonoConfig | None = None, T_world_cam0=None):
        from stereoslam.camera.model import StereoRig

        if isinstance(intrinsics, StereoRig):
            if not intrinsics.rectified:
                raise InputError("monocular direct VO needs undistorted images: give a rectified rig "
                                 "(the left camera is used)")
            fx = fy = float(intrinsics.f)
            cx, cy = float(intrinsics.cx), float(intrinsics.cy)
            w, h = intrinsics.size
        else:
            try:
                fx, fy, cx, cy, w, h = (float(x) for x in intrinsics)
            except (TypeError, ValueError) as exc:
                raise InputError("intrinsics must be a StereoRig or (fx, fy, cx, cy, width, height); "
                                 f"got {intrinsics!r}") from exc
            if not (fx > 0 and fy > 0 and w >= 8 and h >= 8):
                raise InputError(f"intrinsics need fx, fy > 0 and a size of at least 8x8; got {intrinsics!r}")
        cfg = config or MonoConfig()
        if not isinstance(cfg, MonoConfig):
            raise InputError(f"config must be a MonoConfig; got {type(cfg).__name__}")
        base = cfg.base
        top = base.tracker.max_level
        if getattr(base, "auto_levels", False):
            while top > base.tracker.min_level and (int(w) >> top) < getattr(base, "min_coarse_width", 40):
                top -= 1
        while top > base.tracker.min_level and (int(w) >> top) < MIN_LEVEL_WIDTH:
            top -= 1
        if top != base.tracker.max_level:
            cfg = replace(cfg, base=replace(base, tracker=replace(base.tracker, max_level=top)))
        self.cfg = cfg
        self.size = (int(w), int(h))
        self.intr = (fx, fy, cx, cy)
        self.T_world_cam0 = np.eye(4) if T_world_cam0 is None else rigid_part(np.asarray(T_world_cam0, np.float64))
        self.keyframes: list[Keyframe] = []
        self.parent: dict[int, int] = {}
        self.kf_frame: dict[int, int] = {}  # keyframe id -> index of its frame
        self.kf: Keyframe | None = None
        self.records: list[_Record] = []
        self.timings: dict[str, list] = {s: [] for s in STAGES}
        self.graph = PoseGraph(sim3=True) if cfg.slam else None
        self.n_loop_closures = 0
        self.lost = False
        self.loop_log: list[dict] = []  # per graph optimisation: kf id, scale error before / after
        self.kf_metric: dict[int, float] = {}  # kf id -> metres per depth unit (from gt depth)
        self._gt_depth: dict[int, np.ndarray] = {}
        self._T_kf_last = np.eye(4)
        self._V = np.eye(4)
        self._since_tracked = 0
        self._n_frames = 0
        self._rng = np.random.default_rng(cfg.seed)
        self._spill = Spill()  # retired keyframes' cloud points and tracking data

    # ------------------------------------------------------------------ helpers
    def _ref(self, kf: Keyframe):
        return kf.reference(*self.intr, min_level=self.cfg.base.tracker.min_level)

    def _predict(self, steps: int = 1) -> np.ndarray:
        if not self.cfg.base.motion_model:
            return self._T_kf_last.copy()
        V = self._V if steps == 1 else se3_exp(steps * se3_log(self._V))
        return self._T_kf_last @ V

    def _threshold(self) -> float:
        n = len(self.keyframes)
        ph = self.cfg.base.kf_initial_phase
        v = min(0.2 + n * 0.8 / ph, 1.0)
        return v * 0.7 if n < ph else v

    def _random_init(self, kf: Keyframe) -> int:
        lo, hi = self.cfg.init_idepth
        idepth = self._rng.uniform(lo, hi, size=kf.frame.shape)
        return DF.init_from_depth(kf, 1.0 / idepth, self.cfg.base.depth, variance=self.cfg.init_var)

    def scale_error(self, kf_id: int, ref_id: int = 0) -> float | None:
        """Scale drift of keyframe ``kf_id`` against keyframe ``ref_id``.

        ``(metres per world unit at kf_id) / (metres per world unit at ref_id) - 1``, where a
        keyframe's metres per world unit is its metres per depth unit (median ratio of the
        source's ground-truth depth to its finished depth map, :func:`idepth_error`) over the
        scale of its similarity ``T_world_kf``. ``None`` unless both keyframes were finished
        with ground-truth depth.
        """
        if kf_id not in self.kf_metric or ref_id not in self.kf_metric:
            return None
        m_i = self.kf_metric[kf_id] / _scale(self.keyframes[kf_id].T_world_kf)
        m_0 = self.kf_metric[ref_id] / _scale(self.keyframes[ref_id].T_world_kf)
        return float(m_i / m_0 - 1.0)

    def _scale_error(self, kf_id: int) -> float | None:
        return self.scale_error(kf_id, 0)

    def _finish_keyframe(self, kf: Keyframe) -> None:
        """``kf`` gets no more depth updates: record its metric scale and, in SLAM mode, add it
        to the Sim(3) graph with its parent edge and loop closures."""
        gt = self._gt_depth.pop(kf.id, None)
        if gt is not None:
            e = idepth_error(kf, gt)
            if e["n"] > 0 and np.isfinite(e["scale"]):
                self.kf_metric[kf.id] = 1.0 / e["scale"]
        if self.graph is None:
            return
        cfg = self.cfg
        kf.T_world_kf = clean_sim3(kf.T_world_kf)
        self.graph.add_vertex(kf.id, kf.T_world_kf)
        p = self.parent.get(kf.id)
        if p is None:
            return
        par = self.keyframes[p]
        S_init = sim3_inverse(par.T_world_kf) @ kf.T_world_kf
        al = align_sim3(par, kf, S_init, self.intr, cfg)
        S = al.S_ref_new if al.forward is not None and al.forward.ok and al.n_depth >= 20 else S_init
        self.graph.add_edge(p, kf.id, clean_sim3(S), cfg.odometry_sigmas)
        matched = self._loop_closure(kf)
        if matched:
            before = self._scale_error(kf.id)
            old = {k.id: k.T_world_kf.copy() for k in self.keyframes}
            self.graph.optimize()
            for i, T in self.graph.poses.items():
                self.graph.poses[i] = clean_sim3(T)
            for k in self.keyframes:
                if k.id in self.graph.poses:
                    k.T_world_kf = self.graph.poses[k.id].copy()
            # keyframes not yet in the graph (the current one) move with their parent
            for k in self.keyframes:
                if k.id not in self.graph.poses:
                    q = self.parent[k.id]
                    k.T_world_kf = clean_sim3(self.keyframes[q].T_world_kf @ sim3_inverse(old[q]) @ old[k.id])
            self.n_loop_closures = self.graph.n_loops
            self.loop_log.append({"kf": kf.id, "matched": matched, "scale_error_before": before,
                                  "scale_error_after": self._scale_error(kf.id)})

    def _loop_closure(self, new: Keyframe) -> list:
        """Loop-closure edges from ``new`` to older keyframes near it; returns their ids."""
        b = self.cfg.base
        cands = []
        for k in self.keyframes:
            if k.id > new.id - b.loop_min_gap or k.n_valid < MIN_KF_POINTS or k.id not in self.graph.poses:
                continue
            S_k_new = sim3_inverse(k.T_world_kf) @ new.T_world_kf
            dist = np.linalg.norm(S_k_new[:3, 3]) * k.mean_idepth
            ang = _rot_angle_deg(rigid_part(S_k_new)[:3, :3])
            if dist < b.loop_max_dist_factor and ang < b.loop_max_angle_deg:
                cands.append((dist + ang / 90.0, k, S_k_new))
        cands.sort(key=lambda c: c[0])
        added = []
        for _, k, S_k_new in cands[: b.loop_candidates]:
            al = align_sim3(k, new, S_k_new, self.intr, self.cfg)
            if not al.ok:
                continue
            self.graph.add_edge(k.id, new.id, clean_sim3(al.S_ref_new), self.cfg.loop_sigmas, loop=True)
            added.append(k.id)
            if len(added) >= 3:
                break
        return added

    # ------------------------------------------------------------------ main step
    def process(self, pair) -> FrameOutput:
        """Process one frame: a ``StereoPair`` (its left image is used; its right image is
        ignored) or anything with ``left``, ``timestamp``, ``index`` and optional ``gt``."""
        tm = dict.fromkeys(STAGES, 0.0)
        t_all = time.perf_counter()
        cfg = self.cfg
        frame = Frame.from_images(pair.left, None, index=pair.index, timestamp=pair.timestamp,
                                  levels=cfg.base.levels)
        if frame.shape != (self.size[1], self.size[0]):
            raise InputError(f"frame {pair.index} has shape {frame.shape}; the camera says "
                             f"{(self.size[1], self.size[0])}")
        gt_depth = None
        if getattr(pair, "gt", None) is not None and getattr(pair.gt, "depth", None) is not None:
            gt_depth = np.asarray(pair.gt.depth)
        out = FrameOutput(pair.index, pair.timestamp, False, None, False, False, tm)
        self._n_frames += 1

        if self.kf is None:
            t0 = time.perf_counter()
            kf = Keyframe.empty(0, frame, self.T_world_cam0)
            self._random_init(kf)
            tm["keyframe_creation"] = time.perf_counter() - t0
            if kf.n_valid >= MIN_KF_POINTS:
                self.keyframes.append(kf)
                self.kf_frame[kf.id] = frame.index
                self.kf = kf
                if gt_depth is not None:
                    self._gt_depth[kf.id] = gt_depth
                self.records.append(_Record(pair.index, pair.timestamp, True, kf.id, np.eye(4)))
                out.tracked, out.new_keyframe = True, True
                out.T_world_cam = rigid_part(kf.T_world_kf)
            else:
                self.records.append(_Record(pair.index, pair.timestamp, False))
            return self._finish(out, tm, t_all)

        # ---- tracking on SE(3) against the current keyframe
        t0 = time.perf_counter()
        kf = self.kf
        steps = self._since_tracked + 1
        T_pred = self._predict(steps)
        res = track(self._ref(kf), frame.levels, se3_inverse(T_pred), cfg.base.tracker)
        young = kf.id == 0 and kf.n_tracked < cfg.init_frames
        accepted = res.ok or (young and not res.diverged)
        if not accepted and cfg.base.hypotheses:
            for T_try in (self._T_kf_last, self._T_kf_last @ se3_exp(0.5 * se3_log(self._V))):
                r = track(self._ref(kf), frame.levels, se3_inverse(T_try), cfg.base.tracker)
                if r.ok:
                    res, accepted = r, True
                    break
        tm["tracking"] = time.perf_counter() - t0
        if not accepted:
            self.lost = True
            self._since_tracked += 1
            self.records.append(_Record(pair.index, pair.timestamp, False))
            return self._finish(out, tm, t_all)
        self.lost = False
        self._since_tracked = 0
        out.track = res
        T_kf_frame = se3_inverse(res.T_frame_ref)
        step = se3_inverse(self._T_kf_last) @ T_kf_frame
        self._V = step if steps == 1 else se3_exp(se3_log(step) / steps)
        self._T_kf_last = T_kf_frame
        kf.n_tracked += 1

        score = keyframe_score(T_kf_frame[:3, 3], kf.mean_idepth, res.usage,
                               cfg.base.kf_dist_weight, cfg.base.kf_usage_weight)
        if score > self._threshold() and kf.n_tracked >= cfg.kf_min_frames and res.ok:
            t0 = time.perf_counter()
            new = Keyframe.empty(len(self.keyframes), frame, kf.T_world_kf @ T_kf_frame)
            n = DF.propagate(kf, new, res.T_frame_ref, self.intr, cfg.base.depth)
            m = new.mean_idepth
            ok_new = n >= MIN_KF_POINTS and np.isfinite(m) and 1e-3 < m < 1e3
            if ok_new:
                _scale_depth(new, 1.0 / m)  # mean inverse depth 1 (LSD-SLAM's rescaleFactor)
                new.T_world_kf = clean_sim3(kf.T_world_kf @ _sim3(T_kf_frame[:3, :3], T_kf_frame[:3, 3], 1.0 / m))
            tm["keyframe_creation"] = time.perf_counter() - t0
            if ok_new:
                self.keyframes.append(new)
                self.kf_frame[new.id] = frame.index
                self.parent[new.id] = kf.id
                if gt_depth is not None:
                    self._gt_depth[new.id] = gt_depth
                t0 = time.perf_counter()
                self._finish_keyframe(kf)
                tm["graph_optimisation"] = time.perf_counter() - t0
                self._retire_state(kf)
                self.kf = new
                self._T_kf_last = np.eye(4)
                self._V = self._V.copy()
                self._V[:3, 3] /= m  # the motion prior in the new keyframe's units
                out.new_keyframe = True
                self.records.append(_Record(pair.index, pair.timestamp, True, new.id, np.eye(4)))
                out.tracked = True
                out.T_world_cam = rigid_part(new.T_world_kf)
                return self._finish(out, tm, t_all)
        t0 = time.perf_counter()
        DF.observe_frame(kf, frame, res.T_frame_ref, self.intr, cfg.base.depth, res.residual)
        tm["depth_update"] = time.perf_counter() - t0
        self.records.append(_Record(pair.index, pair.timestamp, True, kf.id, T_kf_frame))
        out.tracked = True
        out.T_world_cam = rigid_part(kf.T_world_kf @ T_kf_frame)
        return self._finish(out, tm, t_all)

    def _retire_state(self, kf: Keyframe) -> None:
        """A finished keyframe is retired (:meth:`~stereoslam.slam.direct.keyframe.Keyframe.retire`):
        its pixel state goes, its cloud points and, in SLAM mode, its tracking data (later Sim(3)
        alignments read them) move to a temporary file, so memory does not grow with the run."""
        kf.retire(self._spill, *self.intr, max_var=self.cfg.base.max_point_var,
                  min_level=self.cfg.base.tracker.min_level, keep_tracking=self.graph is not None)

    def current_idepth_error(self, gt_depth) -> dict:
        """:func:`idepth_error` of the current keyframe."""
        if self.kf is None:
            raise InputError("no keyframe yet")
        return idepth_error(self.kf, gt_depth)

    # ------------------------------------------------------------------ results
    def finalize(self) -> None:
        """Finish the current keyframe (its graph edge and loop closures in SLAM mode)."""
        if self.kf is not None and (self.graph is None or self.kf.id not in self.graph.poses):
            self._finish_keyframe(self.kf)

    @property
    def _max_point_var(self) -> float:
        return self.cfg.base.max_point_var

    def _rigid(self, T: np.ndarray) -> np.ndarray:
        """Rigid poses out (the map holds similarities: the keyframe poses' rigid parts)."""
        return rigid_part(T)

    def _before_result(self) -> None:
        self.finalize()

    def last_scale_error(self, ref_id: int = 0) -> float | None:
        """:meth:`scale_error` of the last keyframe with ground-truth depth against keyframe
        ``ref_id`` (the first by default)."""
        ids = sorted(self.kf_metric)
        if len(ids) < 2:
            return None
        return self.scale_error(ids[-1], ref_id)


NO_INTRINSICS = ("monocular VO (--mono) needs the camera intrinsics (f, cx, cy); the source gives no "
                 "calibration: give a rig or calibration file with --rig")


def run_mono_vo(source, config: MonoConfig | None = None, *, max_frames: int | None = None, T_world_cam0=None,
                progress=None, cloud_path=None, system_out: list | None = None) -> VOResult:
    """Run the monocular direct VO (or SLAM, ``config.slam``) over the left images of a source.

    Parameters
    ----------
    source : str or iterable of StereoPair
        As for :func:`stereoslam.slam.direct.system.run_vo`; only the left images are used and
        the pairs' ``rig`` gives the intrinsics.
    config : MonoConfig
    max_frames, T_world_cam0, progress, cloud_path
        As for :func:`~stereoslam.slam.direct.system.run_vo`.
    system_out : list, optional
        The :class:`MonoDirectSLAM` is appended to it (diagnostics: scale errors).

    Returns
    -------
    VOResult
        Rigid poses in an arbitrary scale (compare after a Sim(3) alignment).

    Raises
    ------
    InputError
        The source gives no calibration, no frames, or ``max_frames < 1``.
    """
    cfg = config or MonoConfig()
    if not isinstance(cfg, MonoConfig):
        raise InputError(f"config must be a MonoConfig; got {type(cfg).__name__}")

    def make(rig):
        system = MonoDirectSLAM(rig, cfg, T_world_cam0)
        if system_out is not None:
            system_out.append(system)
        return system

    return run_system(source, make, NO_INTRINSICS, max_frames=max_frames, progress=progress, cloud_path=cloud_path)

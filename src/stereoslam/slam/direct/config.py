"""Frozen configuration of the semi-dense direct VO/SLAM, with LSD-SLAM's defaults.

Sources of the defaults: tum-vision/lsd_slam ``settings.h``/``settings.cpp``
(``DenseDepthTrackerSettings``, ``minUseGrad = 5``, ``cameraPixelNoise2 = 4*4``,
``KFDistWeight = 4``, ``KFUsageWeight = 3``, ``maxLoopClosureCandidates = 10``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from stereoslam._validate import KERNEL_INT_MAX, check_bool, check_choice, check_float, check_int
from stereoslam.errors import ConfigError

__all__ = ["TrackerConfig", "DepthConfig", "VOConfig"]

#: pyramid levels at most (level 15 of a 65536-pixel-wide image is 2 pixels wide)
MAX_LEVELS = 16
#: Levenberg-Marquardt iterations per level at most
MAX_ITERATIONS = 10_000


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise ConfigError(msg)


def _check_limits(name: str, v) -> None:
    _check(isinstance(v, tuple | list) and len(v) == 2,
           f"{name} must be two grey levels (low, high); got {v!r}")
    check_float(f"{name}[0]", v[0], -1e9, 1e9)
    check_float(f"{name}[1] (> {name}[0])", v[1], float(v[0]), 1e9, lo_open=True)


@dataclass(frozen=True)
class TrackerConfig:
    """Direct SE(3) image alignment by Levenberg-Marquardt (LSD-SLAM ``SE3Tracker``).

    Attributes
    ----------
    min_level, max_level : int
        Tracking runs coarse to fine from ``max_level`` (4) down to ``min_level`` (1).
    max_iterations : tuple of int
        Maximum LM iterations indexed by pyramid level (level 0 first): (5, 20, 50, 100, 100).
    convergence_eps : float
        A level stops when an accepted step has ``error / last_error > convergence_eps`` (0.999).
    step_size_min : float
        ... or when a rejected step has ``|inc|^2 <= step_size_min`` (1e-8).
    lambda_success_fac, lambda_fail_fac : float
        LM schedule: on success ``lambda <= 0.2 -> 0`` else ``lambda *= 0.5``; on failure
        ``lambda == 0 -> 0.2`` else ``lambda *= 2 ** tries``.
    sigma_i2 : float
        Photometric noise variance ``sigma_I^2`` (16, grey levels squared).
    huber_delta : float
        LSD-SLAM's ``huber_d`` (3); the normalised residual is Huber-weighted at ``huber_d / 2``.
    var_weight : float
        Weight of the inverse-depth variance in the residual variance (1).
    min_good_per_all, min_good_per_good_bad, min_good_per_all_absmin : float
        Tracking is lost when good points / pixels of ``min_level`` < 0.04, or
        good / (good + bad) < 0.5; a level diverges when fewer than 0.01 of its pixels warp.
    affine : bool
        Estimate the frame's gain ``a`` and offset ``b`` (``I_kf ~ a I_frame + b``) jointly
        with the pose (Engel, Stueckler and Cremers, IROS 2015) (True).
    exposure_limits : (float, float)
        Frame pixels whose intensity is not strictly inside these grey levels (under- or
        over-exposed) are left out of tracking ((5, 250)).
    max_points : int
        At most this many keyframe points per pyramid level, evenly spaced in row-major order
        (0 = all): bounds the cost of tracking on large images (12000).
    """

    min_level: int = 1
    max_level: int = 4
    max_iterations: tuple = (5, 20, 50, 100, 100)
    convergence_eps: float = 0.999
    step_size_min: float = 1e-8
    lambda_success_fac: float = 0.5
    lambda_fail_fac: float = 2.0
    sigma_i2: float = 16.0
    huber_delta: float = 3.0
    var_weight: float = 1.0
    min_good_per_all: float = 0.04
    min_good_per_good_bad: float = 0.5
    min_good_per_all_absmin: float = 0.01
    affine: bool = True
    exposure_limits: tuple = (5.0, 250.0)
    max_points: int = 12000

    def __post_init__(self):
        check_int("min_level", self.min_level, 0, MAX_LEVELS - 1)
        check_int("max_level (>= min_level)", self.max_level, self.min_level, MAX_LEVELS - 1)
        _check(isinstance(self.max_iterations, tuple | list),
               f"max_iterations must be a tuple of iteration counts, one per level; got {self.max_iterations!r}")
        _check(len(self.max_iterations) > self.max_level,
               f"max_iterations needs an entry per level up to {self.max_level}; "
               f"got {len(self.max_iterations)}")
        for i, n in enumerate(self.max_iterations):
            check_int(f"max_iterations[{i}]", n, 0, MAX_ITERATIONS)
        check_float("convergence_eps", self.convergence_eps, 0.0, 1.0, lo_open=True)
        check_float("step_size_min", self.step_size_min, 0.0)
        check_float("lambda_success_fac", self.lambda_success_fac, 0.0, 1.0, lo_open=True, hi_open=True)
        check_float("lambda_fail_fac", self.lambda_fail_fac, 1.0, lo_open=True)
        check_float("sigma_i2", self.sigma_i2, 0.0, lo_open=True)
        check_float("huber_delta", self.huber_delta, 0.0, lo_open=True)
        check_float("var_weight", self.var_weight, 0.0)
        for name in ("min_good_per_all", "min_good_per_good_bad", "min_good_per_all_absmin"):
            check_float(name, getattr(self, name), 0.0, 1.0)
        check_bool("affine", self.affine)
        check_int("max_points", self.max_points, 0, KERNEL_INT_MAX)
        _check_limits("exposure_limits", self.exposure_limits)


@dataclass(frozen=True)
class DepthConfig:
    """Semi-dense inverse-depth filter (Engel et al. ICCV 2013, LSD-SLAM ``DepthMap``).

    Attributes
    ----------
    min_use_grad : float
        Pixels need ``max 3x3 |grad| >= min_use_grad`` (5).
    min_depth : float
        Nearest depth searched, metres (0.05).
    max_var : float
        Initial / maximal inverse-depth variance (0.5^2 = 0.25); larger -> dropped.
    epl_var_fac : float
        Search ``idepth +- epl_var_fac * sigma`` (2).
    max_epl_length, min_epl_length : float
        Temporal-stereo search segment clipped to [3, 30] px.
    max_error_stereo : float
        SSD over the 5 samples above which matching fails (1300).
    min_distance_error : float
        Ambiguous when the second best SSD < 1.5 x the best.
    succ_var_inc, fail_var_inc : float
        Variance x1.01 before each EKF update; x1.1 after a failure.
    validity_inc, validity_dec, validity_initial, validity_max, validity_max_variable : float
        Validity counters (5, 5, 5, 5, 250).
    val_sum_min_keep : float
        Minimal 5x5 validity sum to keep a hypothesis in regularisation (24; divided by
        ``b`` when one pixel per ``b x b`` cell is selected).
    reg_dist_var : float
        Regularisation distance variance (0.075^2).
    subpixel : bool
        Subpixel matching along the epipolar line.
    skip_frames : float
        After an update with a search segment shorter than ``min_epl_length`` the pixel waits
        this many frames (x3 below half of it) before its next observation (LSD-SLAM: 3).
    stereo_search_length : float
        Static stereo: length of the searched epipolar segment, pixels of level 0, i.e. the
        continuous disparities ``[0, stereo_search_length]`` (64). A dense initialisation
        (``stereo_init`` a dense method) searches the integer disparities
        ``[0, stereo_search_length)``, the project's half-open range.
    stereo_passes : int
        Static stereo observations fused into each new keyframe (the first creates
        hypotheses, the next refine them) (2).
    init_variance_gt : float
        Inverse-depth variance of a ground-truth / given depth initialisation (0.01^2).
    disparity_sigma : float
        Disparity noise (px) assumed when a keyframe is initialised from a dense disparity map.
    exposure_limits : (float, float)
        Keyframe pixels whose intensity is not strictly inside these grey levels (under- or
        over-exposed) get no hypothesis ((5, 250)).
    static_stereo : {"rectified", "line"}
        Static stereo of a rectified rig: "rectified" = zero-mean SSD patch search along the
        image row, coarse (level 1, 5x5) to fine (level 0, 7x3, sub-pixel parabola), with a
        per-pixel variance, fused with the propagated hypotheses, cost in proportion to the
        selected pixels (:func:`._kernels.static_stereo_rectified`); "line" = LSD-SLAM's
        five-sample epipolar line search (``stereo_passes`` observations).
    stereo_uniqueness : float
        "rectified": the best non-adjacent other disparity must cost at least this many times
        the best (1.1).
    select_block : int
        Pixel selection: 1 = every candidate (LSD-SLAM), ``b > 1`` = the strongest-gradient
        candidate of each ``b x b`` cell, 0 = automatic (1, or 2 for images wider than 800 px,
        whose level-1 tracking points then come from one pixel per 2x2 block) (0).
    """

    min_use_grad: float = 5.0
    min_depth: float = 0.05
    max_var: float = 0.25
    epl_var_fac: float = 2.0
    max_epl_length: float = 30.0
    min_epl_length: float = 3.0
    max_error_stereo: float = 1300.0
    min_distance_error: float = 1.5
    succ_var_inc: float = 1.01
    fail_var_inc: float = 1.1
    validity_inc: float = 5.0
    validity_dec: float = 5.0
    validity_initial: float = 5.0
    validity_max: float = 5.0
    validity_max_variable: float = 250.0
    val_sum_min_keep: float = 24.0
    reg_dist_var: float = 0.075 ** 2
    subpixel: bool = True
    skip_frames: float = 3.0
    stereo_search_length: float = 64.0
    stereo_passes: int = 2
    init_variance_gt: float = 0.01 ** 2
    disparity_sigma: float = 0.5
    exposure_limits: tuple = (5.0, 250.0)
    static_stereo: str = "rectified"
    stereo_uniqueness: float = 1.1
    select_block: int = 0

    def __post_init__(self):
        check_float("min_use_grad", self.min_use_grad, 0.0)
        check_float("min_depth (m)", self.min_depth, 0.0, lo_open=True)
        check_float("max_var", self.max_var, 0.0, lo_open=True)
        check_float("epl_var_fac", self.epl_var_fac, 0.0, lo_open=True)
        check_float("min_epl_length", self.min_epl_length, 0.0, lo_open=True)
        check_float("max_epl_length (>= min_epl_length)", self.max_epl_length, self.min_epl_length, 1e4)
        check_float("max_error_stereo", self.max_error_stereo, 0.0, lo_open=True)
        check_float("min_distance_error", self.min_distance_error, 1.0)
        check_float("succ_var_inc", self.succ_var_inc, 1.0)
        check_float("fail_var_inc", self.fail_var_inc, 1.0)
        check_float("skip_frames", self.skip_frames, 0.0)
        check_float("stereo_search_length (px)", self.stereo_search_length, 3.0, 1e4)
        check_int("stereo_passes", self.stereo_passes, 1, 100)
        for name in ("validity_inc", "validity_dec", "validity_initial", "validity_max", "validity_max_variable",
                     "val_sum_min_keep"):
            check_float(name, getattr(self, name), 0.0)
        check_float("reg_dist_var", self.reg_dist_var, 0.0, lo_open=True)
        check_float("init_variance_gt", self.init_variance_gt, 0.0, lo_open=True)
        check_float("disparity_sigma", self.disparity_sigma, 0.0, lo_open=True)
        check_bool("subpixel", self.subpixel)
        _check_limits("exposure_limits", self.exposure_limits)
        check_choice("static_stereo", self.static_stereo, ("rectified", "line"))
        check_float("stereo_uniqueness", self.stereo_uniqueness, 1.0)
        check_int("select_block", self.select_block, 0, 16)


_STEREO_INIT = ("line", "sgm", "sad", "gt")


@dataclass(frozen=True)
class VOConfig:
    """The whole direct stereo VO / SLAM system.

    Attributes
    ----------
    tracker : TrackerConfig
    depth : DepthConfig
    levels : int
        Pyramid levels (5); with ``auto_levels`` the most that are built.
    auto_levels : bool
        Choose the pyramid from the image width: tracking starts on the coarsest level at least
        ``min_coarse_width`` pixels wide (so 40-80 px: 5 levels at 1241 px, 4 at 320 px), at
        most ``tracker.max_level`` (True).
    min_coarse_width : int
        See ``auto_levels`` (40).
    stereo_init : {"line", "sgm", "sad", "gt"}
        How a keyframe gets static-stereo depth: "line" = LSD-SLAM's epipolar line search along
        the rectified rows of the right image (semi-dense, with its variance); "sgm"/"sad" = the
        project's dense matcher ``stereoslam.stereo.dense.compute_disparity``; "gt" = the
        source's ground-truth depth (tests, upper bound). With "line" a new keyframe gets the
        previous keyframe's propagated depth fused with static stereo; with the others its
        depth is set from that source alone.
    kf_dist_weight, kf_usage_weight : float
        Keyframe score ``|t * mean_idepth|^2 w_dist^2 + (1 - usage)^2 w_usage^2`` (4, 3).
    kf_initial_phase : int
        LSD-SLAM's INITIALIZATION_PHASE_COUNT (5): the threshold
        ``min(0.2 + 0.8 n_kf / 5, 1)`` is scaled by 0.7 while fewer keyframes exist.
    motion_model : bool
        Predict the next pose by constant velocity (else: the last pose).
    hypotheses : bool
        When tracking from the prediction fails (or leaves a residual above
        ``hypothesis_residual`` times the last frame's), also try the last pose, half and
        twice the predicted motion, and keep the best result that passes (True). On the
        first tracked frame, whose motion nothing predicts, also moves along the optical axis
        of +-5 and +-10 % of the keyframe's mean depth (a camera that starts at speed).
    hypothesis_residual : float
        See ``hypotheses`` (1.5).
    kf_min_frames : int
        Frames tracked on a keyframe before the next may be taken (LSD-SLAM's
        ``MIN_NUM_MAPPED`` = 5); with static stereo at each keyframe a smaller value lets
        fast motion (1 m per frame on a road) take keyframes in time (2).
    reloc_candidates : int
        Recent keyframes tried when relocalising (5).
    reloc_min_good : float
        A relocalisation is accepted when good / (good + bad) exceeds this (LSD-SLAM's
        ``relocalizationTH`` = 0.7) besides the tracking tests.
    slam : bool
        Keyframe pose graph with loop closure.
    sim3 : bool
        Pose graph on Sim(3) (a monocular mode) instead of SE(3).
    loop_candidates : int
        Loop-closure candidates tried per new keyframe (LSD-SLAM: 10).
    loop_min_gap : int
        Candidates must be at least this many keyframes older (5).
    loop_max_dist_factor : float
        Candidate when ``|t_ij| * mean_idepth < loop_max_dist_factor`` ...
    loop_max_angle_deg : float
        ... and the viewing directions differ by less than this.
    loop_max_inconsistency : float
        Forward/backward alignment must agree: ``|log(T_ij T_ji)|`` translation (m) < this ...
    loop_max_inconsistency_deg : float
        ... and rotation below this many degrees.
    odometry_sigmas : tuple
        Pose-graph edge noise ``(sigma_t m, sigma_r rad)`` of keyframe-to-keyframe edges.
    loop_sigmas : tuple
        The same for loop-closure edges (with a Huber kernel).
    edge_information : {"fixed", "hessian"}
        Pose-graph edge weights: the fixed sigmas above, or the tracking Hessian
        ``J^T W J`` of the alignment that produced the edge (times ``hessian_scale``).
    hessian_scale : float
        Factor on the Hessian (pixel residuals are correlated, so the raw Hessian is
        over-confident; only the ratio between edges matters without other factors).
    max_point_var : float
        Inverse-depth variance limit of points exported to the cloud.
    calibrate_doffs : bool
        Self-calibrate the rig's disparity offset (a right principal point off by a fraction of
        a pixel or more, which bends the depth of far points and so the scale of the motion)
        from the static stereo of consecutive keyframes under the tracked motion
        (:mod:`.disparity_offset`); static stereo then uses the estimate instead of
        ``rig.doffs``, and what was tracked before against depth of another offset is rescaled
        to it (keyframe poses, frame poses, odometry edges) (True).
    doffs_max_sigma : float
        The estimate is used once its (cluster-robust) standard error is at most this many
        pixels, and only where it differs significantly from 0 (0.25).
    """

    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    depth: DepthConfig = field(default_factory=DepthConfig)
    levels: int = 5
    auto_levels: bool = True
    min_coarse_width: int = 40
    stereo_init: str = "line"
    kf_dist_weight: float = 4.0
    kf_usage_weight: float = 3.0
    kf_initial_phase: int = 5
    motion_model: bool = True
    hypotheses: bool = True
    hypothesis_residual: float = 1.5
    kf_min_frames: int = 2
    reloc_candidates: int = 5
    reloc_min_good: float = 0.7
    slam: bool = False
    sim3: bool = False
    loop_candidates: int = 10
    loop_min_gap: int = 5
    loop_max_dist_factor: float = 0.6
    loop_max_angle_deg: float = 40.0
    loop_max_inconsistency: float = 0.02
    loop_max_inconsistency_deg: float = 1.0
    odometry_sigmas: tuple = (0.005, 0.002)
    loop_sigmas: tuple = (0.005, 0.002)
    edge_information: str = "hessian"
    hessian_scale: float = 1e-2
    max_point_var: float = 0.01
    calibrate_doffs: bool = True
    doffs_max_sigma: float = 0.25

    def __post_init__(self):
        _check(isinstance(self.tracker, TrackerConfig),
               f"tracker must be a TrackerConfig; got {type(self.tracker).__name__}")
        _check(isinstance(self.depth, DepthConfig), f"depth must be a DepthConfig; got {type(self.depth).__name__}")
        check_int(f"levels (> tracker.max_level = {self.tracker.max_level})", self.levels,
                  self.tracker.max_level + 1, MAX_LEVELS)
        check_choice("stereo_init", self.stereo_init, _STEREO_INIT)
        check_float("kf_dist_weight", self.kf_dist_weight, 0.0)
        check_float("kf_usage_weight", self.kf_usage_weight, 0.0)
        check_int("kf_initial_phase", self.kf_initial_phase, 1, KERNEL_INT_MAX)
        check_float("doffs_max_sigma (px)", self.doffs_max_sigma, 0.0, lo_open=True)
        for name in ("motion_model", "slam", "sim3", "auto_levels", "hypotheses", "calibrate_doffs"):
            check_bool(name, getattr(self, name))
        check_int("min_coarse_width (px)", self.min_coarse_width, 4, KERNEL_INT_MAX)
        check_float("hypothesis_residual", self.hypothesis_residual, 1.0)
        check_int("kf_min_frames", self.kf_min_frames, 1, KERNEL_INT_MAX)
        check_int("reloc_candidates", self.reloc_candidates, 1, KERNEL_INT_MAX)
        check_float("reloc_min_good", self.reloc_min_good, 0.0, 1.0)
        check_int("loop_candidates", self.loop_candidates, 0, KERNEL_INT_MAX)
        check_int("loop_min_gap", self.loop_min_gap, 1, KERNEL_INT_MAX)
        check_float("loop_max_dist_factor", self.loop_max_dist_factor, 0.0, lo_open=True)
        check_float("loop_max_angle_deg", self.loop_max_angle_deg, 0.0, 180.0, lo_open=True)
        check_float("loop_max_inconsistency", self.loop_max_inconsistency, 0.0)
        check_float("loop_max_inconsistency_deg", self.loop_max_inconsistency_deg, 0.0)
        for name in ("odometry_sigmas", "loop_sigmas"):
            v = getattr(self, name)
            _check(isinstance(v, tuple | list) and len(v) == 2,
                   f"{name} must be two positive numbers (translation m, rotation rad); got {v!r}")
            for i, x in enumerate(v):
                check_float(f"{name}[{i}]", x, 0.0, lo_open=True)
        check_float("max_point_var", self.max_point_var, 0.0, lo_open=True)
        check_choice("edge_information", self.edge_information, ("fixed", "hessian"))
        check_float("hessian_scale", self.hessian_scale, 0.0, lo_open=True)

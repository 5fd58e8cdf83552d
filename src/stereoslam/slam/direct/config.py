"""Frozen configuration of the semi-dense direct VO/SLAM, with LSD-SLAM's defaults.

Sources of the defaults: tum-vision/lsd_slam ``settings.h``/``settings.cpp``
(``DenseDepthTrackerSettings``, ``minUseGrad = 5``, ``cameraPixelNoise2 = 4*4``,
``KFDistWeight = 4``, ``KFUsageWeight = 3``, ``maxLoopClosureCandidates = 10``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from stereoslam.errors import ConfigError

__all__ = ["TrackerConfig", "DepthConfig", "VOConfig"]


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise ConfigError(msg)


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

    def __post_init__(self):
        _check(0 <= self.min_level <= self.max_level,
               f"need 0 <= min_level <= max_level; got {self.min_level}, {self.max_level}")
        _check(len(self.max_iterations) > self.max_level,
               f"max_iterations needs an entry per level up to {self.max_level}; "
               f"got {len(self.max_iterations)}")
        _check(all(int(i) >= 0 for i in self.max_iterations), "max_iterations must be >= 0")
        _check(0 < self.convergence_eps <= 1, f"convergence_eps must be in (0, 1]; got {self.convergence_eps}")
        _check(self.step_size_min >= 0, f"step_size_min must be >= 0; got {self.step_size_min}")
        _check(0 < self.lambda_success_fac < 1, "lambda_success_fac must be in (0, 1)")
        _check(self.lambda_fail_fac > 1, "lambda_fail_fac must be > 1")
        _check(self.sigma_i2 > 0, f"sigma_i2 must be > 0; got {self.sigma_i2}")
        _check(self.huber_delta > 0, f"huber_delta must be > 0; got {self.huber_delta}")
        _check(self.var_weight >= 0, f"var_weight must be >= 0; got {self.var_weight}")
        for name in ("min_good_per_all", "min_good_per_good_bad", "min_good_per_all_absmin"):
            v = getattr(self, name)
            _check(0 <= v <= 1, f"{name} must be in [0, 1]; got {v}")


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
        Minimal 5x5 validity sum to keep a hypothesis in regularisation (24).
    reg_dist_var : float
        Regularisation distance variance (0.075^2).
    subpixel : bool
        Subpixel matching along the epipolar line.
    skip_frames : float
        After an update with a search segment shorter than ``min_epl_length`` the pixel waits
        this many frames (x3 below half of it) before its next observation (LSD-SLAM: 3).
    stereo_max_disparity : float
        Static stereo: longest searched disparity, pixels of level 0 (64).
    stereo_passes : int
        Static stereo observations fused into each new keyframe (the first creates
        hypotheses, the next refine them) (2).
    init_variance_gt : float
        Inverse-depth variance of a ground-truth / given depth initialisation (0.01^2).
    disparity_sigma : float
        Disparity noise (px) assumed when a keyframe is initialised from a dense disparity map.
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
    stereo_max_disparity: float = 64.0
    stereo_passes: int = 2
    init_variance_gt: float = 0.01 ** 2
    disparity_sigma: float = 0.5

    def __post_init__(self):
        _check(self.min_use_grad >= 0, f"min_use_grad must be >= 0; got {self.min_use_grad}")
        _check(self.min_depth > 0, f"min_depth must be > 0 m; got {self.min_depth}")
        _check(self.max_var > 0, f"max_var must be > 0; got {self.max_var}")
        _check(self.epl_var_fac > 0, f"epl_var_fac must be > 0; got {self.epl_var_fac}")
        _check(0 < self.min_epl_length <= self.max_epl_length,
               f"need 0 < min_epl_length <= max_epl_length; got {self.min_epl_length}, {self.max_epl_length}")
        _check(self.max_error_stereo > 0, "max_error_stereo must be > 0")
        _check(self.min_distance_error >= 1, "min_distance_error must be >= 1")
        _check(self.succ_var_inc >= 1 and self.fail_var_inc >= 1, "variance increase factors must be >= 1")
        _check(self.skip_frames >= 0, f"skip_frames must be >= 0; got {self.skip_frames}")
        _check(self.stereo_max_disparity >= 3, f"stereo_max_disparity must be >= 3 px; got {self.stereo_max_disparity}")
        _check(int(self.stereo_passes) >= 1, f"stereo_passes must be >= 1; got {self.stereo_passes}")
        _check(self.init_variance_gt > 0, "init_variance_gt must be > 0")
        _check(self.disparity_sigma > 0, "disparity_sigma must be > 0")


_STEREO_INIT = ("line", "sgm", "sad", "gt")


@dataclass(frozen=True)
class VOConfig:
    """The whole direct stereo VO / SLAM system.

    Attributes
    ----------
    tracker : TrackerConfig
    depth : DepthConfig
    levels : int
        Pyramid levels (5).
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
    """

    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    depth: DepthConfig = field(default_factory=DepthConfig)
    levels: int = 5
    stereo_init: str = "line"
    kf_dist_weight: float = 4.0
    kf_usage_weight: float = 3.0
    kf_initial_phase: int = 5
    motion_model: bool = True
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

    def __post_init__(self):
        _check(isinstance(self.tracker, TrackerConfig), "tracker must be a TrackerConfig")
        _check(isinstance(self.depth, DepthConfig), "depth must be a DepthConfig")
        _check(self.levels > self.tracker.max_level,
               f"levels ({self.levels}) must exceed tracker.max_level ({self.tracker.max_level})")
        _check(self.stereo_init in _STEREO_INIT,
               f"stereo_init must be one of {_STEREO_INIT}; got {self.stereo_init!r}")
        _check(self.kf_dist_weight >= 0 and self.kf_usage_weight >= 0, "keyframe weights must be >= 0")
        _check(self.kf_initial_phase >= 1, "kf_initial_phase must be >= 1")
        _check(self.reloc_candidates >= 1, "reloc_candidates must be >= 1")
        _check(0 <= self.reloc_min_good <= 1, "reloc_min_good must be in [0, 1]")
        _check(self.loop_candidates >= 0, "loop_candidates must be >= 0")
        _check(self.loop_min_gap >= 1, "loop_min_gap must be >= 1")
        _check(self.loop_max_dist_factor > 0, "loop_max_dist_factor must be > 0")
        _check(0 < self.loop_max_angle_deg <= 180, "loop_max_angle_deg must be in (0, 180]")
        _check(len(self.odometry_sigmas) == 2 and min(self.odometry_sigmas) > 0,
               f"odometry_sigmas must be two positive numbers; got {self.odometry_sigmas}")
        _check(len(self.loop_sigmas) == 2 and min(self.loop_sigmas) > 0,
               f"loop_sigmas must be two positive numbers; got {self.loop_sigmas}")
        _check(self.max_point_var > 0, "max_point_var must be > 0")
        _check(self.edge_information in ("fixed", "hessian"),
               f"edge_information must be 'fixed' or 'hessian'; got {self.edge_information!r}")
        _check(self.hessian_scale > 0, "hessian_scale must be > 0")

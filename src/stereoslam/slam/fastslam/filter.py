"""FastSLAM 1.0 and 2.0 with 3-D stereo point landmarks (Kalomiros and Lygouras's host-side SLAM).

Model
-----
* **Robot**: each particle holds ``T_world_base`` (4x4). Its uncertainty lives in a right
  perturbation ``T Exp(S delta)`` of the base frame: ``delta = (rho_x, rho_y, phi_z)`` for the
  planar robot (``dof=3``; a planar start pose stays exactly planar) or the full twist
  ``(rho, phi)`` (``dof=6``).
* **Motion**: odometry ``(v, omega)`` over ``dt`` is the exact circular arc
  ``T <- T Exp(xi)``, ``xi = (v dt, 0, 0, 0, 0, omega dt)``, followed by the noise
  ``Exp(S eps)``, ``eps ~ N(0, R)``. ``R`` comes from the wheel model of
  :mod:`stereoslam.sim.odometry`: each wheel speed ``v -/+ omega b / 2`` has relative standard
  deviation ``odom_noise_frac``, giving ``var(v)``, ``var(omega)`` and their covariance, plus the
  floors ``sigma_v_min``, ``sigma_omega_min`` and a lateral slip ``sigma_lateral`` (all per second,
  multiplied by ``dt``). Incremental poses ``T_prev_cur`` (e.g. from visual odometry) may be given
  instead, with ``xi = Log(T_prev_cur)``.
* **Landmarks**: 3-D world points with a 3x3 EKF per particle.
* **Measurement**: ``z = h(m, T) = (f X/Z + cx, f Y/Z + cy, f B/Z)`` for the landmark in the
  left-camera frame ``(X, Y, Z) = (T T_base_cam)^-1 m``, with noise ``Qz``. The pixel noise is
  independent on ``u_left``, ``v`` and ``u_right`` (``pixel_sigma`` each), so ``d = u_l - u_r``
  has variance ``2 sigma^2`` and covariance ``sigma^2`` with ``u``:
  ``Qz = sigma^2 [[1, 0, 1], [0, 1, 0], [1, 0, 2]]`` (``disparity_sigma`` overrides the disparity
  part with an independent ``sigma_d``).

Filters (Montemerlo et al. 2002, 2003; Probabilistic Robotics Tables 13.1-13.3)
------------------------------------------------------------------------------
* **1.0**: sample the pose from the motion model; for each observation update the landmark EKF
  and multiply the weight by ``N(z; zhat, Hm P Hm^T + Qz)``.
* **2.0**: the observations of known landmarks are folded into the pose proposal one after the
  other (``Sx <- (Hx^T Sz^-1 Hx + Sx^-1)^-1``, ``mu <- mu + Sx Hx^T Sz^-1 (z - zhat)``,
  ``Sz = Qz + Hm P Hm^T``, relinearised at the current proposal mean), the pose is **sampled**
  from ``N(mu, Sx)``, the landmark EKFs are updated at the sampled pose, and the weight is the
  product of the sequential predictive densities ``N(z; zhat, Hx Sx Hx^T + Sz)`` - the marginal
  likelihood of the frame given the previous pose (Table 13.3's ``L`` for one observation).
* **New landmarks** are triangulated at the sampled pose with ``P = G Qz G^T`` and weigh
  ``p0`` (``new_landmark_log_weight``; default: the density of a measurement at the new-landmark
  threshold, ``-0.5 (new_landmark_chi2 + log det(2 pi Qz))``).
* **Association**: ``"known"`` uses the observation ids. ``"ml"`` is per-particle maximum
  likelihood: candidates are landmarks of that particle whose prediction lies within
  ``search_radius_px`` of the observation (and, with descriptors, within
  ``descriptor_max_distance`` bits); the one with the largest likelihood wins when its squared
  Mahalanobis distance is below ``gate_chi2``; if none is below ``new_landmark_chi2`` the
  observation starts a new landmark; in between it is ignored. Each landmark takes at most one
  observation per frame.
* **Existence counter** (Montemerlo 2002, "negative evidence"): a landmark starts at 1, gains 1
  per observation and loses 1 per frame in which it is predicted inside the image (``margin_px``
  from the border, disparity >= ``min_valid_disparity``) but not observed; below 0 it is removed.
* **Resampling**: low-variance (systematic) resampling when ``N_eff = 1 / sum w^2`` falls below
  ``resample_threshold * N``.

Memory: the maps of all particles live in one landmark pool with reference counts; after
resampling duplicated particles share their landmarks and a landmark is copied only when a
particle writes to it (copy-on-write). Each particle keeps only a table of 4-byte pool indices and
counters, so per step the memory grows with the landmarks actually updated, not with
particles x landmarks.

References
----------
.. [1] M. Montemerlo, S. Thrun, D. Koller and B. Wegbreit, "FastSLAM: A factored solution to the
   simultaneous localization and mapping problem", AAAI 2002; "FastSLAM 2.0: An improved particle
   filtering algorithm for simultaneous localization and mapping that provably converges", IJCAI 2003.
.. [2] S. Thrun, W. Burgard and D. Fox, Probabilistic Robotics, MIT Press 2005, ch. 13.
.. [3] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import KERNEL_INT_MAX, check_bool, check_choice, check_float, check_int, check_transform
from stereoslam.camera.model import StereoRig
from stereoslam.errors import InputError
from stereoslam.geometry.lie import se3_log
from stereoslam.slam.fastslam import _kernels as _k
from stereoslam.slam.fastslam.observations import LandmarkObservations, ObservationLog, check_observations

ASSOCIATIONS = ("known", "ml")
#: the most particles a filter may hold (each carries its own map)
MAX_PARTICLES = 1_000_000


@dataclass(frozen=True)
class FastSLAMConfig:
    """Parameters of :class:`FastSLAM` (defaults: Kalomiros and Lygouras's 10 particles, 0.5 px noise, 5 %
    wheel noise, FastSLAM 2.0).

    Attributes
    ----------
    n_particles : int
        Number of particles (Kalomiros and Lygouras: 10).
    version : {1, 2}
        FastSLAM 1.0 or 2.0.
    association : {"known", "ml"}
        Known landmark ids, or per-particle maximum likelihood.
    dof : {3, 6}
        Planar ``(x, y, theta)`` robot or full 6-DoF poses.
    pixel_sigma : float
        Standard deviation of ``u_left``, ``v`` and ``u_right`` in pixels.
    disparity_sigma : float or None
        If given, ``d`` has this independent standard deviation instead of ``sqrt(2) sigma``
        correlated with ``u``.
    odom_noise_frac : float
        Relative standard deviation of each wheel speed.
    track : float
        Wheel track in metres (maps wheel noise to ``v``/``omega`` noise).
    sigma_v_min, sigma_omega_min, sigma_lateral, sigma_vertical, sigma_tilt : float
        Noise floors per second: forward (m/s), yaw (rad/s), lateral slip (m/s), and for
        ``dof=6`` vertical (m/s) and roll/pitch (rad/s).
    gate_chi2 : float
        Squared Mahalanobis distance below which an ML association is accepted (chi^2, 3 dof,
        99 %: 11.34).
    new_landmark_chi2 : float
        Squared distance to the best candidate above which an observation starts a new landmark.
    new_landmark_log_weight : float or None
        ``log p0``; ``None`` = the density at ``new_landmark_chi2`` (see the module docstring).
    search_radius_px : float
        ML candidates must be predicted within this many pixels (in ``u`` and ``v``).
    descriptor_max_distance : int or None
        Hamming gate for descriptors (``None`` = descriptors not used).
    existence : bool or None
        Keep existence counters and remove landmarks that fall below 0; ``None`` = on for ML
        association (where spurious landmarks arise), off for known association.
    margin_px : float
        Border margin of the "predicted in view" test of the existence counter.
    min_valid_disparity : float
        Validity threshold, pixels: observations with a smaller disparity (too far to
        triangulate) are ignored, and a landmark predicted below it is not "in view".
    min_depth, max_depth : float
        Depth range (metres) of the in-view test.
    resample_threshold : float
        Resample when ``N_eff < resample_threshold * N`` (0.5: the issue; Bailey uses 0.75).
    keep_history : bool
        Keep every particle's pose per frame (for the best-particle trajectory).
    parallel : bool or None
        Process particles on all numba threads (identical results). ``None`` = when
        ``n_particles >= 500``: on 2 cores the threaded kernel doubled the throughput at 1000
        particles but was slower than the serial one at 100 (thread start-up per step, and
        a loaded machine), see ``stereoslam bench fastslam``.
    seed : int
        Seed of the filter's random numbers.
    """

    n_particles: int = 10
    version: int = 2
    association: str = "known"
    dof: int = 3
    pixel_sigma: float = 0.5
    disparity_sigma: float | None = None
    odom_noise_frac: float = 0.05
    track: float = 0.3
    sigma_v_min: float = 0.005
    sigma_omega_min: float = 0.005
    sigma_lateral: float = 0.005
    sigma_vertical: float = 0.005
    sigma_tilt: float = 0.005
    gate_chi2: float = 11.34
    new_landmark_chi2: float = 40.0
    new_landmark_log_weight: float | None = None
    search_radius_px: float = 40.0
    descriptor_max_distance: int | None = None
    existence: bool | None = None
    margin_px: float = 4.0
    min_valid_disparity: float = 1.0
    min_depth: float = 0.1
    max_depth: float = 50.0
    resample_threshold: float = 0.5
    keep_history: bool = True
    parallel: bool | None = None
    seed: int = 0

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        put("n_particles", check_int("n_particles", self.n_particles, 1, MAX_PARTICLES))
        put("version", check_int("version", self.version, 1, 2))
        check_choice("association", self.association, ASSOCIATIONS)
        put("dof", check_choice("dof (3: planar, 6: full)", check_int("dof", self.dof), (3, 6)))
        # noise sigmas are squared into covariances: bounded so that neither underflows nor overflows
        for name, lo, hi in (("pixel_sigma", 1e-6, 1e3), ("track", 0.0, 100.0), ("gate_chi2", 0.0, 1e6),
                             ("new_landmark_chi2", 0.0, 1e6), ("search_radius_px", 0.0, 1e6),
                             ("min_valid_disparity", 0.0, 1e6), ("min_depth", 0.0, None), ("max_depth", 0.0, None)):
            put(name, check_float(name, getattr(self, name), lo, hi, lo_open=lo == 0.0))
        for name, hi in (("odom_noise_frac", 10.0), ("sigma_v_min", 1e3), ("sigma_omega_min", 1e3),
                         ("sigma_lateral", 1e3), ("sigma_vertical", 1e3), ("sigma_tilt", 1e3), ("margin_px", 1e6)):
            put(name, check_float(name, getattr(self, name), 0.0, hi))
        if self.disparity_sigma is not None:
            put("disparity_sigma", check_float("disparity_sigma", self.disparity_sigma, 1e-6, 1e3))
        check_float("new_landmark_chi2", self.new_landmark_chi2, self.gate_chi2)
        check_float("max_depth", self.max_depth, self.min_depth, lo_open=True)
        put("resample_threshold", check_float("resample_threshold", self.resample_threshold, 0.0, 1.0,
                                              lo_open=True))
        if self.descriptor_max_distance is not None:
            put("descriptor_max_distance",
                check_int("descriptor_max_distance", self.descriptor_max_distance, 0, KERNEL_INT_MAX))
        if self.new_landmark_log_weight is not None:
            put("new_landmark_log_weight", check_float("new_landmark_log_weight", self.new_landmark_log_weight))
        if self.existence is not None:
            put("existence", check_bool("existence", self.existence))
        put("keep_history", check_bool("keep_history", self.keep_history))
        if self.parallel is not None:
            put("parallel", check_bool("parallel", self.parallel))
        put("seed", check_int("seed", self.seed, 0, 2**63 - 1))
        if self.parallel is not None:
            put("parallel", check_bool("parallel", self.parallel))
        put("seed", check_int("seed", self.seed, 0))

    @property
    def uses_existence(self) -> bool:
        return (self.association == "ml") if self.existence is None else bool(self.existence)

    def measurement_covariance(self) -> np.ndarray:
        """``Qz (3, 3)`` of ``(u, v, d)`` in pixels^2 (see the module docstring)."""
        s2 = self.pixel_sigma**2
        if self.disparity_sigma is None:
            return s2 * np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 2.0]])
        return np.diag([s2, s2, self.disparity_sigma**2])

    def dof_indices(self) -> np.ndarray:
        """Twist components ``(rho_x, rho_y, rho_z, phi_x, phi_y, phi_z)`` that are estimated."""
        return np.array([0, 1, 5] if self.dof == 3 else [0, 1, 2, 3, 4, 5], dtype=np.int64)

    def odometry_covariance(self, v: float, omega: float, dt: float) -> np.ndarray:
        """Motion noise ``R (D, D)`` of the perturbation after driving ``(v, omega)`` for ``dt``."""
        b = self.track
        sl = self.odom_noise_frac * abs(v - omega * b / 2)
        sr = self.odom_noise_frac * abs(v + omega * b / 2)
        var_v = 0.25 * (sl**2 + sr**2) + self.sigma_v_min**2
        var_w = (sl**2 + sr**2) / b**2 + self.sigma_omega_min**2
        cov_vw = (sr**2 - sl**2) / (2 * b)
        R6 = np.zeros((6, 6))
        R6[0, 0] = var_v
        R6[1, 1] = self.sigma_lateral**2
        R6[2, 2] = self.sigma_vertical**2
        R6[3, 3] = R6[4, 4] = self.sigma_tilt**2
        R6[5, 5] = var_w
        R6[0, 5] = R6[5, 0] = cov_vw
        idx = self.dof_indices()
        return R6[np.ix_(idx, idx)] * dt * dt

    def log_p0(self) -> float:
        if self.new_landmark_log_weight is not None:
            return float(self.new_landmark_log_weight)
        Q = self.measurement_covariance()
        return float(-0.5 * (self.new_landmark_chi2 + np.log(np.linalg.det(2 * np.pi * Q))))


def kernel_parameters(rig: StereoRig, config: FastSLAMConfig):
    """The named records the FastSLAM kernels read: camera, gates and options.

    Parameters
    ----------
    rig : StereoRig
        Rectified rig of the observations.
    config : FastSLAMConfig

    Returns
    -------
    camera : _kernels.KernelCamera
        ``f``, ``cx``, ``cy`` (pixels), ``baseline`` (metres), ``width``, ``height`` (pixels),
        ``min_valid_disparity`` (pixels), ``min_depth``, ``max_depth`` (metres), ``margin`` and
        ``doffs`` (pixels).
    gates : _kernels.KernelGates
        ``assoc_chi2``, ``new_chi2``, ``search_px``, ``log_p0`` and ``descriptor_max`` (bits, -1 when
        descriptors are not gated).
    options : _kernels.KernelOptions
        ``version`` and the flags ``ml``, ``existence``, ``use_descriptors``.
    """
    w, h = rig.size
    camera = _k.KernelCamera(
        f=float(rig.f), cx=float(rig.cx), cy=float(rig.cy), baseline=float(rig.baseline),
        width=float(w), height=float(h), min_valid_disparity=float(config.min_valid_disparity),
        min_depth=float(config.min_depth), max_depth=float(config.max_depth), margin=float(config.margin_px),
        doffs=float(rig.doffs),
    )
    gates = _k.KernelGates(
        assoc_chi2=float(config.gate_chi2), new_chi2=float(config.new_landmark_chi2),
        search_px=float(config.search_radius_px), log_p0=float(config.log_p0()),
        descriptor_max=-1.0 if config.descriptor_max_distance is None else float(config.descriptor_max_distance),
    )
    options = _k.KernelOptions(
        version=int(config.version), ml=config.association == "ml", existence=bool(config.uses_existence),
        use_descriptors=config.descriptor_max_distance is not None,
    )
    return camera, gates, options


def weighted_mean_pose(T: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted mean of poses ``(N, 4, 4)``: mean translation and the chordal mean rotation
    (the projection of ``sum w_i R_i`` onto SO(3); for planar poses the circular mean yaw).

    Parameters
    ----------
    T : (N, 4, 4) ndarray of float
        Rigid transforms, all in the same frames (e.g. the particles' ``T_world_base``);
        translations in metres. N >= 1.
    w : (N,) array_like of float
        Non-negative weights with a positive sum; normalised here, so they need not sum to 1.

    Returns
    -------
    (4, 4) float64
        The mean pose, in the same frames as ``T``: rotation the SO(3) projection (by SVD) of
        ``sum w_i R_i``, translation ``sum w_i t_i / sum w_i``, last row ``(0, 0, 0, 1)``.
    """
    w = np.asarray(w, dtype=np.float64)
    w = w / w.sum()
    M = np.einsum("n,nij->ij", w, T[:, :3, :3])
    U, _, Vt = np.linalg.svd(M)
    Dm = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    out = np.eye(4)
    out[:3, :3] = U @ Dm @ Vt
    out[:3, 3] = w @ T[:, :3, 3]
    return out


@dataclass
class LandmarkMap:
    """One particle's map.

    Attributes
    ----------
    xyz : (M, 3) float64
        Landmark positions in the world frame, metres.
    cov : (M, 3, 3) float64
        Their EKF covariances, m^2.
    ids : (M,) int64
        The observation id each landmark was started from (-1 unknown); with known association
        the landmark id.
    count : (M,) int32
        Existence counters.
    """

    xyz: np.ndarray
    cov: np.ndarray
    ids: np.ndarray
    count: np.ndarray

    def __len__(self) -> int:
        return int(self.xyz.shape[0])


class FastSLAM:
    """A FastSLAM 1.0 / 2.0 filter over stereo ``(u, v, d)`` observations (see the module
    docstring for the model).

    Parameters
    ----------
    rig : StereoRig
        Rectified rig of the observations (``f``, ``cx``, ``cy``, baseline, image size).
    config : FastSLAMConfig
    T_base_cam : (4, 4) array_like, optional
        Left-camera mount (default :func:`stereoslam.sim.paths.T_base_cam`, 0.3 m high).
    T_world_base0 : (4, 4) array_like, optional
        Start pose shared by all particles (default identity).

    Examples
    --------
    >>> from stereoslam.camera.model import StereoRig
    >>> rig = StereoRig.from_rectified(300.0, 159.5, 119.5, 0.12, (320, 240))
    >>> slam = FastSLAM(rig, FastSLAMConfig(n_particles=5))
    >>> slam.step([[160.0, 120.0, 18.0]], ids=[7], v=0.0, omega=0.0, dt=0.0)
    >>> len(slam.best_map())
    1
    """

    def __init__(self, rig: StereoRig, config: FastSLAMConfig | None = None, *, T_base_cam=None,
                 T_world_base0=None):
        if not isinstance(rig, StereoRig) or not rig.rectified:
            raise InputError("FastSLAM needs a rectified StereoRig (u, v, d measurements)")
        self.config = config = config or FastSLAMConfig()
        if not isinstance(config, FastSLAMConfig):
            raise InputError(f"config must be a FastSLAMConfig; got {type(config).__name__}")
        if T_base_cam is None:
            from stereoslam.geometry.mount import T_base_cam as default_mount

            T_base_cam = default_mount()
        self.rig = rig
        self.T_base_cam = check_transform(T_base_cam, "T_base_cam")
        T0 = np.eye(4) if T_world_base0 is None else check_transform(T_world_base0, "T_world_base0")
        N = config.n_particles
        self.rng = np.random.default_rng(config.seed)
        self.T = np.repeat(T0[None], N, axis=0)
        self.logw = np.zeros(N)
        self._dof_idx = config.dof_indices()
        self._Qz = config.measurement_covariance()
        self._cam, self._gates, self._opts = kernel_parameters(rig, config)
        # map table and pool
        self.slot = np.full((N, 16), -1, dtype=np.int32)
        self.cnt = np.zeros((N, 16), dtype=np.int32)
        self.n_lm = np.zeros(N, dtype=np.int32)
        self._desc_width = 0
        self._alloc_pool(max(256, 8 * N))
        self._col_of_id: dict[int, int] = {}
        self.n_steps = 0
        self.n_updates = 0  # particle-observation updates
        self.n_resamples = 0
        self.history_T: list[np.ndarray] = []
        self.history_ancestors: list[np.ndarray] = []
        self.last_n_eff = float(N)
        self._parallel = (N >= 500) if config.parallel is None else bool(config.parallel)

    # ------------------------------------------------------------------ pool management
    def _alloc_pool(self, S: int) -> None:
        self.mu = np.zeros((S, 3))
        self.P = np.zeros((S, 3, 3))
        self.desc = np.zeros((S, self._desc_width), dtype=np.uint8)
        self.src = np.full(S, -1, dtype=np.int64)
        self.ref = np.zeros(S, dtype=np.int32)
        self.free = np.arange(S - 1, -1, -1, dtype=np.int32)
        self.nfree = np.array([S], dtype=np.int64)

    def _grow_pool(self, need_free: int) -> None:
        S = self.mu.shape[0]
        if self.nfree[0] >= need_free:
            return
        S2 = max(2 * S, S + need_free - int(self.nfree[0]) + 64)
        grow = S2 - S

        def ext(a, fill):
            b = np.full((S2,) + a.shape[1:], fill, dtype=a.dtype)
            b[:S] = a
            return b

        self.mu, self.P, self.desc = ext(self.mu, 0), ext(self.P, 0), ext(self.desc, 0)
        self.src, self.ref = ext(self.src, -1), ext(self.ref, 0)
        free = np.empty(S2, dtype=np.int32)
        nf = int(self.nfree[0])
        free[:nf] = self.free[:nf]
        free[nf:nf + grow] = np.arange(S2 - 1, S - 1, -1, dtype=np.int32)
        self.free = free
        self.nfree = np.array([nf + grow], dtype=np.int64)

    def _grow_columns(self, need: int) -> None:
        C = self.slot.shape[1]
        if need <= C:
            return
        C2 = max(2 * C, need)
        slot = np.full((self.slot.shape[0], C2), -1, dtype=np.int32)
        cnt = np.zeros((self.slot.shape[0], C2), dtype=np.int32)
        slot[:, :C] = self.slot
        cnt[:, :C] = self.cnt
        self.slot, self.cnt = slot, cnt

    def _set_desc_width(self, W: int) -> None:
        if self._desc_width == W:
            return
        if self._desc_width != 0:
            raise InputError(f"descriptor width changed from {self._desc_width} to {W} bytes")
        self._desc_width = W
        self.desc = np.zeros((self.mu.shape[0], W), dtype=np.uint8)

    # ------------------------------------------------------------------ the filter
    def step(self, z, ids=None, descriptors=None, *, v: float = 0.0, omega: float = 0.0,
             dt: float = 0.0, T_prev_cur=None, R=None) -> None:
        """Move by the odometry and incorporate one frame of observations.

        Parameters
        ----------
        z : (K, 3) array_like
            Observations ``(u, v, d)`` in pixels (finite, ``d >= 0``; ``d < min_valid_disparity``
            or ``d + rig.doffs <= 0`` is ignored).
        ids : (K,) int array_like, optional
            Landmark ids (required, >= 0 and unique, for known association).
        descriptors : (K, W) uint8, optional
            Descriptors for ML descriptor gating.
        v, omega, dt : float
            Odometry over the interval that ends at this frame (m/s, rad/s, s). ``dt = 0``: no
            motion (first frame).
        T_prev_cur : (4, 4) array_like, optional
            Incremental base pose instead of ``(v, omega)``: ``T_world_base`` moves to
            ``T_world_base @ T_prev_cur`` (projected onto the plane for ``dof=3``). Its noise is
            the odometry model's for ``v = rho_x / dt``, ``omega = phi_z / dt`` (``dt = 0`` is
            then taken as 1 s, i.e. the noise of the displacement itself).
        R : (D, D) array_like, optional
            Motion noise covariance of the perturbation (default from the odometry model).
        """
        if isinstance(z, LandmarkObservations):
            z, ids, descriptors = z.z, z.ids, z.descriptors
        z, ids, descriptors = check_observations(z, ids, descriptors)
        cfg = self.config
        for name, val in (("v", v), ("omega", omega), ("dt", dt)):
            if not np.isfinite(val):
                raise InputError(f"odometry {name} must be finite; got {val}")
        if dt < 0:
            raise InputError(f"dt must be >= 0 seconds; got {dt}")
        # d + doffs <= 0 is at or beyond infinity (possible only for a negative doffs)
        keep = (z[:, 2] >= cfg.min_valid_disparity) & (z[:, 2] + self._cam.doffs > 0)
        z, ids = z[keep], ids[keep]
        if descriptors is not None:
            descriptors = descriptors[keep]
        K = z.shape[0]
        N = cfg.n_particles
        D = self._dof_idx.shape[0]
        # motion
        if T_prev_cur is not None:
            xi = se3_log(check_transform(T_prev_cur, "T_prev_cur"))
            if cfg.dof == 3:
                xi[[2, 3, 4]] = 0.0
        else:
            xi = np.array([v * dt, 0.0, 0.0, 0.0, 0.0, omega * dt])
        if R is None:
            if T_prev_cur is not None:
                dt_eff = dt if dt > 0 else 1.0
                R = cfg.odometry_covariance(xi[0] / dt_eff, xi[5] / dt_eff, dt_eff)
            else:
                R = cfg.odometry_covariance(v, omega, dt)
        else:
            R = np.asarray(R, dtype=np.float64)
            if R.shape != (D, D) or not np.all(np.isfinite(R)) or not np.allclose(R, R.T):
                raise InputError(f"R must be a finite symmetric ({D}, {D}) matrix; got {R.shape}")
            if np.linalg.eigvalsh(R).min() < -1e-12:
                raise InputError("R must be positive semi-definite")
        # association columns
        if cfg.association == "known":
            if K and ids.min() < 0:
                raise InputError("known association needs an id >= 0 for every observation")
            if len(np.unique(ids)) != K:
                raise InputError("known association: an id appears twice in one frame")
            zcol = np.empty(K, dtype=np.int64)
            for k, i in enumerate(ids.tolist()):
                c = self._col_of_id.get(i)
                if c is None:
                    c = self._col_of_id[i] = len(self._col_of_id)
                zcol[k] = c
            self._grow_columns(len(self._col_of_id))
            self.n_lm[:] = len(self._col_of_id)
        else:
            zcol = np.zeros(K, dtype=np.int64)
            self._grow_columns(int(self.n_lm.max()) + K)
        if descriptors is not None:
            self._set_desc_width(descriptors.shape[1])
        W = self._desc_width
        zdesc = descriptors if (descriptors is not None and W) else np.zeros((K, W), dtype=np.uint8)
        opts = self._opts if descriptors is not None else self._opts._replace(use_descriptors=False)
        self._grow_pool(N * K + 1)
        noise = self.rng.standard_normal((N, D))
        assoc = np.empty((N, K), dtype=np.int64)
        kernel = _k.fastslam_step if self._parallel else _k.fastslam_step_serial
        kernel(
            self.T, self.logw, self.slot, self.cnt, self.n_lm,
            self.mu, self.P, self.desc, self.src, self.ref, self.free, self.nfree,
            xi, np.ascontiguousarray(R), noise, self._dof_idx,
            z, zcol, ids, zdesc, self._Qz, self.T_base_cam, self._cam, self._gates, opts, assoc,
        )
        self.last_association = assoc
        self.n_updates += N * K
        self.n_steps += 1
        if cfg.keep_history:
            self.history_T.append(self.T.copy())
        self._normalise_and_resample()

    def weights(self) -> np.ndarray:
        """Normalised particle weights ``(N,)``."""
        lw = self.logw - self.logw.max()
        w = np.exp(lw)
        return w / w.sum()

    def _normalise_and_resample(self) -> None:
        N = self.config.n_particles
        if not np.all(np.isfinite(self.logw)):
            bad = ~np.isfinite(self.logw)
            if bad.all():
                self.logw[:] = 0.0
            else:
                self.logw[bad] = -np.inf
        if np.all(self.logw == -np.inf):
            self.logw[:] = 0.0
        w = self.weights()
        self.logw = np.log(np.maximum(w, 1e-300))
        n_eff = 1.0 / float(np.sum(w * w))
        self.last_n_eff = n_eff
        if n_eff < self.config.resample_threshold * N:
            idx = _k.low_variance_indices(w, float(self.rng.uniform(0.0, 1.0 / N)))
            self._apply_resample(idx)
        elif self.config.keep_history:
            self.history_ancestors.append(np.arange(N))

    def _apply_resample(self, idx: np.ndarray) -> None:
        idx = np.asarray(idx, dtype=np.int64)
        self.T = self.T[idx]
        self.logw = np.zeros(self.config.n_particles)
        self.slot, self.cnt, self.n_lm = _k.resample_maps(
            idx, self.slot, self.cnt, self.n_lm, self.ref, self.free, self.nfree
        )
        self.n_resamples += 1
        if self.config.keep_history:
            self.history_ancestors.append(idx.copy())

    # ------------------------------------------------------------------ queries
    def mean_pose(self) -> np.ndarray:
        """Weighted-mean ``T_world_base (4, 4)``."""
        return weighted_mean_pose(self.T, self.weights())

    def best_index(self) -> int:
        return int(np.argmax(self.logw))

    def particle_map(self, p: int) -> LandmarkMap:
        """The map of particle ``p``."""
        if not 0 <= p < self.config.n_particles:
            raise InputError(f"particle index must be in [0, {self.config.n_particles}); got {p}")
        cols = np.nonzero(self.slot[p, : int(self.n_lm[p])] >= 0)[0]
        s = self.slot[p, cols]
        ids = self.src[s].copy()
        if self.config.association == "known":
            id_of_col = np.empty(len(self._col_of_id), dtype=np.int64)
            for i, c in self._col_of_id.items():
                id_of_col[c] = i
            ids = id_of_col[cols]
        return LandmarkMap(self.mu[s].copy(), self.P[s].copy(), ids, self.cnt[p, cols].copy())

    def best_map(self) -> LandmarkMap:
        """The map of the highest-weight particle."""
        return self.particle_map(self.best_index())

    def slots_in_use(self) -> int:
        """Landmark EKFs stored in the pool (shared ones counted once)."""
        return int(self.mu.shape[0] - self.nfree[0])

    def landmark_references(self) -> int:
        """Landmarks summed over all particles' maps (what unshared maps would store)."""
        return int(np.count_nonzero(self.slot >= 0))

    def best_trajectory(self) -> np.ndarray:
        """``(T, 4, 4)`` ancestral path of the current best particle (needs ``keep_history``)."""
        if not self.config.keep_history:
            raise InputError("best_trajectory needs FastSLAMConfig(keep_history=True)")
        n = len(self.history_T)
        out = np.empty((n, 4, 4))
        j = self.best_index()
        for k in range(n - 1, -1, -1):
            i = int(self.history_ancestors[k][j])
            out[k] = self.history_T[k][i]
            j = i
        return out


@dataclass
class FastSLAMResult:
    """What :func:`run_fastslam` returns.

    Attributes
    ----------
    t : (T,) float64
        Frame times.
    T_world_base_mean, T_world_base_best : (T, 4, 4) float64
        Weighted-mean pose per frame and the ancestral path of the final best particle.
    T_world_cam_mean, T_world_cam_best : (T, 4, 4) float64
        The same for the left camera (``T_world_base @ T_base_cam``).
    landmarks : LandmarkMap
        Final map of the best particle.
    n_eff : (T,) float64
        Effective particle number after each frame's update.
    slots_in_use, landmark_refs : (T,) int64
        Pool EKFs stored vs. landmarks summed over particles, per frame.
    n_updates : int
        Particle-observation updates done.
    n_resamples : int
    elapsed_s : float
        Wall time of the filter (without numba compilation when warmed up).
    config : FastSLAMConfig
    """

    t: np.ndarray
    T_world_base_mean: np.ndarray
    T_world_base_best: np.ndarray
    T_world_cam_mean: np.ndarray
    T_world_cam_best: np.ndarray
    landmarks: LandmarkMap
    n_eff: np.ndarray
    slots_in_use: np.ndarray
    landmark_refs: np.ndarray
    n_updates: int
    n_resamples: int
    elapsed_s: float
    config: FastSLAMConfig
    extra: dict = field(default_factory=dict)

    @property
    def updates_per_s(self) -> float:
        return self.n_updates / self.elapsed_s if self.elapsed_s > 0 else float("nan")


def run_fastslam(log: ObservationLog, config: FastSLAMConfig | None = None, *, T_world_base0=None,
                 on_frame=None, stop=None) -> FastSLAMResult:
    """Run FastSLAM over a whole observation log.

    Parameters
    ----------
    log : ObservationLog
        Frames, odometry, rig and camera mount.
    config : FastSLAMConfig, optional
    T_world_base0 : (4, 4) array_like, optional
        Start pose; default ``log.start_pose()`` (the first true pose, or the CSV's start pose),
        else identity.
    on_frame : callable, optional
        ``on_frame(i, t, T_world_cam_mean)`` after each frame (e.g. a flushed TUM writer).
    stop : callable, optional
        ``stop()`` is asked after each frame; when it is true the run ends there and the result
        holds the frames done so far (Ctrl-C or SIGTERM at a frame boundary).

    Returns
    -------
    FastSLAMResult
    """
    if not isinstance(log, ObservationLog):
        raise InputError(f"log must be an ObservationLog; got {type(log).__name__}")
    config = config or FastSLAMConfig()
    if T_world_base0 is None:
        T_world_base0 = log.start_pose()
    slam = FastSLAM(log.rig, config, T_base_cam=log.T_base_cam, T_world_base0=T_world_base0)
    n = len(log)
    mean = np.empty((n, 4, 4))
    n_eff = np.empty(n)
    slots = np.empty(n, dtype=np.int64)
    refs = np.empty(n, dtype=np.int64)
    t0 = time.perf_counter()
    for i in range(n):
        dt = float(log.t[i] - log.t[i - 1]) if i else 0.0
        frame = log.frames[i]
        slam.step(frame, v=float(log.v[i]) if i else 0.0, omega=float(log.omega[i]) if i else 0.0, dt=dt)
        mean[i] = slam.mean_pose()
        n_eff[i] = slam.last_n_eff
        slots[i] = slam.slots_in_use()
        refs[i] = slam.landmark_references()
        if on_frame is not None:
            on_frame(i, float(log.t[i]), mean[i] @ slam.T_base_cam)
        if stop is not None and i + 1 < n and stop():
            n = i + 1
            mean, n_eff, slots, refs = mean[:n], n_eff[:n], slots[:n], refs[:n]
            break
    elapsed = time.perf_counter() - t0
    best = slam.best_trajectory() if config.keep_history else mean.copy()
    Tbc = slam.T_base_cam
    return FastSLAMResult(
        t=log.t[:n].copy(), T_world_base_mean=mean, T_world_base_best=best,
        T_world_cam_mean=mean @ Tbc, T_world_cam_best=best @ Tbc,
        landmarks=slam.best_map(), n_eff=n_eff, slots_in_use=slots, landmark_refs=refs,
        n_updates=slam.n_updates, n_resamples=slam.n_resamples, elapsed_s=elapsed, config=config,
    )

"""A landmark world for filter tests: 3-D points with known ids seen by a rectified stereo rig.

The world is Kalomiros and Lygouras's room (default 5.5 x 4.2 x 2.5 m, floor corner at the origin, ``z`` up)
with point landmarks on its four walls and on the faces and corners of box-shaped furniture.
A landmark is observed from a left-camera pose ``T_world_cam`` as the stereo pixel triple
``z = (u, v, d)``:

* ``(X, Y, Z) = T_world_cam^-1 m``; ``u_l = f X / Z + cx``, ``v = f Y / Z + cy``,
  ``u_r = u_l - f B / Z``;
* it is **visible** when ``min_depth < Z`` and ``||m - c|| <= max_range``, both ``(u_l, v)`` and
  ``(u_r, v)`` fall inside the image (``[0, w-1] x [0, h-1]``), ``f B / Z >= min_valid_disparity``, its
  surface faces the camera (``n . (c - m) > 0``) and no furniture box lies on the segment from
  the camera centre ``c`` to it;
* independent Gaussian noise of ``pixel_sigma`` is added to ``u_l``, ``v`` and ``u_r`` and
  ``d = u_l - u_r`` (so ``var(d) = 2 sigma^2``, ``cov(u, d) = sigma^2``: the noise model of
  :class:`stereoslam.slam.fastslam.filter.FastSLAMConfig`);
* an observation is dropped with probability ``dropout``; ``clutter`` spurious observations per
  frame (Poisson mean) with id ``-1`` appear at uniform pixels with uniform disparity in
  ``[min_valid_disparity, 30]``;
* every landmark carries a random 256-bit descriptor; each observed bit flips with probability
  ``descriptor_flip``.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping and
   localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J. Reconfigurable
   Computing 2010). Their indoor FastSLAM experiment gives the room and the ``(u, v, d)`` observations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import check_float, check_int
from stereoslam.camera.model import StereoRig
from stereoslam.errors import ConfigError, InputError
from stereoslam.slam.fastslam.observations import LandmarkObservations, ObservationLog

DEFAULT_BOXES = (
    # (x0, y0, x1, y1, height): a low cabinet and a table-like block in two corners
    (0.2, 0.2, 1.2, 0.7, 0.8),
    (4.5, 3.2, 5.3, 4.0, 0.75),
)


def default_rig(size=(320, 240), baseline: float = 0.12) -> StereoRig:
    """The rig of the rendered room (:func:`stereoslam.sim.room.default_rig`: ``f = 0.78125 W``,
    250 px at 320 x 240, principal point at the centre), so that landmark-world and rendered
    runs see the same geometry."""
    from stereoslam.sim.room import default_rig as room_rig

    return room_rig(size=size, baseline=baseline)


@dataclass(frozen=True)
class LandmarkWorldConfig:
    """Layout of a landmark world.

    Attributes
    ----------
    room_size : (float, float, float)
        Room width (x), depth (y) and height (z) in metres.
    n_wall : int
        Landmarks spread over the four walls in proportion to their lengths.
    wall_height : (float, float)
        Height range of wall landmarks in metres.
    boxes : tuple of (x0, y0, x1, y1, height)
        Furniture boxes standing on the floor; each gets its 4 top corners and ``n_per_box``
        points on its top and visible side faces.
    n_per_box : int
    descriptor_bytes : int
        Descriptor length in bytes (0 = no descriptors).
    seed : int
    """

    room_size: tuple = (5.5, 4.2, 2.5)
    n_wall: int = 180
    wall_height: tuple = (0.05, 1.8)
    boxes: tuple = DEFAULT_BOXES
    n_per_box: int = 12
    descriptor_bytes: int = 32
    seed: int = 0

    def __post_init__(self):
        if len(self.room_size) != 3:
            raise ConfigError(f"room_size must be three positive lengths (m); got {self.room_size}")
        for ax, s in zip(("width", "depth", "height"), self.room_size, strict=True):
            check_float(f"room_size {ax} (m)", s, 0.0, lo_open=True)
        check_int("n_wall", self.n_wall, 0)
        check_int("n_per_box", self.n_per_box, 0)
        if len(self.wall_height) != 2:
            raise ConfigError(f"wall_height must be (lo, hi) metres with 0 <= lo < hi <= room height; "
                              f"got {self.wall_height}")
        lo = check_float("wall_height lo (m)", self.wall_height[0], 0.0)
        check_float("wall_height hi (m), above lo and at most the room height,", self.wall_height[1], lo,
                    self.room_size[2], lo_open=True)
        W, H, Z = self.room_size
        for b in self.boxes:
            if len(b) != 5:
                raise ConfigError(f"a box is (x0, y0, x1, y1, height); got {b}")
            x0, y0, x1, y1, hz = b
            if not (0 <= x0 < x1 <= W and 0 <= y0 < y1 <= H and 0 < hz <= Z):
                raise ConfigError(f"box {b} must lie inside the room {self.room_size}")
        check_int("descriptor_bytes", self.descriptor_bytes, 0)
        check_int("seed", self.seed, 0)


@dataclass
class LandmarkWorld:
    """Point landmarks with ids, outward normals and descriptors.

    Attributes
    ----------
    xyz : (M, 3) float64
        World positions (m).
    ids : (M,) int64
        Identities ``0..M-1``.
    normals : (M, 3) float64
        Unit surface normals pointing into free space (a corner has the mean of its faces').
    descriptors : (M, W) uint8
    boxes : (B, 6) float64
        Axis-aligned furniture boxes ``(x0, y0, z0, x1, y1, z1)`` (occluders).
    room_size : (3,) float64
    """

    xyz: np.ndarray
    ids: np.ndarray
    normals: np.ndarray
    descriptors: np.ndarray
    boxes: np.ndarray
    room_size: np.ndarray
    config: LandmarkWorldConfig = field(default_factory=LandmarkWorldConfig)

    def __len__(self) -> int:
        return int(self.xyz.shape[0])


def make_landmark_world(config: LandmarkWorldConfig | None = None) -> LandmarkWorld:
    """Build the landmark world (see the module docstring).

    Parameters
    ----------
    config : LandmarkWorldConfig, optional
        Room, landmark counts, furniture, descriptor length and seed; the defaults when None.

    Returns
    -------
    LandmarkWorld
        ``M = n_wall + len(boxes) * (4 + n_per_box)`` landmarks: wall points (world metres,
        floor corner at the origin, ``z`` up) stratified along the walls in proportion to
        their lengths, then per box its 4 top corners and ``n_per_box`` points on its faces;
        ids ``0..M-1``, unit outward normals and random descriptors, all from ``config.seed``.

    Examples
    --------
    >>> w = make_landmark_world()
    >>> len(w) > 180, bool((w.xyz[:, 0] >= 0).all() and (w.xyz[:, 0] <= 5.5).all())
    (True, True)
    """
    cfg = config or LandmarkWorldConfig()
    rng = np.random.default_rng(cfg.seed)
    W, H, Z = (float(s) for s in cfg.room_size)
    lo, hi = cfg.wall_height
    pts, nrm = [], []
    # walls: y=0 (normal +y), x=W (-x), y=H (-y), x=0 (+x)
    walls = [((0, 0), (W, 0), (0, 1)), ((W, 0), (W, H), (-1, 0)),
             ((W, H), (0, H), (0, -1)), ((0, H), (0, 0), (1, 0))]
    lengths = np.array([W, H, W, H])
    counts = np.floor(cfg.n_wall * lengths / lengths.sum()).astype(int)
    counts[: cfg.n_wall - counts.sum()] += 1
    for (a, b, n), cnt in zip(walls, counts, strict=True):
        # stratified along the wall so the spacing is even, jittered
        s = (np.arange(cnt) + rng.uniform(0.1, 0.9, cnt)) / max(cnt, 1)
        a, b = np.asarray(a, float), np.asarray(b, float)
        xy = a[None] + s[:, None] * (b - a)[None]
        zz = rng.uniform(lo, hi, cnt)
        pts.append(np.column_stack([xy, zz]))
        nrm.append(np.tile([n[0], n[1], 0.0], (cnt, 1)))
    boxes = []
    for x0, y0, x1, y1, hz in cfg.boxes:
        boxes.append((x0, y0, 0.0, x1, y1, hz))
        corners = np.array([[x0, y0, hz], [x1, y0, hz], [x1, y1, hz], [x0, y1, hz]], float)
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        cn = np.column_stack([np.sign(corners[:, 0] - cx), np.sign(corners[:, 1] - cy), np.ones(4)])
        pts.append(corners)
        nrm.append(cn / np.linalg.norm(cn, axis=1, keepdims=True))
        # points on the four side faces and the top
        face = rng.integers(0, 5, cfg.n_per_box)
        u = rng.uniform(0.1, 0.9, cfg.n_per_box)
        w_ = rng.uniform(0.15, 0.95, cfg.n_per_box)
        fp = np.empty((cfg.n_per_box, 3))
        fn = np.zeros((cfg.n_per_box, 3))
        for i, (fi, ui, wi) in enumerate(zip(face, u, w_, strict=True)):
            if fi == 0:
                fp[i], fn[i] = (x0 + ui * (x1 - x0), y0, wi * hz), (0, -1, 0)
            elif fi == 1:
                fp[i], fn[i] = (x1, y0 + ui * (y1 - y0), wi * hz), (1, 0, 0)
            elif fi == 2:
                fp[i], fn[i] = (x0 + ui * (x1 - x0), y1, wi * hz), (0, 1, 0)
            elif fi == 3:
                fp[i], fn[i] = (x0, y0 + ui * (y1 - y0), wi * hz), (-1, 0, 0)
            else:
                fp[i], fn[i] = (x0 + ui * (x1 - x0), y0 + wi * (y1 - y0), hz), (0, 0, 1)
        pts.append(fp)
        nrm.append(fn)
    xyz = np.vstack(pts) if pts else np.zeros((0, 3))
    normals = np.vstack(nrm) if nrm else np.zeros((0, 3))
    M = xyz.shape[0]
    desc = rng.integers(0, 256, (M, cfg.descriptor_bytes), dtype=np.uint8)
    return LandmarkWorld(
        xyz=xyz, ids=np.arange(M, dtype=np.int64), normals=normals, descriptors=desc,
        boxes=np.asarray(boxes, dtype=np.float64).reshape(-1, 6),
        room_size=np.array([W, H, Z]), config=cfg,
    )


def _occluded(c: np.ndarray, pts: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """``(M,)`` bool: the open segment from ``c`` to each point crosses a box (slab test)."""
    occ = np.zeros(pts.shape[0], dtype=bool)
    if boxes.size == 0 or pts.shape[0] == 0:
        return occ
    dirv = pts - c[None]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirv
    for b in boxes:
        lo, hi = b[:3], b[3:]
        t1 = (lo[None] - c[None]) * inv
        t2 = (hi[None] - c[None]) * inv
        t1 = np.where(np.isnan(t1), -np.inf, t1)
        t2 = np.where(np.isnan(t2), np.inf, t2)
        tmin = np.max(np.minimum(t1, t2), axis=1)
        tmax = np.min(np.maximum(t1, t2), axis=1)
        occ |= (tmax >= tmin) & (tmax > 1e-6) & (tmin < 1 - 1e-6)
    return occ


def visible_landmarks(world: LandmarkWorld, T_world_cam, rig: StereoRig, *, min_depth: float = 0.1,
                      max_range: float = 10.0, min_valid_disparity: float = 1.0):
    """Ids of the landmarks visible from ``T_world_cam`` and their exact ``(u, v, d)``.

    Parameters
    ----------
    world : LandmarkWorld
        The landmarks to project; its furniture boxes occlude what lies behind them.
    T_world_cam : (4, 4) array_like
        Left-camera pose (world <- camera, metres); its translation is the camera centre ``c``.
    rig : StereoRig
        A rectified rig: ``f``, ``cx``, ``cy``, baseline and image size define the projection.
    min_depth : float
        Points nearer than this (metres, camera ``z``) are not seen.
    max_range : float
        Points farther than this from the camera centre (metres) are not seen.
    min_valid_disparity : float
        Validity threshold, pixels: points with ``f B / Z - doffs`` below it are not seen.

    Returns
    -------
    ids : (K,) int64
    z : (K, 3) float64
        Noise-free ``(u, v, d)``.
    """
    from stereoslam._validate import check_transform

    T = check_transform(T_world_cam, "T_world_cam")
    if not isinstance(rig, StereoRig) or not rig.rectified:
        raise InputError("visible_landmarks needs a rectified StereoRig")
    R, c = T[:3, :3], T[:3, 3]
    pc = (world.xyz - c[None]) @ R  # rows: R^T (m - c)
    f, cx, cy = rig.f, rig.cx, rig.cy
    w, h = rig.size
    Z = pc[:, 2]
    ok = Z > min_depth
    Zs = np.where(ok, Z, 1.0)
    u = f * pc[:, 0] / Zs + cx
    v = f * pc[:, 1] / Zs + cy
    d = rig.disparity_from_depth(Zs)
    ok &= (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1) & (u - d >= 0) & (d >= min_valid_disparity)
    ok &= np.linalg.norm(world.xyz - c[None], axis=1) <= max_range
    ok &= np.einsum("ij,ij->i", world.normals, c[None] - world.xyz) > 0
    idx = np.nonzero(ok)[0]
    idx = idx[~_occluded(c, world.xyz[idx], world.boxes)]
    return world.ids[idx].copy(), np.column_stack([u[idx], v[idx], d[idx]])


def observe(world: LandmarkWorld, T_world_cam, rig: StereoRig, rng: np.random.Generator, *,
            pixel_sigma: float = 0.5, dropout: float = 0.0, clutter: float = 0.0,
            descriptor_flip: float = 0.02, min_depth: float = 0.1, max_range: float = 10.0,
            min_valid_disparity: float = 1.0) -> LandmarkObservations:
    """Noisy stereo observations of one frame (see the module docstring for the model).

    Parameters
    ----------
    world : LandmarkWorld
        The landmarks observed; their descriptors are reported with bit flips.
    T_world_cam : (4, 4) array_like
        True left-camera pose of the frame (world <- camera); the noise is added after projection.
    rig : StereoRig
        The rectified rig whose image bounds also bound the clutter pixels.
    rng : numpy.random.Generator
    pixel_sigma : float
        Noise on ``u_l``, ``v`` and ``u_r`` in pixels.
    dropout : float
        Probability that a visible landmark is not reported.
    clutter : float
        Mean number of spurious observations per frame (id -1).
    descriptor_flip : float
        Bit-flip probability of observed descriptors.
    min_depth, max_range, min_valid_disparity : float
        Visibility limits, as in :func:`visible_landmarks` (metres, metres, pixels).

    Returns
    -------
    LandmarkObservations
        Visible landmarks first (in id order), then clutter; ``d`` is clipped to ``>= 0``.

    Raises
    ------
    InputError
        ``pixel_sigma`` or ``clutter`` negative, ``dropout`` or ``descriptor_flip`` outside
        ``[0, 1]``, any of them non-finite, or a bad pose or rig.
    """
    for name, val, lo, hi in (("pixel_sigma", pixel_sigma, 0, np.inf), ("dropout", dropout, 0, 1),
                              ("clutter", clutter, 0, np.inf), ("descriptor_flip", descriptor_flip, 0, 1)):
        if not np.isfinite(val) or not lo <= val <= hi:
            raise InputError(f"{name} must be in [{lo}, {hi}]; got {val}")
    ids, z = visible_landmarks(world, T_world_cam, rig, min_depth=min_depth, max_range=max_range,
                               min_valid_disparity=min_valid_disparity)
    if dropout > 0 and len(ids):
        keep = rng.random(len(ids)) >= dropout
        ids, z = ids[keep], z[keep]
    n = rng.standard_normal((len(ids), 3)) * pixel_sigma
    ul = z[:, 0] + n[:, 0]
    vv = z[:, 1] + n[:, 1]
    ur = z[:, 0] - z[:, 2] + n[:, 2]
    zn = np.column_stack([ul, vv, np.maximum(ul - ur, 0.0)])
    W = world.descriptors.shape[1]
    desc = world.descriptors[ids].copy()
    if W and descriptor_flip > 0 and len(ids):
        bits = np.unpackbits(desc, axis=1)
        flip = rng.random(bits.shape) < descriptor_flip
        desc = np.packbits(bits ^ flip.astype(np.uint8), axis=1)
    n_cl = int(rng.poisson(clutter)) if clutter > 0 else 0
    if n_cl:
        w, h = rig.size
        dc = rng.uniform(min_valid_disparity, 30.0, n_cl)
        uc = rng.uniform(dc, w - 1)
        vc = rng.uniform(0, h - 1, n_cl)
        zn = np.vstack([zn, np.column_stack([uc, vc, dc])])
        ids = np.concatenate([ids, np.full(n_cl, -1, dtype=np.int64)])
        desc = np.vstack([desc, rng.integers(0, 256, (n_cl, W), dtype=np.uint8)])
    return LandmarkObservations(zn, ids, desc if W else None)


def simulate_landmark_log(world: LandmarkWorld, path, odometry, rig: StereoRig | None = None, *,
                          T_base_cam=None, seed: int = 0, **observe_kw) -> ObservationLog:
    """Observe ``world`` along a robot path and bundle it with odometry and ground truth.

    Parameters
    ----------
    world : LandmarkWorld
    path : stereoslam.sim.paths.RobotPath
        Ground-truth base poses.
    odometry : stereoslam.sim.odometry.Odometry
        Readings on the same times.
    rig : StereoRig, optional
        Default :func:`default_rig`.
    T_base_cam : (4, 4), optional
        Camera mount, default :func:`stereoslam.sim.paths.T_base_cam`.
    seed : int
        Seed of the measurement noise.
    **observe_kw
        Passed to :func:`observe` (``pixel_sigma``, ``dropout``, ``clutter``, ...).

    Returns
    -------
    ObservationLog
        With ``T_world_base_true``, ``landmarks_true`` and ``landmark_ids_true``.
    """
    from stereoslam.geometry.mount import T_base_cam as default_mount

    rig = rig or default_rig()
    Tbc = default_mount() if T_base_cam is None else np.asarray(T_base_cam, dtype=np.float64)
    if len(odometry) != len(path):
        raise InputError(f"odometry has {len(odometry)} samples but the path {len(path)}")
    rng = np.random.default_rng(seed)
    Twc = path.T_world_base @ Tbc
    frames = [observe(world, Twc[i], rig, rng, **observe_kw) for i in range(len(path))]
    return ObservationLog(
        t=path.t.copy(), v=odometry.v.copy(), omega=odometry.omega.copy(), frames=frames, rig=rig,
        T_base_cam=Tbc, T_world_base_true=path.T_world_base.copy(), landmarks_true=world.xyz.copy(),
        landmark_ids_true=world.ids.copy(),
        meta={"observe": dict(observe_kw), "seed": seed, "path_kind": getattr(path, "kind", "")},
    )


def room_scenario(*, rounds: float = 2, speed: float = 0.15, rate_hz: float = 10.0,
                  pixel_sigma: float = 0.5, noise_frac: float = 0.05, seed: int = 0,
                  n_frames: int | None = None, rig: StereoRig | None = None,
                  world: LandmarkWorld | None = None, path_kind: str = "circle",
                  **observe_kw) -> ObservationLog:
    """Kalomiros and Lygouras's experiment in the landmark world: the almost-circular path at 0.15 m/s in the
    5.5 x 4.2 m room, observations at ``rate_hz`` with ``pixel_sigma`` noise and wheel odometry
    with ``noise_frac`` relative noise per wheel.

    Parameters
    ----------
    rounds : float
        Laps of the path.
    speed : float
        Forward speed, m/s.
    rate_hz : float
        Frame (observation and odometry) rate, Hz.
    pixel_sigma : float
        Observation noise, pixels.
    noise_frac : float
        Relative noise of each wheel's odometry.
    seed : int
        Seeds the path (``seed``), the odometry (``seed + 1``) and the observations (``seed + 2``).
    n_frames : int, optional
        Frames of the path; None: ``rounds`` laps at ``rate_hz``.
    rig : StereoRig, optional
        Default :func:`default_rig`.
    world : LandmarkWorld, optional
        Default :func:`make_landmark_world` ``()``; its room size bounds the path.
    path_kind : str
        One of :data:`stereoslam.sim.paths.PATH_KINDS`.
    **observe_kw
        Passed to :func:`observe` (``dropout``, ``clutter``, ``descriptor_flip``, ...).

    Returns
    -------
    ObservationLog
        Observations, odometry and ground truth (see :func:`simulate_landmark_log`); ``meta``
        records ``rounds``, ``speed``, ``rate_hz`` and ``noise_frac``.
    """
    from stereoslam.sim.odometry import wheel_odometry
    from stereoslam.sim.paths import make_path

    world = world or make_landmark_world()
    path = make_path(path_kind, rounds=rounds, speed=speed, rate_hz=rate_hz,
                     room_size=tuple(world.room_size[:2]), seed=seed, n_frames=n_frames)
    odo = wheel_odometry(path, noise_frac=noise_frac, seed=seed + 1)
    log = simulate_landmark_log(world, path, odo, rig, seed=seed + 2, pixel_sigma=pixel_sigma, **observe_kw)
    log.meta.update(rounds=rounds, speed=speed, rate_hz=rate_hz, noise_frac=noise_frac)
    return log


_SPEC_KEYS = {
    "rounds": float, "speed": float, "rate": float, "pixel_sigma": float, "odom_noise": float,
    "seed": int, "frames": int, "clutter": float, "dropout": float, "descriptor_flip": float,
    "path": str, "n_wall": int,
}


def open_landmark_log(spec: str) -> ObservationLog:
    """A landmark-world run from a spec ``"landmarks:room?rounds=2&seed=0&pixel_sigma=0.5"``.

    Keys (all optional): ``rounds`` (2), ``speed`` (0.15 m/s), ``rate`` (10 Hz), ``pixel_sigma``
    (0.5 px), ``odom_noise`` (0.05), ``seed`` (0), ``frames`` (all), ``clutter`` (0 per frame),
    ``dropout`` (0), ``descriptor_flip`` (0.02), ``path`` (circle), ``n_wall`` (180).

    Parameters
    ----------
    spec : str
        ``"landmarks:"`` or ``"landmarks:room"``, then optionally ``?key=value&...``.

    Returns
    -------
    ObservationLog
        :func:`room_scenario` with those values.

    Raises
    ------
    ConfigError
        Not a ``landmarks:`` spec, an unknown world or key, or a value of the wrong type.
    """
    from urllib.parse import parse_qsl

    if not isinstance(spec, str) or not spec.startswith("landmarks:"):
        raise ConfigError(f"a landmark-world spec starts with 'landmarks:'; got {spec!r}")
    body = spec[len("landmarks:"):]
    world, _, query = body.partition("?")
    if world not in ("", "room"):
        raise ConfigError(f"unknown landmark world {world!r}; expected 'room'")
    kw: dict = {}
    for key, val in parse_qsl(query, keep_blank_values=True):
        if key not in _SPEC_KEYS:
            raise ConfigError(f"unknown landmark spec key {key!r}; expected one of {', '.join(_SPEC_KEYS)}")
        try:
            kw[key] = _SPEC_KEYS[key](val)
        except ValueError as exc:
            raise ConfigError(f"landmark spec {key}={val!r} is not a valid {_SPEC_KEYS[key].__name__}") from exc
    wcfg = LandmarkWorldConfig(n_wall=kw.pop("n_wall", 180))
    return room_scenario(
        rounds=kw.pop("rounds", 2.0), speed=kw.pop("speed", 0.15), rate_hz=kw.pop("rate", 10.0),
        pixel_sigma=kw.pop("pixel_sigma", 0.5), noise_frac=kw.pop("odom_noise", 0.05),
        seed=kw.pop("seed", 0), n_frames=kw.pop("frames", None), world=make_landmark_world(wcfg),
        path_kind=kw.pop("path", "circle"), **kw,
    )

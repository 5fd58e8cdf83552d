"""Stream simulated stereo sequences as a frame source: ``open_sim("sim:room?frames=300&...")``.

A :class:`SimSource` renders frame ``i`` on demand (nothing is written to disk): the robot drives
a :func:`stereoslam.sim.paths.make_path` path in a :class:`stereoslam.sim.room.RoomScene`, the
left camera mounted by :func:`stereoslam.sim.paths.T_base_cam`, and each
:class:`stereoslam.types.StereoPair` carries exact ground truth.

Spec keys (all optional)
------------------------
=============  ==========  =====================================================================
key            default     meaning
=============  ==========  =====================================================================
frames         all         number of frames (default: every frame of ``rounds`` rounds)
size           320x240     image ``WIDTHxHEIGHT`` (f = 0.78125 W, see ``room.default_rig``)
path           circle      circle | figure8 | random | straight
rounds         2           rounds of the path when ``frames`` is not given
rate           10          frame rate, Hz
speed          0.15        robot speed, m/s (Kalomiros and Lygouras)
seed           0           scene textures, poster layout, random path, noise, odometry noise
noise          0           Gaussian pixel noise, grey levels
exposure       0           per-frame exposure change: ``exposure_i = exp(exposure * n_i)``
gain           1           right-image gain (left/right gain mismatch)
vignetting     0           cos^4 vignetting strength in [0, 1]
blur           0.75        texture blur, octaves (lens blur)
supersample    1           s x s rays per pixel (anti-aliasing)
baseline       0.12        stereo baseline, m
hfov           (none)      horizontal field of view, degrees (default f = 0.78125 W: 65.2 deg)
height         0.3         camera height above the floor, m
odom_noise     0.05        wheel-odometry relative noise per wheel
odom_bias_v    0           odometry speed bias, m/s
odom_bias_w    0           odometry yaw-rate bias, rad/s
=============  ==========  =====================================================================

Ground truth per pair (``pair.gt``): ``disparity`` (float32, left-referenced, exact ``fB/depth``),
``depth`` (float32 metres), ``T_world_cam`` (room frame), and in ``extra``: ``nonocc`` (bool mask
of left pixels the right camera sees), ``T_world_base``, ``xy_theta``, ``odometry`` (``(v, omega)``
of the interval ending at this frame, see :mod:`stereoslam.sim.odometry`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from urllib.parse import parse_qsl

import numpy as np

from stereoslam._validate import check_choice, check_float, check_int, check_int_tuple
from stereoslam.errors import ConfigError, InputError
from stereoslam.io.sources import FrameSource
from stereoslam.sim.odometry import Odometry, wheel_odometry
from stereoslam.sim.paths import (
    MAX_FRAMES,
    MAX_RATE_HZ,
    MAX_ROUNDS,
    MAX_SPEED,
    MAX_TURN_RATE,
    PATH_KINDS,
    RobotPath,
    T_base_cam,
    make_path,
)
from stereoslam.sim.room import RoomConfig, RoomScene, default_rig
from stereoslam.types import GroundTruth, StereoPair

WORLDS = ("room",)
#: largest image side, pixels
MAX_SIZE = 8192


@dataclass(frozen=True)
class SimSpec:
    """Parsed ``sim:`` spec (see the module docstring for the meaning of each field).

    Every value is checked against a sane range for a simulated indoor robot (``speed`` up to
    :data:`~stereoslam.sim.paths.MAX_SPEED` m/s, ``rate`` up to
    :data:`~stereoslam.sim.paths.MAX_RATE_HZ` Hz, at most :data:`~stereoslam.sim.paths.MAX_FRAMES`
    frames, sides up to :data:`MAX_SIZE` pixels, ...): a :class:`~stereoslam.errors.ConfigError`
    names the field, the value and the range.
    """

    world: str = "room"
    frames: int | None = None
    size: tuple[int, int] = (320, 240)
    path: str = "circle"
    rounds: float = 2.0
    rate: float = 10.0
    speed: float = 0.15
    seed: int = 0
    noise: float = 0.0
    exposure: float = 0.0
    gain: float = 1.0
    vignetting: float = 0.0
    blur: float = 0.75
    supersample: int = 1
    baseline: float = 0.12
    hfov: float | None = None
    height: float = 0.3
    odom_noise: float = 0.05
    odom_bias_v: float = 0.0
    odom_bias_w: float = 0.0

    def __post_init__(self):
        check_choice("world", self.world, WORLDS)
        if self.frames is not None:
            check_int("frames", self.frames, 1, MAX_FRAMES)
        check_int_tuple("size", self.size, 2, 1, MAX_SIZE, items=("width", "height"))
        check_choice("path", self.path, PATH_KINDS)
        # the camera height and baseline are also checked against the room (SimSource)
        for name, unit, hi in (("rounds", "", MAX_ROUNDS), ("rate", "Hz", MAX_RATE_HZ), ("speed", "m/s", MAX_SPEED),
                               ("gain", "", 10.0), ("baseline", "m", 2.0), ("height", "m", None)):
            check_float(f"{name} ({unit})" if unit else name, getattr(self, name), 0.0, hi, lo_open=True)
        for name, unit, hi in (("noise", "grey levels", 255.0), ("exposure", "", 2.0), ("odom_noise", "", 1.0),
                               ("blur", "octaves", 8.0)):
            check_float(f"{name} ({unit})" if unit else name, getattr(self, name), 0.0, hi)
        check_float("odom_bias_v (m/s)", self.odom_bias_v, -MAX_SPEED, MAX_SPEED)
        check_float("odom_bias_w (rad/s)", self.odom_bias_w, -MAX_TURN_RATE, MAX_TURN_RATE)
        check_float("vignetting", self.vignetting, 0.0, 1.0)
        check_int("seed", self.seed, 0, 2**63 - 1)
        if self.hfov is not None:
            check_float("hfov (degrees)", self.hfov, 1.0, 179.0, lo_open=True, hi_open=True)
        check_int("supersample", self.supersample, 1, 8)


_KEYS = {
    "frames": int, "size": "size", "path": str, "rounds": float, "rate": float, "speed": float,
    "seed": int, "noise": float, "exposure": float, "gain": float, "vignetting": float,
    "blur": float, "supersample": int, "baseline": float, "hfov": float, "height": float,
    "odom_noise": float, "odom_bias_v": float, "odom_bias_w": float,
}


def parse_size(text: str) -> tuple[int, int]:
    """``"320x240"`` -> ``(320, 240)``; InputError for anything else or non-positive sizes."""
    parts = str(text).lower().split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError as exc:
        raise InputError(f"size must be WIDTHxHEIGHT, e.g. 320x240; got {text!r}") from exc
    if w <= 0 or h <= 0:
        raise InputError(f"size must be positive, e.g. 320x240; got {text!r}")
    return w, h


def parse_sim_spec(spec: str) -> SimSpec:
    """Parse ``"sim:room?frames=300&size=320x240&..."`` (the ``sim:`` prefix is optional).

    Parameters
    ----------
    spec : str
        ``[sim:]WORLD[?key=value&...]`` with the keys of the module docstring (``size`` as
        ``WIDTHxHEIGHT``; integer keys accept integral numbers such as ``300.0``).

    Returns
    -------
    SimSpec
        The validated spec (unspecified keys keep their defaults).

    Raises
    ------
    InputError
        ``spec`` is not a string or ``size`` is malformed.
    ConfigError
        An unknown key, a value of the wrong type, a query that is not ``key=value`` pairs, or
        a value :class:`SimSpec` rejects.
    """
    if not isinstance(spec, str):
        raise InputError(f"a sim spec must be a string like 'sim:room?frames=300'; got {type(spec).__name__}")
    body = spec[4:] if spec.startswith("sim:") else spec
    world, _, query = body.partition("?")
    world = world.strip() or "room"
    kwargs: dict = {"world": world}
    for key, val in parse_qsl(query, keep_blank_values=True, strict_parsing=False):
        if key not in _KEYS:
            raise ConfigError(f"unknown sim spec key {key!r}; allowed keys: {', '.join(_KEYS)}")
        kind = _KEYS[key]
        try:
            if kind == "size":
                kwargs[key] = parse_size(val)
            elif kind is int:
                f = float(val)
                if f != int(f):
                    raise ValueError(val)
                kwargs[key] = int(f)
            else:
                kwargs[key] = kind(val)
        except InputError:
            raise
        except (ValueError, OverflowError) as exc:  # int(inf) overflows
            what = {int: "an integer", float: "a number"}.get(kind, "text")
            raise ConfigError(f"sim spec key {key!r} needs {what}; got {val!r}") from exc
    if query and "=" not in query:
        raise ConfigError(f"sim spec query must be key=value pairs joined by '&'; got {query!r}")
    return SimSpec(**kwargs)


@lru_cache(maxsize=4)
def _shared_scene(config: RoomConfig, seed: int) -> RoomScene:
    """Scenes are read-only once built; sources of the same room and seed share one."""
    return RoomScene(config, seed=seed)


class SimSource(FrameSource):
    """Rendered stereo frames along a robot path, with exact ground truth and wheel odometry.

    Attributes
    ----------
    spec : SimSpec
    rig : StereoRig
        The rectified rig.
    scene : RoomScene
    path : RobotPath
        Ground-truth robot path (one sample per frame).
    odometry : Odometry
        Wheel odometry along the path (noisy per ``odom_noise``, ``odom_bias_*``).
    T_base_cam : (4, 4) float64
        Camera mount on the robot.
    T_world_cam : (N, 4, 4) float64
        Left-camera poses.
    exposures : (N,) float64
        Per-frame exposure factors.
    """

    def __init__(self, spec: SimSpec | str = "sim:room", *, scene: RoomScene | None = None,
                 config: RoomConfig | None = None):
        self.spec = parse_sim_spec(spec) if isinstance(spec, str) else spec
        if not isinstance(self.spec, SimSpec):
            raise InputError(f"spec must be a SimSpec or a 'sim:' string; got {type(spec).__name__}")
        s = self.spec
        self.rig = default_rig(s.size, baseline=s.baseline, hfov_deg=s.hfov)
        self.scene = scene if scene is not None else _shared_scene(config or RoomConfig(), s.seed)
        room = self.scene.config.size
        self.path: RobotPath = make_path(s.path, rounds=s.rounds, speed=s.speed, rate_hz=s.rate,
                                         room_size=room[:2], seed=s.seed, n_frames=s.frames)
        self.odometry: Odometry = wheel_odometry(self.path, noise_frac=s.odom_noise,
                                                 bias=(s.odom_bias_v, s.odom_bias_w), seed=s.seed + 1)
        self.T_base_cam = T_base_cam(s.height)
        self.T_world_cam = self.path.T_world_cam(self.T_base_cam)
        rng = np.random.default_rng([s.seed, 77])
        self.exposures = np.exp(s.exposure * rng.standard_normal(len(self.path))) if s.exposure else \
            np.ones(len(self.path))
        self.name = self.describe()
        # fail now, not at frame k, if a pose leaves the free space
        self.scene.check_poses(self.T_world_cam, self.rig)

    def describe(self) -> str:
        """The canonical spec string of this source."""
        s = self.spec
        parts = [f"frames={len(self.path) if hasattr(self, 'path') else s.frames}",
                 f"size={s.size[0]}x{s.size[1]}", f"path={s.path}", f"rate={s.rate:g}", f"seed={s.seed}"]
        defaults = SimSpec()
        for key in ("rounds", "speed", "noise", "exposure", "gain", "vignetting", "blur", "supersample",
                    "baseline", "hfov", "height", "odom_noise", "odom_bias_v", "odom_bias_w"):
            if getattr(s, key) != getattr(defaults, key):
                parts.append(f"{key}={getattr(s, key):g}")
        return f"sim:{s.world}?" + "&".join(parts)

    def __len__(self) -> int:
        return len(self.path)

    def render(self, i: int):
        """The :class:`stereoslam.sim.room.RenderedFrame` of frame ``i``."""
        if not -len(self) <= i < len(self):
            raise IndexError(f"frame {i} out of range for {len(self)} frames")
        i %= len(self)
        s = self.spec
        return self.scene.render(self.T_world_cam[i], self.rig, noise_sigma=s.noise,
                                 supersample=s.supersample, exposure=float(self.exposures[i]),
                                 vignetting=s.vignetting, gain_right=s.gain, noise_seed=[s.seed, i],
                                 blur=s.blur)

    def __getitem__(self, i: int) -> StereoPair:
        fr = self.render(i)
        i %= len(self)
        gt = GroundTruth(
            disparity=fr.disparity, depth=fr.depth, T_world_cam=fr.T_world_cam,
            extra={
                "nonocc": fr.nonocc,
                "T_world_base": self.path.T_world_base[i].copy(),
                "xy_theta": self.path.xy_theta[i].copy(),
                "odometry": (float(self.odometry.v[i]), float(self.odometry.omega[i])),
            },
        )
        return StereoPair(fr.left, fr.right, float(self.path.t[i]), self.rig, gt, i, f"sim{i:06d}")

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def with_frames(self, frames: int) -> SimSource:
        """The same world and path with ``frames`` frames."""
        return SimSource(replace(self.spec, frames=frames), scene=self.scene)


def open_sim(spec: str) -> SimSource:
    """Open a simulated stereo source from a ``sim:`` spec.

    Parameters
    ----------
    spec : str
        ``"sim:room?frames=300&size=320x240&path=circle&rounds=2&rate=10&seed=0&noise=0"``;
        see the module docstring for every key. Unknown keys raise :class:`InputError` naming
        the allowed ones.

    Returns
    -------
    SimSource
        Iterable of :class:`stereoslam.types.StereoPair` with ``len()``, ``.rig``, ``.path``
        and ``.odometry``.

    Examples
    --------
    >>> src = open_sim("sim:room?frames=3&size=64x48")
    >>> len(src), next(iter(src)).left.shape
    (3, (48, 64))
    """
    return SimSource(parse_sim_spec(spec))

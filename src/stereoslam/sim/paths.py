"""Planar robot paths with exact poses and velocities, and the camera mount on the robot.

Frames
------
* **world**: ``x``, ``y`` on the floor, ``z`` up; the default room spans ``[0, 5.5] x [0, 4.2]``
  with the origin at a floor corner (see :mod:`stereoslam.sim.room`).
* **base**: the robot body on the floor, ``x`` forward, ``y`` left, ``z`` up. A planar pose is
  ``(x, y, theta)`` with ``theta`` the heading of base ``x`` measured from world ``x`` towards world
  ``y`` (counter-clockwise positive).
* **cam**: the left camera, OpenCV convention (``x`` right, ``y`` down, ``z`` forward), mounted by
  :func:`T_base_cam` looking along base ``x``.

Path kinds
----------
``"circle"``
    Kalomiros and Lygouras's experiment: a vehicle guided at a constant 0.15 m/s on an *almost circular* path
    in a 5.5 x 4.2 m room, one or two rounds. Here: a closed, slightly elliptical loop round the
    room centre (semi-axes ``b = H/2 - margin`` and ``a = min(W/2 - margin, 1.15 b)``) whose radius
    is perturbed by two small seeded harmonics (2nd and 3rd, 3 % each), driven counter-clockwise.
``"figure8"``
    A lemniscate of Gerono ``x = cx + a sin(phi)``, ``y = cy + b sin(phi) cos(phi)`` filling the
    room inside the margin.
``"random"``
    A seeded random smooth closed loop: a star-shaped curve ``c + g(phi) (a cos(phi), b sin(phi))``
    with ``g = 1 + sum_k eps_k sin(k phi + psi_k)``, ``k = 1..4``, ``eps_k ~ U(0, 0.25/k)``, random
    direction and start, scaled to stay inside the margin. ``g >= 0.48`` keeps it smooth (no cusps).
``"straight"``
    Back and forth along the room's long axis at ``y = H/2``: a straight leg from ``x = margin``
    to ``x = W - margin``, a turn in place of pi at ``turn_rate`` rad/s, the leg back and a second
    turn. One "round" is the whole out-and-back. The first ``leg_frames`` samples (see
    ``RobotPath.meta``) are a pure straight line.

All loops are travelled at exactly the constant ``speed`` (arc-length parametrisation on a dense
grid of 20,000 points per period, then the analytic curve and its derivatives at the inverted
parameter), so ``v`` is the nominal speed and ``omega = v * curvature`` to ~1e-7 relative.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping and
   localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J. Reconfigurable
   Computing 2010).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import check_choice, check_float, check_int
from stereoslam.errors import ConfigError, InputError
from stereoslam.geometry.mount import T_base_cam  # noqa: F401  (re-exported: the simulator's mount)

PATH_KINDS = ("circle", "figure8", "random", "straight")

# Sane limits of a simulated indoor robot: beyond them a value is a typo, not an experiment.
#: fastest robot, m/s (Kalomiros and Lygouras drive at 0.15)
MAX_SPEED = 10.0
#: fastest in-place turn, rad/s
MAX_TURN_RATE = 10.0
#: highest frame rate, Hz
MAX_RATE_HZ = 1000.0
#: most rounds of a closed path
MAX_ROUNDS = 1000.0
#: most samples (frames) of a path
MAX_FRAMES = 1_000_000

_GRID = 20000  # dense samples per period for the arc-length table


@dataclass
class RobotPath:
    """A sampled planar robot trajectory with exact ground truth.

    Attributes
    ----------
    t : (N,) float64
        Sample times in seconds, ``t[i] = i / rate_hz``.
    T_world_base : (N, 4, 4) float64
        Pose of the robot base in the world (base on the floor, ``z = 0``).
    xy_theta : (N, 3) float64
        The same pose as ``(x, y, theta)``, metres and radians, ``theta`` wrapped to ``(-pi, pi]``.
    v : (N,) float64
        Instantaneous forward speed along base ``x`` at ``t[i]``, m/s.
    omega : (N,) float64
        Instantaneous yaw rate at ``t[i]``, rad/s, counter-clockwise positive.
    kind : str
        The path kind it was made with.
    meta : dict
        Facts about the path: ``period_s`` (one round), ``length_m`` (one round), and for
        ``"straight"`` ``leg_frames`` (samples on the first straight leg).
    """

    t: np.ndarray
    T_world_base: np.ndarray
    xy_theta: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    kind: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        n = np.shape(self.t)[0] if np.ndim(self.t) == 1 else -1
        if n < 1:
            raise InputError(
                f"path times must be a non-empty (N,) array; got shape {np.shape(self.t)}"
            )
        expected = {
            "T_world_base": (n, 4, 4),
            "xy_theta": (n, 3),
            "v": (n,),
            "omega": (n,),
        }
        for name, shape in expected.items():
            got = np.shape(getattr(self, name))
            if got != shape:
                raise InputError(f"path {name} must have shape {shape}; got {got}")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def T_world_cam(self, T_base_cam_: np.ndarray | None = None) -> np.ndarray:
        """Left-camera poses ``(N, 4, 4)``: ``T_world_base @ T_base_cam`` (default mount)."""
        Tbc = T_base_cam() if T_base_cam_ is None else np.asarray(T_base_cam_, dtype=np.float64)
        if Tbc.shape != (4, 4):
            raise InputError(f"T_base_cam must be a 4x4 transform; got shape {Tbc.shape}")
        return self.T_world_base @ Tbc


def planar_to_T(xy_theta: np.ndarray) -> np.ndarray:
    """``(N, 3)`` planar poses ``(x, y, theta)`` to ``(N, 4, 4)`` transforms (``z = 0``).

    Parameters
    ----------
    xy_theta : (N, 3) array_like
        Robot base poses in the world (floor) frame: ``x, y`` in metres, heading ``theta`` in
        radians about world ``z`` (counter-clockwise from world ``x``).

    Returns
    -------
    (N, 4, 4) float64
        ``T_world_base``: rotation about ``z`` by ``theta``, translation ``(x, y, 0)``.

    Raises
    ------
    InputError
        ``xy_theta`` is not ``(N, 3)``.
    """
    p = np.asarray(xy_theta, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"planar poses must have shape (N, 3); got {p.shape}")
    c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
    T = np.zeros((p.shape[0], 4, 4))
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    T[:, 2, 2] = 1.0
    T[:, 3, 3] = 1.0
    T[:, 0, 3], T[:, 1, 3] = p[:, 0], p[:, 1]
    return T


def wrap_angle(a):
    """Wrap angles to ``(-pi, pi]``.

    Parameters
    ----------
    a : float or array_like
        Angles in radians.

    Returns
    -------
    float64 ndarray, the shape of ``a``
        ``a`` plus a multiple of ``2 pi``, in ``(-pi, pi]`` (``-pi`` maps to ``pi``); a 0-d array
        for a scalar.
    """
    a = np.asarray(a, dtype=np.float64)
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


# ----------------------------------------------------------------------------------------------
# closed parametric loops


class _Loop:
    """A closed C2 curve ``p(phi)``, ``phi`` in ``[0, 2 pi)``, with analytic derivatives."""

    def eval(self, phi):  # pragma: no cover - interface
        raise NotImplementedError


class _StarLoop(_Loop):
    """``c + g(phi) (a cos(phi), b sin(phi))``, ``g = 1 + sum eps_k sin(k phi + psi_k)``."""

    def __init__(self, centre, a, b, ks, eps, psi, direction=1.0, phase=0.0):
        self.c = np.asarray(centre, dtype=np.float64)
        self.a, self.b = float(a), float(b)
        self.ks = np.asarray(ks, dtype=np.float64)
        self.eps = np.asarray(eps, dtype=np.float64)
        self.psi = np.asarray(psi, dtype=np.float64)
        self.dir = float(direction)
        self.phase = float(phase)

    def eval(self, u):
        phi = self.phase + self.dir * np.asarray(u, dtype=np.float64)
        arg = self.ks[None, :] * phi[:, None] + self.psi[None, :]
        g = 1.0 + np.sin(arg) @ self.eps
        g1 = np.cos(arg) @ (self.eps * self.ks)
        g2 = -np.sin(arg) @ (self.eps * self.ks**2)
        c, s = np.cos(phi), np.sin(phi)
        p = np.stack([self.c[0] + self.a * g * c, self.c[1] + self.b * g * s], axis=1)
        d1 = np.stack([self.a * (g1 * c - g * s), self.b * (g1 * s + g * c)], axis=1)
        d2 = np.stack(
            [self.a * (g2 * c - 2 * g1 * s - g * c), self.b * (g2 * s + 2 * g1 * c - g * s)], axis=1
        )
        return p, self.dir * d1, d2  # chain rule: d/du = dir * d/dphi, d2/du2 = d2/dphi2


class _GeronoLoop(_Loop):
    """Lemniscate of Gerono ``(cx + a sin(phi), cy + b sin(phi) cos(phi))``."""

    def __init__(self, centre, a, b):
        self.c = np.asarray(centre, dtype=np.float64)
        self.a, self.b = float(a), float(b)

    def eval(self, u):
        phi = np.asarray(u, dtype=np.float64)
        s, c = np.sin(phi), np.cos(phi)
        s2, c2 = np.sin(2 * phi), np.cos(2 * phi)
        p = np.stack([self.c[0] + self.a * s, self.c[1] + 0.5 * self.b * s2], axis=1)
        d1 = np.stack([self.a * c, self.b * c2], axis=1)
        d2 = np.stack([-self.a * s, -2.0 * self.b * s2], axis=1)
        return p, d1, d2


def _sample_loop(loop: _Loop, t: np.ndarray, speed: float):
    """Sample a loop at constant ``speed``; returns xy_theta, v, omega and the loop length."""
    u = np.linspace(0.0, 2.0 * np.pi, _GRID + 1)
    _, d1, _ = loop.eval(u)
    sp = np.hypot(d1[:, 0], d1[:, 1])
    # Simpson-like accuracy from the trapezoid rule on a periodic smooth integrand (spectral).
    seg = 0.5 * (sp[1:] + sp[:-1]) * (u[1] - u[0])
    S = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(S[-1])
    s = np.mod(speed * t, length)
    ui = np.interp(s, S, u)
    # one Newton step on s(u) = s with the exact local speed refines the linear inversion
    _, d1i, _ = loop.eval(ui)
    spi = np.hypot(d1i[:, 0], d1i[:, 1])
    Si = np.interp(ui, u, S)
    ui = ui - (Si - s) / spi
    p, d1, d2 = loop.eval(ui)
    sp = np.hypot(d1[:, 0], d1[:, 1])
    theta = np.arctan2(d1[:, 1], d1[:, 0])
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / sp**3
    xy_theta = np.column_stack([p, wrap_angle(theta)])
    v = np.full(t.shape, float(speed))
    return xy_theta, v, speed * kappa, length


def _fit_scale(loop: _StarLoop, half_w: float, half_h: float) -> None:
    """Shrink ``loop.a``/``loop.b`` uniformly so the curve stays within ``+-half_w, +-half_h``."""
    p, _, _ = loop.eval(np.linspace(0.0, 2.0 * np.pi, 4001))
    ex = np.max(np.abs(p[:, 0] - loop.c[0]))
    ey = np.max(np.abs(p[:, 1] - loop.c[1]))
    k = min(1.0, half_w / ex, half_h / ey)
    loop.a *= k
    loop.b *= k


def _straight(t, speed, W, H, margin, turn_rate):
    leg = W - 2.0 * margin
    t_leg = leg / speed
    t_turn = np.pi / turn_rate
    period = 2.0 * (t_leg + t_turn)
    y0 = 0.5 * H
    tau = np.mod(t, period)
    x = np.empty_like(t)
    th = np.empty_like(t)
    v = np.zeros_like(t)
    om = np.zeros_like(t)
    # phase 1: out along +x
    m1 = tau < t_leg
    x[m1] = margin + speed * tau[m1]
    th[m1] = 0.0
    v[m1] = speed
    # phase 2: turn in place at the far end, 0 -> pi
    m2 = (~m1) & (tau < t_leg + t_turn)
    x[m2] = W - margin
    th[m2] = turn_rate * (tau[m2] - t_leg)
    om[m2] = turn_rate
    # phase 3: back along -x
    m3 = (~m1) & (~m2) & (tau < 2 * t_leg + t_turn)
    x[m3] = W - margin - speed * (tau[m3] - t_leg - t_turn)
    th[m3] = np.pi
    v[m3] = speed
    # phase 4: turn in place at the start, pi -> 2 pi
    m4 = ~(m1 | m2 | m3)
    x[m4] = margin
    th[m4] = np.pi + turn_rate * (tau[m4] - 2 * t_leg - t_turn)
    om[m4] = turn_rate
    xy_theta = np.column_stack([x, np.full_like(t, y0), wrap_angle(th)])
    return xy_theta, v, om, period, 2.0 * leg


def make_path(
    kind: str = "circle",
    rounds: float = 2,
    speed: float = 0.15,
    rate_hz: float = 10.0,
    room_size: tuple[float, float] = (5.5, 4.2),
    seed: int = 0,
    *,
    n_frames: int | None = None,
    margin: float = 1.0,
    turn_rate: float = 0.5,
) -> RobotPath:
    """Make a sampled robot path in a room (see the module docstring for the kinds).

    Parameters
    ----------
    kind : {"circle", "figure8", "random", "straight"}
        Path shape. ``"circle"`` is Kalomiros and Lygouras's almost-circular path round the room centre.
    rounds : float
        Number of rounds (periods of the closed path) when ``n_frames`` is not given; the path
        has ``floor(rounds * period * rate_hz) + 1`` samples.
    speed : float
        Forward speed in m/s (Kalomiros and Lygouras: 0.15).
    rate_hz : float
        Sample (frame) rate in Hz.
    room_size : (float, float)
        Floor size ``(W, H)`` in metres; the room spans ``[0, W] x [0, H]``.
    seed : int
        Seeds the perturbation of ``"circle"`` and the whole shape of ``"random"``.
    n_frames : int, optional
        Exact number of samples; the path repeats its rounds as long as needed.
    margin : float
        Minimum distance in metres kept from every wall.
    turn_rate : float
        Yaw rate in rad/s of the in-place turns of ``"straight"``.

    Returns
    -------
    RobotPath

    Raises
    ------
    ConfigError
        An unknown kind, or a value of the wrong type or outside its sane range (``speed`` up to
        :data:`MAX_SPEED`, ``rate_hz`` up to :data:`MAX_RATE_HZ`, ``rounds`` up to :data:`MAX_ROUNDS`,
        ``turn_rate`` up to :data:`MAX_TURN_RATE`, at most :data:`MAX_FRAMES` samples).
    InputError
        A room too small for the margin.

    Examples
    --------
    >>> p = make_path("circle", rounds=1)
    >>> round(float(p.v[0]), 3), len(p) > 400
    (0.15, True)
    """
    check_choice("path kind", kind, PATH_KINDS)
    rounds = check_float("rounds", rounds, 0, MAX_ROUNDS, lo_open=True)
    speed = check_float("speed (m/s)", speed, 0, MAX_SPEED, lo_open=True)
    rate_hz = check_float("rate_hz", rate_hz, 0, MAX_RATE_HZ, lo_open=True)
    turn_rate = check_float("turn_rate (rad/s)", turn_rate, 0, MAX_TURN_RATE, lo_open=True)
    margin = check_float("margin (m)", margin, 0)
    if isinstance(room_size, str) or not isinstance(room_size, tuple | list | np.ndarray) or len(room_size) != 2:
        raise ConfigError(f"room_size must be (width, height) in metres; got {room_size!r}")
    W, H = (check_float(f"room_size[{i}] (m)", v, 0, lo_open=True) for i, v in enumerate(room_size))
    half_w, half_h = W / 2 - margin, H / 2 - margin
    if min(half_w, half_h) < 0.1:
        raise InputError(
            f"room {W} x {H} m is too small for a path {margin} m from the walls; "
            f"need width and height > {2 * margin + 0.2} m"
        )
    if n_frames is not None:
        n_frames = check_int("n_frames", n_frames, 1, MAX_FRAMES)
    seed = check_int("seed", seed, 0)
    rng = np.random.default_rng(seed)
    centre = (W / 2, H / 2)

    def times(period):
        if n_frames is not None:
            return np.arange(n_frames, dtype=np.float64) / rate_hz
        n = np.floor(rounds * period * rate_hz + 1e-9) + 1
        if n > MAX_FRAMES:
            raise ConfigError(f"{rounds:g} rounds of {period:.4g} s at {rate_hz:g} Hz are {n:.0f} frames; "
                              f"at most {MAX_FRAMES} (give fewer rounds or n_frames)")
        return np.arange(int(n), dtype=np.float64) / rate_hz

    meta: dict = {}
    if kind == "straight":
        leg = W - 2 * margin
        period = 2 * (leg / speed + np.pi / turn_rate)
        t = times(period)
        xy_theta, v, om, period, length = _straight(t, speed, W, H, margin, turn_rate)
        meta["leg_frames"] = int(np.floor(leg / speed * rate_hz + 1e-9)) + 1
    else:
        if kind == "circle":
            b = half_h
            a = min(half_w, 1.15 * b)
            loop = _StarLoop(
                centre,
                a,
                b,
                ks=[2, 3],
                eps=[0.03, 0.03],
                psi=rng.uniform(0, 2 * np.pi, 2),
                direction=1.0,
                phase=-np.pi / 2,
            )
            _fit_scale(loop, half_w, half_h)
        elif kind == "figure8":
            loop = _GeronoLoop(centre, half_w, 2 * half_h)
        else:  # random
            ks = np.arange(1, 5)
            eps = rng.uniform(0, 0.25 / ks)
            loop = _StarLoop(
                centre,
                half_w,
                half_h,
                ks=ks,
                eps=eps,
                psi=rng.uniform(0, 2 * np.pi, 4),
                direction=float(rng.choice([-1.0, 1.0])),
                phase=rng.uniform(0, 2 * np.pi),
            )
            _fit_scale(loop, half_w, half_h)
        # period from the loop length
        u = np.linspace(0.0, 2.0 * np.pi, _GRID + 1)
        _, d1, _ = loop.eval(u)
        sp = np.hypot(d1[:, 0], d1[:, 1])
        length = float(np.sum(0.5 * (sp[1:] + sp[:-1])) * (u[1] - u[0]))
        period = length / speed
        t = times(period)
        xy_theta, v, om, length = _sample_loop(loop, t, speed)
    meta.update(
        period_s=float(period),
        length_m=float(length),
        speed=float(speed),
        rate_hz=float(rate_hz),
        room_size=(W, H),
        margin=float(margin),
        seed=int(seed),
    )
    return RobotPath(
        t=t,
        T_world_base=planar_to_T(xy_theta),
        xy_theta=xy_theta,
        v=v,
        omega=om,
        kind=kind,
        meta=meta,
    )

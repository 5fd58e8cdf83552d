"""Wheel odometry ``(v, omega)`` of a simulated differential-drive robot, with noise and bias.

Definition (exact, so filters can be tested against it)
-------------------------------------------------------
Sample ``i >= 1`` is the control that drives the robot from ``t[i-1]`` to ``t[i]`` along a
circular arc (the unicycle / velocity motion model of Probabilistic Robotics, ch. 5.3):

* ``omega_true[i] = wrap(theta[i] - theta[i-1]) / dt``
* ``v_true[i] = chord / (dt * sinc(dtheta / 2))`` with ``chord = |xy[i] - xy[i-1]|`` and
  ``sinc(x) = sin(x) / x``: the arc length of the circular arc of heading change ``dtheta`` that
  joins the two positions.

Integrating the noise-free controls with :meth:`Odometry.integrate` reproduces the true poses to
the lateral misfit of one arc per step (well under a millimetre per step for the provided paths).
Sample 0 is zero (no motion before the first frame).

Noise is that of the two wheels (track width ``track`` metres): the wheel speeds
``v_l = v - omega b / 2`` and ``v_r = v + omega b / 2`` are each multiplied by
``1 + noise_frac * n`` with ``n ~ N(0, 1)`` independent per wheel and sample; then
``v = (v_l + v_r) / 2 + bias[0]`` and ``omega = (v_r - v_l) / b + bias[1]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import InputError
from stereoslam.sim.paths import RobotPath, wrap_angle


@dataclass
class Odometry:
    """Wheel odometry readings.

    Attributes
    ----------
    t : (N,) float64
        Times in seconds (those of the path).
    v : (N,) float64
        Forward speed in m/s driving the robot over ``(t[i-1], t[i]]``; ``v[0] = 0``.
    omega : (N,) float64
        Yaw rate in rad/s over the same interval; ``omega[0] = 0``.
    sigma_v, sigma_omega : (N,) float64
        Standard deviation of the noise that was added to each sample (m/s, rad/s).
    v_true, omega_true : (N,) float64
        The noise-free, bias-free controls.
    """

    t: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    sigma_v: np.ndarray | None = None
    sigma_omega: np.ndarray | None = None
    v_true: np.ndarray | None = None
    omega_true: np.ndarray | None = None

    def __len__(self) -> int:
        return int(np.shape(self.t)[0])

    @property
    def dt(self) -> np.ndarray:
        """``(N,)`` interval lengths ``t[i] - t[i-1]`` in seconds, ``dt[0] = 0``."""
        return np.concatenate([[0.0], np.diff(self.t)])

    def integrate(self, xy_theta0=(0.0, 0.0, 0.0), *, true: bool = False) -> np.ndarray:
        """Dead-reckon the planar poses ``(N, 3)`` from ``xy_theta0`` with exact circular arcs.

        Parameters
        ----------
        xy_theta0 : (3,) array_like
            Start pose ``(x, y, theta)``.
        true : bool
            Integrate the noise-free controls instead of the noisy readings.
        """
        x0 = np.asarray(xy_theta0, dtype=np.float64)
        if x0.shape != (3,):
            raise InputError(f"start pose must be (x, y, theta); got shape {x0.shape}")
        v = self.v_true if true else self.v
        om = self.omega_true if true else self.omega
        if v is None or om is None:
            raise InputError("this Odometry holds no noise-free controls")
        return integrate_unicycle(x0, v, om, self.dt)


def integrate_unicycle(xy_theta0, v, omega, dt) -> np.ndarray:
    """Integrate ``(v, omega)`` over intervals ``dt`` along exact circular arcs.

    Returns ``(N, 3)`` poses; row 0 is ``xy_theta0`` moved by ``(v[0], omega[0], dt[0])``.

    Parameters
    ----------
    xy_theta0 : (3,) array_like
        Start pose ``(x, y, theta)``: metres and radians, world (floor) frame.
    v : (N,) array_like
        Forward speed over each interval, m/s.
    omega : (N,) array_like
        Yaw rate over each interval, rad/s (counter-clockwise positive).
    dt : (N,) array_like
        Interval lengths, seconds.

    Returns
    -------
    (N, 3) float64
        Pose at the end of each interval; headings wrapped to ``(-pi, pi]``.
    """
    v, omega, dt = (np.asarray(a, dtype=np.float64) for a in (v, omega, dt))
    out = np.empty((v.shape[0], 3))
    x, y, th = (float(a) for a in xy_theta0)
    for i in range(v.shape[0]):
        dth = omega[i] * dt[i]
        ds = v[i] * dt[i]
        # chord of the arc, at the mid heading
        chord = ds * np.sinc(dth / (2 * np.pi))  # np.sinc(x) = sin(pi x)/(pi x)
        x += chord * np.cos(th + dth / 2)
        y += chord * np.sin(th + dth / 2)
        th = float(wrap_angle(th + dth))
        out[i] = (x, y, th)
    return out


def wheel_odometry(
    path: RobotPath,
    noise_frac: float = 0.05,
    bias: tuple[float, float] = (0.0, 0.0),
    seed: int = 0,
    *,
    track: float = 0.3,
) -> Odometry:
    """Simulate wheel odometry along ``path`` (see the module docstring for the exact model).

    Parameters
    ----------
    path : RobotPath
        Ground-truth path (:func:`stereoslam.sim.paths.make_path`).
    noise_frac : float
        Relative standard deviation of each wheel's speed (0.05 = 5 %). 0 gives exact controls.
    bias : (float, float)
        Additive bias ``(m/s, rad/s)`` on ``v`` and ``omega`` (applied for ``i >= 1``).
    seed : int
        Seed of the noise.
    track : float
        Distance between the wheels in metres.

    Returns
    -------
    Odometry
    """
    if not isinstance(path, RobotPath):
        raise InputError(f"path must be a RobotPath; got {type(path).__name__}")
    if not np.isfinite(noise_frac) or noise_frac < 0:
        raise InputError(f"noise_frac must be a non-negative number; got {noise_frac}")
    b = np.asarray(bias, dtype=np.float64)
    if b.shape != (2,) or not np.all(np.isfinite(b)):
        raise InputError(f"bias must be two finite numbers (m/s, rad/s); got {bias!r}")
    if not np.isfinite(track) or track <= 0:
        raise InputError(f"track must be a positive number of metres; got {track}")
    if int(seed) != seed or seed < 0:
        raise InputError(f"seed must be a non-negative integer; got {seed}")
    n = len(path)
    xy = path.xy_theta
    dt = np.diff(path.t)
    v_true = np.zeros(n)
    om_true = np.zeros(n)
    if n > 1:
        dth = wrap_angle(np.diff(xy[:, 2]))
        chord = np.hypot(np.diff(xy[:, 0]), np.diff(xy[:, 1]))
        om_true[1:] = dth / dt
        v_true[1:] = chord / (dt * np.sinc(dth / (2 * np.pi)))
        # a backwards step (never produced by make_path) would have a chord against the heading
        mid = xy[:-1, 2] + dth / 2
        fwd = np.diff(xy[:, 0]) * np.cos(mid) + np.diff(xy[:, 1]) * np.sin(mid)
        v_true[1:] *= np.where(fwd < 0, -1.0, 1.0)
    rng = np.random.default_rng(seed)
    vl = v_true - om_true * track / 2
    vr = v_true + om_true * track / 2
    nl, nr = rng.standard_normal((2, n))
    vl_m = vl * (1.0 + noise_frac * nl)
    vr_m = vr * (1.0 + noise_frac * nr)
    v = 0.5 * (vl_m + vr_m)
    om = (vr_m - vl_m) / track
    v[1:] += b[0]
    om[1:] += b[1]
    wheel = np.sqrt(vl**2 + vr**2)
    return Odometry(
        t=path.t.copy(),
        v=v,
        omega=om,
        sigma_v=0.5 * noise_frac * wheel,
        sigma_omega=noise_frac * wheel / track,
        v_true=v_true,
        omega_true=om_true,
    )

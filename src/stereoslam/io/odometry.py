"""Wheel-odometry files ``t, v, omega`` and their per-frame values.

Formats :func:`read_odometry` accepts (``#`` lines are comments; a first line of names is a header):

====================================  ===========================================================
file                                  rows
====================================  ===========================================================
a user CSV                            ``t,v,omega``: seconds, m/s, rad/s (header optional)
KITTI export ``OUT/odometry/NN.txt``  ``t v omega`` separated by spaces (``stereoslam sim room``)
EuRoC export ``odometry0/data.csv``   ``#timestamp [ns],v,omega``: a first line naming ``[ns]``
                                      makes the times nanoseconds
====================================  ===========================================================

A sample is piecewise constant: the reading at ``t[k]`` is the motion over ``(t[k-1], t[k]]``,
the convention of :mod:`stereoslam.sim.odometry` and of FastSLAM's motion model.
:func:`odometry_for_frames` turns any such log into one ``(v, omega)`` per frame.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stereoslam.errors import DatasetError, InputError
from stereoslam.io._text import read_text

#: Text files round their times: a sample time this close (s) to a frame time is that frame time.
TIME_TOLERANCE = 1e-6


@dataclass(frozen=True)
class OdometrySamples:
    """Wheel odometry: forward speed and yaw rate, each holding over ``(t[k-1], t[k]]``.

    Attributes
    ----------
    t : (N,) float64
        Sample times, seconds, strictly increasing.
    v : (N,) float64
        Forward speed, m/s.
    omega : (N,) float64
        Yaw rate, rad/s (counter-clockwise positive).
    name : str
        Where the samples come from, for messages.
    """

    t: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    name: str = "odometry"

    def __len__(self) -> int:
        return int(self.t.shape[0])


def _fields(line: str) -> list[str]:
    return [s.strip() for s in (line.split(",") if "," in line else line.split())]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_odometry(path) -> OdometrySamples:
    """Read a wheel-odometry file (the formats of the module table).

    Parameters
    ----------
    path : str or Path
        Rows ``t, v, omega`` separated by commas or spaces; ``#`` lines are comments, a first
        line without numbers is a header. Times are seconds unless a comment or header line
        before the rows names ``[ns]`` (EuRoC style), then integer nanoseconds.

    Returns
    -------
    OdometrySamples
        ``t`` (seconds), ``v`` (m/s), ``omega`` (rad/s), one entry per row, ``name`` the path.

    Raises
    ------
    DatasetError
        A missing, binary or non-UTF-8 file, no rows, a row that is not three numbers, a
        non-finite value or times that do not increase; the message names the file and line.
    """
    p = Path(path)
    rows: list[tuple[float, float, float]] = []
    nanoseconds = False
    for k, line in enumerate(read_text(p, "odometry file").splitlines(), 1):
        text = line.strip()
        if not text:
            continue
        parts = _fields(text)
        if text.startswith("#") or (not rows and not any(_is_number(s) for s in parts)):
            nanoseconds |= not rows and bool(re.search(r"\[\s*ns\s*\]", text))
            continue
        if len(parts) != 3:
            raise DatasetError(f"{p}:{k}: expected 't, v, omega' (3 columns); got {len(parts)}: {text[:60]!r}")
        try:
            t = int(parts[0]) * 1e-9 if nanoseconds else float(parts[0])
            v, w = float(parts[1]), float(parts[2])
        except (ValueError, OverflowError):  # int("1" * 400) * 1e-9 overflows
            what = "an integer time in ns and two numbers" if nanoseconds else "numbers"
            raise DatasetError(f"{p}:{k}: 't, v, omega' must be {what}; got {text[:60]!r}") from None
        if not all(np.isfinite((t, v, w))):
            raise DatasetError(f"{p}:{k}: t, v and omega must be finite; got {text[:60]!r}")
        if rows and t <= rows[-1][0]:
            raise DatasetError(f"{p}:{k}: times must increase; {parts[0][:30]!r} does not follow the row before")
        rows.append((t, v, w))
    if not rows:
        raise DatasetError(f"{p}: no odometry rows (expected lines 't, v, omega')")
    a = np.array(rows, dtype=np.float64)
    return OdometrySamples(a[:, 0].copy(), a[:, 1].copy(), a[:, 2].copy(), str(p))


def _snap(t: np.ndarray, s: np.ndarray, tol: float) -> np.ndarray:
    """``t`` with each value replaced by the nearest of the sorted ``s`` where that is within ``tol``."""
    j = np.searchsorted(s, t).clip(1, len(s) - 1) if len(s) > 1 else np.zeros(len(t), int)
    if len(s) > 1:
        j = np.where(np.abs(s[j - 1] - t) <= np.abs(s[j] - t), j - 1, j)
    return np.where(np.abs(s[j] - t) <= tol, s[j], t)


def odometry_for_frames(odo, frame_times, *, tol: float = TIME_TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """One ``(v, omega)`` per frame: the time-average of the samples over ``(t[i-1], t[i]]``.

    Frame 0 gets zeros (no motion before the first frame, as :mod:`stereoslam.sim.odometry`
    defines its sample 0). An interval inside one sample's span gets that sample's values
    exactly, so per-frame logs (the ``sim room`` exports) come back bit for bit.

    Parameters
    ----------
    odo : OdometrySamples
        Or anything with ``t``, ``v`` and ``omega`` arrays, e.g. :class:`stereoslam.sim.odometry.Odometry`.
    frame_times : (F,) array_like
        Frame timestamps, seconds, strictly increasing, on the odometry's clock.
    tol : float
        A sample time within ``tol`` seconds of a frame time counts as that frame time (text
        files round times).

    Returns
    -------
    v, omega : (F,) float64
        Mean forward speed (m/s) and yaw rate (rad/s) over each frame's interval.

    Raises
    ------
    InputError
        Frame times that are not 1-D, finite and strictly increasing.
    DatasetError
        The frames reach outside the odometry's time span (the message names both spans).
    """
    s = np.asarray(odo.t, dtype=np.float64)
    t = np.array(frame_times, dtype=np.float64, ndmin=1)
    if t.ndim != 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("frame_times must be a 1-D array of finite, strictly increasing seconds")
    if t.shape[0] < 2:
        return np.zeros(t.shape[0]), np.zeros(t.shape[0])
    t = _snap(t, s, tol)
    if t[0] < s[0] or t[-1] > s[-1]:
        name = getattr(odo, "name", "odometry")
        raise DatasetError(f"{name} covers {s[0]:.6f} to {s[-1]:.6f} s but the frames span "
                           f"{t[0]:.6f} to {t[-1]:.6f} s; odometry and frames must share a clock")
    a, b = t[:-1], t[1:]
    lo = np.searchsorted(s, a, side="right")  # the sample whose span (s[lo-1], s[lo]] holds a
    hi = np.searchsorted(s, b, side="left")  # the sample whose span holds b
    out = []
    for vals in (np.asarray(odo.v, dtype=np.float64), np.asarray(odo.omega, dtype=np.float64)):
        # the integral of the piecewise-constant samples from s[0]: C[k] at s[k], linear between
        C = np.concatenate([[0.0], np.cumsum(vals[1:] * np.diff(s))])
        mean = (C[hi - 1] + vals[hi] * (b - s[hi - 1]) - C[lo - 1] - vals[lo] * (a - s[lo - 1])) / (b - a)
        out.append(np.concatenate([[0.0], np.where(lo == hi, vals[hi], mean)]))
    return out[0], out[1]

"""Camera mounts on a ground robot: where the left camera sits on the base.

Frames: base ``x`` forward, ``y`` left, ``z`` up (metres); camera ``x`` right, ``y`` down, ``z``
forward (OpenCV). The mount is named ``T_base_cam``: it takes points in the camera frame into the
base frame. FastSLAM's default mount and the simulator's robot share this one definition.
"""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError

__all__ = ["T_base_cam"]


def T_base_cam(height: float = 0.3, forward: float = 0.0) -> np.ndarray:
    """Mount of the left camera on the robot base.

    The camera sits ``height`` metres above the floor (and ``forward`` metres ahead of the base
    origin) looking along base ``x``: camera ``z`` = base ``x``, camera ``x`` = -base ``y``, camera
    ``y`` = -base ``z``.

    Parameters
    ----------
    height : float
        Height of the left camera's optical centre above the floor (base ``z``), metres, > 0.
    forward : float
        Offset of the camera ahead of the base origin along base ``x``, metres.

    Returns
    -------
    (4, 4) float64
        ``T_base_cam``, taking points in the camera frame into the base frame.
    """
    if not np.isfinite(height) or height <= 0:
        raise InputError(f"camera height must be a positive number of metres; got {height}")
    if not np.isfinite(forward):
        raise InputError(f"camera forward offset must be finite; got {forward}")
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    T[:3, 3] = (float(forward), 0.0, float(height))
    return T

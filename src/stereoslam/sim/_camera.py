"""The one check of the simulators' ideal rectified stereo cameras (landmark scenes, RoboCup field)."""

from __future__ import annotations

from stereoslam._validate import check_float, check_int
from stereoslam.errors import ConfigError


def check_ideal_stereo(focal_px, baseline, size) -> None:
    """Reject an impossible ideal pinhole stereo camera.

    Parameters
    ----------
    focal_px : float
        Focal length in pixels, > 0.
    baseline : float
        Distance between the two optical centres along camera ``x``, metres, > 0.
    size : (int, int)
        Image ``(width, height)`` in pixels, each at least 8.

    Raises
    ------
    ConfigError
        Naming the first field that is wrong.
    """
    check_float("focal_px", focal_px, 0.0, lo_open=True)
    check_float("baseline (m)", baseline, 0.0, lo_open=True)
    if not hasattr(size, "__len__") or len(size) != 2:
        raise ConfigError(f"size must be (width, height) in pixels, at least 8x8; got {size!r}")
    check_int("size width (px)", size[0], 8)
    check_int("size height (px)", size[1], 8)

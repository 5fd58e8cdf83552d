"""One entry point for the three corner detectors: :data:`DETECTORS`, :func:`make_config`,
:func:`detect_corners`."""

from __future__ import annotations

import numpy as np

from stereoslam._validate import config_for
from stereoslam.errors import InputError
from stereoslam.features.harris import HarrisConfig, detect_harris
from stereoslam.features.prewitt import PrewittConfig, detect_prewitt
from stereoslam.features.shi_tomasi import ShiTomasiConfig, detect_shi_tomasi
from stereoslam.features.types import Features

#: Detector name -> (config class, detector function ``fn(image, cfg, max_corners=)``): the
#: Prewitt-AND corners of Kalomiros and Lygouras, Harris and Stephens's as "ChipVision2" builds
#: them, Shi and Tomasi's as "Stereo Calculation of Significant Points Using a FPGA" selects them.
DETECTORS = {
    "prewitt": (PrewittConfig, detect_prewitt),
    "harris": (HarrisConfig, detect_harris),
    "shi-tomasi": (ShiTomasiConfig, detect_shi_tomasi),
}


def make_config(detector: str, config=None, **params):
    """The detector's config: ``config`` (or the defaults) with ``params`` overriding fields.

    Parameters
    ----------
    detector : {"prewitt", "harris", "shi-tomasi"}
        A key of :data:`DETECTORS`.
    config : PrewittConfig, HarrisConfig or ShiTomasiConfig, optional
        The detector's config; None: its defaults.
    **params
        Fields to override by name.

    Returns
    -------
    PrewittConfig, HarrisConfig or ShiTomasiConfig
        ``config`` itself when nothing is overridden, else a new instance that passed its own
        checks.

    Raises
    ------
    ConfigError
        ``detector`` is not a key of :data:`DETECTORS`, a field name is unknown or a value is
        impossible; the message lists the known names.
    InputError
        ``config`` belongs to another detector.
    """
    return config_for("detector", detector, {name: cls for name, (cls, _) in DETECTORS.items()}, config, params)


def detect_corners(image, detector: str = "prewitt", config=None, max_corners: int | None = None, **params) -> Features:
    """Detect corners with one of the three detectors of :data:`DETECTORS`.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8
        Grey, or RGB as scikit-image (converted to grey with ITU-R 601 weights, as at every image
        door); convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``.
    detector : {"prewitt", "harris", "shi-tomasi"}
    config : PrewittConfig, HarrisConfig or ShiTomasiConfig, optional
        Matching the detector; defaults are the paper's.
    max_corners : int or None
        Keep at most this many, strongest first (must be >= 0).
    **params
        Config fields to override, e.g. ``edge_threshold=64`` or ``quality_level=0.05``.

    Returns
    -------
    Features
        Strongest first.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.zeros((40, 40), np.uint8); img[10:30, 10:30] = 255
    >>> len(detect_corners(img, "prewitt"))
    4
    """
    cfg = make_config(detector, config, **params)
    if max_corners is not None and (not isinstance(max_corners, int | np.integer) or max_corners < 0):
        raise InputError(f"max_corners must be an integer >= 0 or None; got {max_corners!r}")
    _, fn = DETECTORS[detector]
    return fn(image, cfg, max_corners=max_corners)

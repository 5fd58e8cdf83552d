"""One entry point for the three corner detectors."""

from __future__ import annotations

import dataclasses

import numpy as np

from stereoslam.errors import ConfigError, InputError
from stereoslam.features.harris import HarrisConfig, detect_harris
from stereoslam.features.prewitt import PrewittConfig, detect_prewitt
from stereoslam.features.shi_tomasi import ShiTomasiConfig, detect_shi_tomasi
from stereoslam.features.types import Features

DETECTORS = {
    "prewitt": (PrewittConfig, detect_prewitt),
    "harris": (HarrisConfig, detect_harris),
    "shi-tomasi": (ShiTomasiConfig, detect_shi_tomasi),
}


def make_config(detector: str, config=None, **params):
    """The detector's config: ``config`` (or the defaults) with ``params`` overriding fields.

    Raises
    ------
    InputError
        Unknown detector, a config of the wrong type or an unknown field name.
    """
    if detector not in DETECTORS:
        raise InputError(f"detector must be one of {sorted(DETECTORS)}; got {detector!r}")
    cls, _ = DETECTORS[detector]
    if config is None:
        config = cls()
    elif not isinstance(config, cls):
        raise InputError(f"detector {detector!r} needs a {cls.__name__}; got {type(config).__name__}")
    if params:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(params) - names)
        if unknown:
            raise ConfigError(f"unknown {cls.__name__} field(s) {unknown}; known: {sorted(names)}")
        config = dataclasses.replace(config, **params)
    return config


def detect_corners(image, detector: str = "prewitt", config=None, max_corners: int | None = None, **params) -> Features:
    """Detect corners with one of seed 000's, 001's or 002's detectors.

    Parameters
    ----------
    image : (H, W) uint8
        Grey image; a colour image raises :class:`InputError` (convert it explicitly).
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

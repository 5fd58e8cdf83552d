"""``compute_disparity``: one entry point for every dense matcher, with the shared post-processing.

The methods, their configs (frozen, paper defaults, in :mod:`.configs`), kernels and roi margins
are the rows of :data:`stereoslam.stereo.methods.MATCHERS`; :func:`compute_disparity` validates
the images, the range and the config, then calls the method's private kernel.
See :mod:`stereoslam.stereo` for the papers behind the methods.
"""

from __future__ import annotations

import numpy as np

from stereoslam._validate import config_for
from stereoslam.errors import ConfigError, InputError
from stereoslam.stereo._common import check_pair_range
from stereoslam.stereo.methods import MATCHERS, METHODS

__all__ = ["compute_disparity", "METHODS", "make_config"]

_CONFIGS = {name: spec.config for name, spec in MATCHERS.items()}


def make_config(method: str, config=None, **params):
    """The config of ``method``: ``config`` (or the defaults) with ``params`` overriding fields.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    config : dataclass, optional
        An instance of the method's config class (:attr:`MatcherSpec.config
        <stereoslam.stereo.methods.MatcherSpec.config>`); None: the paper's defaults.
    **params
        Fields to override by name.

    Returns
    -------
    dataclass
        The validated config.

    Raises
    ------
    ConfigError
        Unknown method or field, an impossible value, or post-processing the method lacks
        (``uniqueness_ratio``/``lr_check="cost"`` without a cost volume, subpixel refinement).
    InputError
        ``config`` of another method's class.
    """
    cfg = config_for("method", method, _CONFIGS, config, params)
    MATCHERS[method].check_post(cfg)
    return cfg


def _check_roi(roi, shape):
    H, W = shape
    try:
        x, y, w, h = (int(v) for v in roi)
    except (TypeError, ValueError):
        raise InputError(f"roi must be (x, y, w, h); got {roi!r}") from None
    if w <= 0 or h <= 0 or x < 0 or y < 0 or x + w > W or y + h > H:
        raise InputError(f"roi (x, y, w, h) = {(x, y, w, h)} must lie inside the {W}x{H} image with w, h > 0")
    return x, y, w, h


def compute_disparity(left, right, method: str = "sgm", min_disparity: int = 0,
                      max_disparity: int = 64, roi=None, config=None, *, scale=None,
                      **params) -> np.ndarray:
    """Dense left-referenced disparity of a rectified pair.

    Parameters
    ----------
    left, right : (H, W) or (H, W, 3) array
        Rectified images, uint8 grey or RGB (converted with ITU-R 601 weights). RGB as in
        scikit-image: convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``. Other
        dtypes need ``scale``.
    method : str
        One of :data:`METHODS` (the rows of :data:`stereoslam.stereo.methods.MATCHERS`).
    min_disparity, max_disparity : int
        Searched disparities ``d`` with ``min_disparity <= d < max_disparity`` (so
        ``max - min`` levels, as OpenCV's ``numDisparities``; see "Disparity ranges" in
        :mod:`stereoslam.stereo`); any integers with ``-W < min < max < W``.
    roi : (x, y, w, h), optional
        Compute only this region (plus the context its window needs: the crop spans the roi
        widened by the window radius and, to the left, by ``max_disparity``); the rest of the
        output is NaN. The cost scales with the crop's area. Scanline DPs (``mldp``, ``bt``) and
        SGM's paths then see only the cropped scanlines (24 rows/columns of path context for
        SGM), so their results inside the roi can differ slightly from a full-image run.
    config : dataclass, optional
        The method's config (``SADConfig``, ...); defaults to the paper's values.
    scale : float, optional
        Convert non-uint8 images with ``clip(round(image * scale), 0, 255)``.
    **params
        Override fields of the config by name (e.g. ``window=9``, ``paths=4``).

    Returns
    -------
    (H, W) float32
        ``x_right = x_left - d``; NaN where invalid: columns with no possible match
        (``x < min_disparity``), rejected or occluded pixels, outside the roi.

    Raises
    ------
    InputError
        Different shapes, non-uint8 images without ``scale``, NaN input, empty images, an
        impossible disparity range.
    ConfigError
        An unknown method or parameter, an impossible parameter value (a subclass of
        :class:`~stereoslam.errors.InputError`).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> right = rng.integers(0, 256, (40, 60), dtype=np.uint8)
    >>> left = np.roll(right, 5, axis=1)
    >>> d = compute_disparity(left, right, "sad", 0, 16)
    >>> float(np.nanmedian(d[:, 20:]))
    5.0
    """
    if not isinstance(method, str) or method not in MATCHERS:
        raise ConfigError(f"unknown method {method!r}; known methods: {', '.join(METHODS)}")
    L, R, dmin, dmax = check_pair_range(left, right, min_disparity, max_disparity, scale)
    H, W = L.shape
    cfg = make_config(method, config, **params)
    spec = MATCHERS[method]
    fn = spec.matcher()
    if roi is None:
        return _run(fn, L, R, dmin, dmax, cfg)
    x, y, w, h = _check_roi(roi, (H, W))
    m = spec.margin(cfg)
    y0, y1 = max(0, y - m), min(H, y + h + m)
    x0 = max(0, x - max(dmax, 0) - m)
    x1 = min(W, x + w + max(-dmin, 0) + m)
    sub = _run(fn, np.ascontiguousarray(L[y0:y1, x0:x1]),
               np.ascontiguousarray(R[y0:y1, x0:x1]), dmin, dmax, cfg)
    out = np.full((H, W), np.nan, np.float32)
    out[y:y + h, x:x + w] = sub[y - y0:y - y0 + h, x - x0:x - x0 + w]
    return out


def _run(fn, L, R, dmin, dmax, cfg) -> np.ndarray:
    from stereoslam.stereo import postprocess as pp

    disp = fn(L, R, dmin, dmax, cfg)
    if cfg.lr_check == "second-pass":
        disp_r = np.ascontiguousarray(fn(np.ascontiguousarray(R[:, ::-1]),
                                         np.ascontiguousarray(L[:, ::-1]), dmin, dmax, cfg)[:, ::-1])
        disp = pp.left_right_check(disp, disp_r, cfg.lr_max_diff)
    if cfg.speckle_size > 0:
        disp = pp.remove_speckles(disp, cfg.speckle_size, cfg.speckle_range)
    if cfg.median > 1:
        disp = pp.median_filter_disparity(disp, cfg.median)
    if cfg.fill == "background":
        disp = pp.fill_holes_background(disp)
    return disp

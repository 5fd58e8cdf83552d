"""``compute_disparity``: one entry point for every dense matcher, with the shared post-processing.

Methods (each with a frozen config of paper defaults in :mod:`.configs`):

- ``"sad"``: integer SAD over a square window, WTA (seeds 000, 003);
- ``"census"``: census transform + Hamming, summed over a window, WTA (seed 001);
- ``"sgm"``: semi-global matching, census or BT costs, 4 or 8 paths (Hirschmüller 2008);
- ``"mldp"``: maximum-likelihood scanline DP with 2-bit tags (Cox et al. 1996; seed 000);
- ``"bt"``: Birchfield-Tomasi pixel-to-pixel DP with its column/row propagation (seed 003);
- ``"shirai"``: variable-window correlation grown until unambiguous (seed 003);
- ``"opencv-bm"``, ``"opencv-sgbm"``: OpenCV's StereoBM / StereoSGBM through the same interface.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from stereoslam.errors import InputError
from stereoslam.stereo._common import check_pair, check_range
from stereoslam.stereo.configs import METHOD_CONFIGS

__all__ = ["compute_disparity", "METHODS", "make_config"]

METHODS = tuple(METHOD_CONFIGS)
#: methods whose kernels apply uniqueness / lr_check="cost" from their cost volume
COST_METHODS = ("sad", "census", "sgm")
#: methods with subpixel refinement
SUBPIXEL_METHODS = ("sad", "census", "sgm", "shirai")


def make_config(method: str, config=None, **params):
    """The config of ``method``: ``config`` (or the defaults) with ``params`` overriding fields."""
    if method not in METHOD_CONFIGS:
        raise InputError(f"unknown stereo method {method!r}; known methods: {', '.join(METHODS)}")
    cls = METHOD_CONFIGS[method]
    if config is None:
        config = cls()
    elif not isinstance(config, cls):
        raise InputError(f"method {method!r} takes a {cls.__name__}; got {type(config).__name__}")
    if params:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(params) - names)
        if unknown:
            raise InputError(
                f"unknown parameter(s) {', '.join(unknown)} for method {method!r}; "
                f"known: {', '.join(sorted(names))}"
            )
        config = dataclasses.replace(config, **params)
    if method not in COST_METHODS and not method.startswith("opencv"):
        if config.lr_check == "cost" or config.uniqueness_ratio:
            raise InputError(
                f"method {method!r} keeps no cost volume: uniqueness_ratio and lr_check='cost' "
                f"are not available (use lr_check='second-pass')"
            )
        if config.subpixel != "none" and method not in SUBPIXEL_METHODS:
            raise InputError(f"method {method!r} has no subpixel refinement; use subpixel='none'")
    if method.startswith("opencv") and (config.lr_check == "cost" or config.uniqueness_ratio
                                        or config.subpixel != "none"):
        raise InputError(
            f"method {method!r} applies OpenCV's own uniqueness/subpixel/LR check; set them with "
            f"cv_uniqueness_ratio and disp12_max_diff (lr_check='second-pass' is available)"
        )
    return config


def _matcher(method: str):
    if method == "sad":
        from stereoslam.stereo.block import match_sad as fn
    elif method == "census":
        from stereoslam.stereo.block import match_census as fn
    elif method == "sgm":
        from stereoslam.stereo.sgm import match_sgm as fn
    elif method == "mldp":
        from stereoslam.stereo.mldp import match_mldp as fn
    elif method == "bt":
        from stereoslam.stereo.btdp import match_bt as fn
    elif method == "shirai":
        from stereoslam.stereo.shirai import match_shirai as fn
    elif method == "opencv-bm":
        from stereoslam.stereo.opencv import match_opencv_bm as fn
    else:
        from stereoslam.stereo.opencv import match_opencv_sgbm as fn
    return fn


def _check_roi(roi, shape):
    H, W = shape
    try:
        x, y, w, h = (int(v) for v in roi)
    except (TypeError, ValueError):
        raise InputError(f"roi must be (x, y, w, h); got {roi!r}") from None
    if w <= 0 or h <= 0 or x < 0 or y < 0 or x + w > W or y + h > H:
        raise InputError(f"roi (x, y, w, h) = {(x, y, w, h)} must lie inside the {W}x{H} image with w, h > 0")
    return x, y, w, h


def _margin(method: str, cfg) -> int:
    """Rows/columns of context a pixel's result depends on (window radius plus slack)."""
    if method in ("sad", "census"):
        extra = cfg.census_window if method == "census" else (1, 1)
        return cfg.window // 2 + max(extra) // 2 + cfg.median // 2 + 1
    if method == "shirai":
        return cfg.max_window // 2 + cfg.median // 2 + 1
    if method == "opencv-bm":
        return cfg.block_size + 16  # OpenCV rounds the range up to a multiple of 16
    if method == "opencv-sgbm":
        return cfg.block_size // 2 + 24
    if method == "sgm":
        return 24 + max(cfg.census_window) // 2 + cfg.median // 2
    return 8 + cfg.median // 2


def compute_disparity(left, right, method: str = "sgm", min_disparity: int = 0,
                      max_disparity: int = 64, roi=None, config=None, *, scale=None,
                      **params) -> np.ndarray:
    """Dense left-referenced disparity of a rectified pair.

    Parameters
    ----------
    left, right : (H, W) or (H, W, 3) array
        Rectified images, uint8 grey or RGB (converted with ITU-R 601 weights). Other dtypes
        need ``scale``.
    method : str
        One of :data:`METHODS`.
    min_disparity, max_disparity : int
        Searched disparities ``d`` with ``min_disparity <= d < max_disparity`` (so
        ``max - min`` levels, as OpenCV's ``numDisparities``); any integers with
        ``-W < min < max < W``.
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
        impossible disparity range, an unknown method or parameter.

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
    if not isinstance(method, str) or method not in METHOD_CONFIGS:
        raise InputError(f"unknown stereo method {method!r}; known methods: {', '.join(METHODS)}")
    L, R = check_pair(left, right, scale)
    H, W = L.shape
    dmin, dmax = check_range(min_disparity, max_disparity, W)
    cfg = make_config(method, config, **params)
    fn = _matcher(method)
    if roi is None:
        return _run(fn, method, L, R, dmin, dmax, cfg)
    x, y, w, h = _check_roi(roi, (H, W))
    m = _margin(method, cfg)
    y0, y1 = max(0, y - m), min(H, y + h + m)
    x0 = max(0, x - max(dmax, 0) - m)
    x1 = min(W, x + w + max(-dmin, 0) + m)
    sub = _run(fn, method, np.ascontiguousarray(L[y0:y1, x0:x1]),
               np.ascontiguousarray(R[y0:y1, x0:x1]), dmin, dmax, cfg)
    out = np.full((H, W), np.nan, np.float32)
    out[y:y + h, x:x + w] = sub[y - y0:y - y0 + h, x - x0:x - x0 + w]
    return out


def _run(fn, method, L, R, dmin, dmax, cfg) -> np.ndarray:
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

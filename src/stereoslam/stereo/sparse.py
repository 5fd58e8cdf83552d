"""Sparse stereo of significant points: census descriptors at corners, minimum Hamming distance
along the scanline, uniqueness test, subpixel disparity and left-right check.

"Stereo Calculation of Significant Points Using a FPGA" [1]_ selects Shi-Tomasi points [2]_,
computes their census transform (Zabih and Woodfill [3]_) and, for
each point of one image, finds the pixel of the same scanline of the other image with the
minimum Hamming distance. Here, for each left point ``(u, v)``:

* ``candidates="all"``: every right pixel ``x = u - d``, ``min_disparity <= d < max_disparity``,
  ``x >= 0`` (left-referenced, ``x_right = x_left - d``);
  ``candidates="points"``: only the right image's own significant points on that row (within
  ``row_tolerance`` rows) in the same disparity range.
* The cost of a candidate is the Hamming distance of the census codes, summed over a
  ``(2a + 1)^2`` block around both pixels (``aggregation = a``; ``a = 0`` is the paper's
  single-code distance; the default ``a = 1``, i.e. comparing the 9 codes of the 3x3 block as one
  558-bit census vector, is what brings Motorcycle from ~88 % to > 95 % of matches within 1 px).
* ``best`` = smallest cost (ties: smaller ``d``); ``second`` = smallest cost of a candidate
  whose disparity differs from the best by >= 2 px.
* Accepted when ``best <= max_cost * (2a + 1)^2`` and ``best <= uniqueness * second``.
* Subpixel: equiangular (default) or parabolic fit through the costs at
  ``d_best - 1, d_best, d_best + 1``, clamped to +-0.5 px (``"points"``: after re-searching the
  pixel disparities within ``refine_radius`` of the point-to-point match).
* Optional left-right check (``lr_check``, off by default): from the matched right pixel, the
  best left pixel over the same range must be within ``lr_tolerance`` px of ``u``
  (``"points"``: the match must be mutual).

Defaults (``SparseStereoConfig()``): 9x7 census, 3x3 aggregation, uniqueness 0.5, mean distance
<= 16 bits per code, equiangular subpixel, no left-right check; with the Shi-Tomasi selection of
:data:`SPARSE_SHI_TOMASI` this gives ~1650 matches on Motorcycle with ~97.7 % within 1 px.

The census is computed only on the row segments the searches touch (bit-identical to
:func:`stereoslam.features.census.census_transform`), which keeps the whole step far below the
cost of one dense transform. Point coordinates are rounded to the pixel whose census is used;
the returned ``uv`` is that pixel.

The range is half-open, ``min_disparity <= d < max_disparity``, as everywhere in stereoslam
("Disparity ranges" in :mod:`stereoslam.stereo`); the kernels take its inclusive last value
``d_last = max_disparity - 1``.

References
----------
.. [1] "Stereo Calculation of Significant Points Using a FPGA".
.. [2] J. Shi and C. Tomasi, "Good features to track", CVPR 1994.
.. [3] R. Zabih and J. Woodfill, "Non-parametric local transforms for computing visual
   correspondence", ECCV 1994.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stereoslam._validate import (
    KERNEL_INT_MAX,
    as_gray_u8,
    check_bool,
    check_choice,
    check_float,
    check_int,
    check_same_shape,
)
from stereoslam.errors import ConfigError, InputError
from stereoslam.features.census import check_census_window
from stereoslam.features.detect import detect_corners
from stereoslam.features.shi_tomasi import ShiTomasiConfig
from stereoslam.features.types import Features
from stereoslam.stereo import _sparse_kernels as K

SUBPIXEL = {"none": 0, "parabola": 1, "equiangular": 2}

#: Point selection used when :func:`match_sparse` detects Shi-Tomasi points itself and no
#: ``detector_config`` is given: the paper keeps every point whose minimum eigenvalue exceeds a
#: threshold, so the threshold is low (0.1 % of the peak) and points are spaced by 5 px.
SPARSE_SHI_TOMASI = ShiTomasiConfig(quality_level=0.001, min_distance=5.0)
#: Points per image when :func:`match_sparse` detects them and ``max_corners`` is None.
SPARSE_MAX_CORNERS = 3000
CANDIDATES = ("all", "points")
STATUS_NAMES = {
    K.ACCEPTED: "accepted",
    K.REJ_NO_CANDIDATE: "no_candidate",
    K.REJ_MAX_COST: "max_cost",
    K.REJ_UNIQUENESS: "uniqueness",
    K.REJ_LR: "left_right",
}


@dataclass(frozen=True)
class SparseStereoConfig:
    """Parameters of :func:`match_sparse`.

    Attributes
    ----------
    census_window : (int, int)
        Census ``(width, height)``; 9x7 (62 bits) fills a uint64.
    aggregation : int
        Radius ``a`` of the block whose census distances are summed into one cost:
        ``(2a + 1)^2`` codes (default 1: 3x3). 0 is the paper's single-code distance.
    candidates : {"all", "points"}
        Search every right pixel of the scanline range, or only the right image's points.
    uniqueness : float
        Accept when ``best <= uniqueness * second``; 1.0 disables the test.
    max_cost : float
        Largest accepted mean Hamming distance per census code of the block (bits).
    subpixel : {"equiangular", "parabola", "none"}
    lr_check : bool
        Off by default: after the 0.5 ratio test it removes only 4 of 1651 Motorcycle matches
        and costs a census of the whole left rows.
    lr_tolerance : int
        Pixels allowed between ``u`` and the back-matched left pixel.
    row_tolerance : int
        ``"points"`` only: right points may lie this many rows off the left point's row.
    refine_radius : int
        ``"points"`` only: after a point-to-point match, re-search the pixel disparities within
        this radius of it with the same block cost and fit the subpixel offset (0: keep the
        integer point-to-point disparity).
    """

    census_window: tuple[int, int] = (9, 7)
    aggregation: int = 1
    candidates: str = "all"
    uniqueness: float = 0.5
    max_cost: float = 16.0
    subpixel: str = "equiangular"
    lr_check: bool = False
    lr_tolerance: int = 1
    row_tolerance: int = 0
    refine_radius: int = 1

    def __post_init__(self):
        try:
            w, h = check_census_window(self.census_window)
        except InputError as exc:
            raise ConfigError(str(exc)) from None
        object.__setattr__(self, "census_window", (w, h))
        check_choice("candidates", self.candidates, CANDIDATES)
        check_float("uniqueness", self.uniqueness, 0, 1, lo_open=True)
        check_float("max_cost (bits)", self.max_cost, 0, 64)
        check_choice("subpixel", self.subpixel, tuple(SUBPIXEL))
        check_bool("lr_check", self.lr_check)
        for name, hi in (("aggregation", 4), ("lr_tolerance", KERNEL_INT_MAX), ("refine_radius", 8),
                         ("row_tolerance", KERNEL_INT_MAX)):  # stored as int: the kernels take int64
            object.__setattr__(self, name, check_int(name, getattr(self, name), 0, hi))


@dataclass(frozen=True)
class SparseMatches:
    """Accepted sparse correspondences, left-referenced.

    Attributes
    ----------
    uv : (M, 2) float32
        Left pixels (integer-valued: the census centres).
    disparity : (M,) float32
        Pixels, ``x_right = u - d`` (subpixel when enabled).
    cost : (M,) int32
        Best (block-summed) Hamming distance.
    second_cost : (M,) int32
        Best distance at least 2 px away in disparity (-1: no such candidate).
    score : (M,) float32
        The left detector's score of the point.
    descriptor : (M,) uint64
        Left census code.
    index : (M,) int64
        Index of each match in the left features.
    n_points : int
        Number of left points tried.
    rejected : dict
        Count of rejected points per reason (``no_candidate``, ``max_cost``, ``uniqueness``,
        ``left_right``).
    """

    uv: np.ndarray
    disparity: np.ndarray
    cost: np.ndarray
    second_cost: np.ndarray
    score: np.ndarray
    descriptor: np.ndarray
    index: np.ndarray
    n_points: int
    rejected: dict

    def __len__(self) -> int:
        return int(self.uv.shape[0])

    def to_disparity_map(self, shape) -> np.ndarray:
        """(H, W) float32 map with the matches' disparities, NaN elsewhere."""
        out = np.full(tuple(shape), np.nan, np.float32)
        u = self.uv[:, 0].astype(np.int64)
        v = self.uv[:, 1].astype(np.int64)
        out[v, u] = self.disparity
        return out


def _check_disparity_range(min_disparity, max_disparity, width) -> tuple[int, int]:
    """Validate the half-open range ``[min_disparity, max_disparity)`` (the dense matchers'
    convention) and return ``(dmin, d_last)``, the closed range ``[dmin, d_last]`` the kernels
    search (``d_last = max_disparity - 1``)."""
    for name, val in (("min_disparity", min_disparity), ("max_disparity", max_disparity)):
        if isinstance(val, bool) or not isinstance(val, int | np.integer):
            raise InputError(f"{name} must be an integer; got {val!r}")
    if min_disparity < 0 or max_disparity <= min_disparity:
        raise InputError(
            f"need 0 <= min_disparity < max_disparity; got {min_disparity} and {max_disparity}"
        )
    if max_disparity >= width:
        raise InputError(f"max_disparity must be smaller than the image width {width}; got {max_disparity}")
    return int(min_disparity), int(max_disparity) - 1


def _point_pixels(features: Features, shape, name: str):
    if not isinstance(features, Features):
        raise InputError(f"{name} must be a Features result; got {type(features).__name__}")
    h, w = shape
    if len(features) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if not np.all(np.isfinite(features.uv)):
        raise InputError(f"{name}.uv holds non-finite coordinates")
    u = np.rint(features.uv[:, 0]).astype(np.int64)
    v = np.rint(features.uv[:, 1]).astype(np.int64)
    if np.any((u < 0) | (u >= w) | (v < 0) | (v >= h)):
        raise InputError(f"{name} has points outside the {w}x{h} image")
    return u, v


def _census_blocks(img, us, vs, x0, x1, agg, win, out):
    """Census on rows ``v - agg .. v + agg`` over columns ``[u + x0 - agg, u + x1 + agg]``."""
    h, w = img.shape
    if len(us) == 0:
        return
    dys = np.arange(-agg, agg + 1)
    rows = np.clip((vs[None, :] + dys[:, None]).ravel(), 0, h - 1)
    a = np.tile(us + x0 - agg, len(dys))
    b = np.tile(us + x1 + agg, len(dys))
    if x0 == x1 == 0 and agg <= 2:
        # short, rarely overlapping blocks around points: no merge needed (an overlap only
        # recomputes identical codes)
        K.census_segments(img, rows.astype(np.int64), np.clip(a, 0, w - 1).astype(np.int64),
                          np.clip(b, 0, w - 1).astype(np.int64), win[0], win[1], out)
        return
    r, sa, sb = K.merge_intervals(rows.astype(np.int64), a.astype(np.int64), b.astype(np.int64), w)
    rows_touched = np.unique(r)
    if (sb - sa + 1).sum() > 0.6 * len(rows_touched) * w:
        # dense enough: whole rows are cheaper than many short segments
        r = rows_touched.astype(np.int64)
        sa = np.zeros(len(r), np.int64)
        sb = np.full(len(r), w - 1, np.int64)
    K.census_segments(img, r, sa, sb, win[0], win[1], out)


def _census_points(img, us, vs, win, out):
    _census_blocks(img, us, vs, 0, 0, 0, win, out)


def census_at(image, uv, window=(9, 7)) -> np.ndarray:
    """Census codes of ``image`` at integer pixels ``uv`` (equal to
    ``census_transform(image, window)[v, u]``).

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8
        Grey or RGB (as scikit-image; convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``).
    uv : (N, 2) int or float (rounded)
    window : (int, int)

    Returns
    -------
    (N,) uint64
    """
    img = as_gray_u8(image, "image")
    w, h = check_census_window(window)
    f = Features(uv=np.asarray(uv, np.float32).reshape(-1, 2), score=np.zeros(len(np.asarray(uv).reshape(-1, 2))))
    us, vs = _point_pixels(f, img.shape, "uv")
    out = np.zeros(img.shape, np.uint64)
    _census_points(img, us, vs, (w, h), out)
    return out[vs, us]


def match_sparse(
    left,
    right,
    features_left: Features | None = None,
    detector: str = "shi-tomasi",
    min_disparity: int = 0,
    max_disparity: int = 64,
    config: SparseStereoConfig | None = None,
    *,
    features_right: Features | None = None,
    detector_config=None,
    max_corners: int | None = None,
) -> SparseMatches:
    """Match significant left points along the scanline by census Hamming distance.

    The method of "Stereo Calculation of Significant Points Using a FPGA" (see the module's
    references), with the block cost, uniqueness test and subpixel fit of
    :class:`SparseStereoConfig`.

    Parameters
    ----------
    left, right : (H, W) or (H, W, 3) uint8
        Rectified pair, grey or RGB (converted with the package's one rule,
        :func:`stereoslam._validate.as_gray_u8`; OpenCV's BGR needs ``cv2.COLOR_BGR2RGB`` first).
    features_left : Features, optional
        Left points; detected with ``detector`` when omitted.
    detector : {"shi-tomasi", "harris", "prewitt"}
        Detector for missing point sets (the paper uses Shi-Tomasi).
    min_disparity, max_disparity : int
        Searched disparities ``min_disparity <= d < max_disparity`` (half-open, as the dense
        matchers), ``0 <= min < max < W``.
    config : SparseStereoConfig, optional
    features_right : Features, optional
        Right points for ``candidates="points"`` (detected when omitted).
    detector_config : detector config, optional
        Passed to :func:`stereoslam.features.detect_corners`; None: the detector's defaults,
        except Shi-Tomasi, which uses :data:`SPARSE_SHI_TOMASI`.
    max_corners : int, optional
        Cap on detected points per image; None: :data:`SPARSE_MAX_CORNERS`.

    Returns
    -------
    SparseMatches
        Accepted matches in the order of ``features_left``.
    """
    cfg = config or SparseStereoConfig()
    if not isinstance(cfg, SparseStereoConfig):
        raise InputError(f"config must be a SparseStereoConfig; got {type(cfg).__name__}")
    L = as_gray_u8(left, "left")
    R = as_gray_u8(right, "right")
    check_same_shape(L, R)
    h, w = L.shape
    dmin, d_last = _check_disparity_range(min_disparity, max_disparity, w)
    if max_corners is None:
        max_corners = SPARSE_MAX_CORNERS
    if detector_config is None and detector == "shi-tomasi":
        detector_config = SPARSE_SHI_TOMASI
    if features_left is None:
        features_left = detect_corners(L, detector, detector_config, max_corners=max_corners)
    ul, vl = _point_pixels(features_left, L.shape, "features_left")
    win = cfg.census_window
    n = len(ul)
    cl = np.empty(L.shape, np.uint64)
    cr = np.empty(L.shape, np.uint64)
    rejected = dict.fromkeys(("no_candidate", "max_cost", "uniqueness", "left_right"), 0)
    if n == 0:
        return _empty(rejected)
    agg = cfg.aggregation
    max_cost = int(math.floor(cfg.max_cost * (2 * agg + 1) ** 2))
    if cfg.candidates == "all" and cfg.lr_check:
        # the back search will touch most of these rows anyway: census them whole, once
        _census_blocks(L, ul, vl, -w, w, agg, win, cl)
    else:
        _census_blocks(L, ul, vl, 0, 0, agg, win, cl)
    if cfg.candidates == "all":
        _census_blocks(R, ul, vl, -d_last, -dmin, agg, win, cr)
        costs = np.empty((n, d_last - dmin + 1), np.int32)
        disp, dint, best, second, status = K.scanline_search(
            cl, cr, ul, vl, dmin, d_last, agg, max_cost, cfg.uniqueness, SUBPIXEL[cfg.subpixel], costs
        )
        if cfg.lr_check:
            acc = status == K.ACCEPTED
            ok = K.lr_check(cl, cr, ul, vl, dint, dmin, d_last, agg, cfg.lr_tolerance, costs)
            status = np.where(acc & ~ok, K.REJ_LR, status).astype(np.int8)
    else:
        if features_right is None:
            features_right = detect_corners(R, detector, detector_config, max_corners=max_corners)
        ur, vr = _point_pixels(features_right, R.shape, "features_right")
        if len(ur) == 0:
            rejected["no_candidate"] = n
            return _empty(rejected, n)
        order = np.lexsort((ur, vr))
        ur, vr = ur[order], vr[order]
        _census_blocks(R, ur, vr, 0, 0, agg, win, cr)
        rows = np.arange(h)
        rs = np.searchsorted(vr, rows, side="left").astype(np.int64)
        re = np.searchsorted(vr, rows, side="right").astype(np.int64)
        idx, best, second, status = K.point_search(
            cl, cr, ul, vl, ur, vr, rs, re, dmin, d_last, 1, cfg.row_tolerance, agg, max_cost,
            cfg.uniqueness,
        )
        disp = np.full(n, np.nan, np.float32)
        hit = idx >= 0
        disp[hit] = (ul[hit] - ur[idx[hit]]).astype(np.float32)
        if cfg.refine_radius > 0 and hit.any():
            # the two detectors localise a corner independently (+-1 px): re-search around it
            r_ = cfg.refine_radius
            d0 = np.where(hit, ul - ur[np.maximum(idx, 0)], -1).astype(np.int64)
            _census_blocks(R, ul[hit] - d0[hit], vl[hit], -r_, r_, agg, win, cr)
            disp = K.refine_local(cl, cr, ul, vl, d0, r_, dmin, d_last, agg, SUBPIXEL[cfg.subpixel])
        if cfg.lr_check:
            o2 = np.lexsort((ul, vl))
            rs2 = np.searchsorted(vl[o2], rows, side="left").astype(np.int64)
            re2 = np.searchsorted(vl[o2], rows, side="right").astype(np.int64)
            back, _, _, _ = K.point_search(
                cr, cl, ur, vr, ul[o2], vl[o2], rs2, re2, dmin, d_last, -1, cfg.row_tolerance, agg,
                1 << 30, 1.0,
            )
            back_left = np.where(back >= 0, o2[np.maximum(back, 0)], -1)
            mutual = np.zeros(n, bool)
            mutual[hit] = back_left[idx[hit]] == np.flatnonzero(hit)
            status = np.where(hit & ~mutual, K.REJ_LR, status).astype(np.int8)
    for code, name in STATUS_NAMES.items():
        if code != K.ACCEPTED:
            rejected[name] = int(np.count_nonzero(status == code))
    keep = np.flatnonzero(status == K.ACCEPTED)
    return SparseMatches(
        uv=np.stack([ul[keep], vl[keep]], axis=1).astype(np.float32),
        disparity=disp[keep].astype(np.float32),
        cost=best[keep],
        second_cost=second[keep],
        score=features_left.score[keep],
        descriptor=cl[vl[keep], ul[keep]],
        index=keep.astype(np.int64),
        n_points=n,
        rejected=rejected,
    )


def _empty(rejected, n=0) -> SparseMatches:
    return SparseMatches(
        uv=np.zeros((0, 2), np.float32),
        disparity=np.zeros(0, np.float32),
        cost=np.zeros(0, np.int32),
        second_cost=np.zeros(0, np.int32),
        score=np.zeros(0, np.float32),
        descriptor=np.zeros(0, np.uint64),
        index=np.zeros(0, np.int64),
        n_points=n,
        rejected=rejected,
    )

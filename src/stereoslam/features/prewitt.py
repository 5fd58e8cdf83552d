"""Kalomiros and Lygouras's corners: AND of Prewitt horizontal and vertical edges, thinned by a
Prewitt rule.

Steps, each available as an integer map for a bit-exact hardware model
(:func:`prewitt_corner_maps`):

1. Prewitt 3x3 gradients in integer arithmetic (:func:`stereoslam.imgproc.prewitt`, 1-pixel
   zero frame as a line-buffer design gives): ``gx`` right minus left column, ``gy`` bottom
   minus top row, each in ``[-765, 765]``.
2. Binary edge maps: vertical edges ``edge_v = |gx| > T``, horizontal edges ``edge_h = |gy| > T``
   (integer ``T``, ``edge_threshold``).
3. ``and_map = edge_h AND edge_v`` ("thick white spots at the cross-section of horizontal and
   vertical edges").
4. Thinning, rules a-c of the paper, iterated (all pixels updated in parallel per pass) until no
   pixel changes: a. correlate the 3x3 area of the binary map with the horizontal Prewitt mask,
   b. with the vertical one, c. IF the centre is 0 OR one of the two results "is greater than 1"
   THEN the centre is 0 ELSE 1. The default ``rule="signed"`` reads "greater than 1" literally
   (signed results, masks oriented as in step 1): it never deletes a whole 8-connected blob (its
   bottom-most, then right-most pixel always has both results <= 1) and shrinks it towards
   that corner; a 2x2 spot becomes its bottom-right pixel. ``rule="absolute"`` uses
   ``|result| > 1``: symmetric erosion to the blob centre, but blobs of even width vanish.
5. One point per remaining 8-connected blob: its centroid; the score is the largest corner
   strength ``min(|gx|, |gy|)`` over the blob's pixels.

The paper gives no threshold; the default 96 corresponds to a step of 32 grey levels across a
straight edge (a step of ``h`` gives ``3 h``).

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import KERNEL_INT_MAX, as_gray_u8, check_bool, check_choice, check_int
from stereoslam.errors import InputError
from stereoslam.features import _kernels
from stereoslam.features.nms import refine_subpixel
from stereoslam.features.types import Features
from stereoslam.imgproc._kernels import BORDER_ZERO, gradient3x3_u8

THINNING_RULES = {"signed": _kernels.THIN_SIGNED, "absolute": _kernels.THIN_ABSOLUTE}


@dataclass(frozen=True)
class PrewittConfig:
    """Parameters of :func:`detect_prewitt`.

    Attributes
    ----------
    edge_threshold : int
        Integer threshold ``T`` on ``|gx|`` and ``|gy|`` (0..764).
    rule : {"signed", "absolute"}
        Reading of the thinning rule's "greater than 1" (see module docstring).
    max_iterations : int
        Upper bound on thinning passes (>= 1); the loop stops earlier once stable.
    subpixel : bool
        Refine each point with a per-axis parabola through the corner strength
        ``min(|gx|, |gy|)`` restricted to the AND map.
    """

    edge_threshold: int = 96
    rule: str = "signed"
    max_iterations: int = 64
    subpixel: bool = False

    def __post_init__(self):
        check_int("edge_threshold", self.edge_threshold, 0, 764)
        check_choice("rule", self.rule, tuple(THINNING_RULES))
        check_int("max_iterations", self.max_iterations, 1, KERNEL_INT_MAX)
        check_bool("subpixel", self.subpixel)


@dataclass(frozen=True)
class PrewittCornerMaps:
    """Every intermediate map of Kalomiros and Lygouras's corner detector.

    Attributes
    ----------
    gx, gy : (H, W) int16
        Prewitt gradients (zero 1-pixel frame).
    edge_v, edge_h : (H, W) uint8
        0/1 vertical-edge (``|gx| > T``) and horizontal-edge (``|gy| > T``) maps.
    and_map : (H, W) uint8
        ``edge_h & edge_v``.
    thinned : (H, W) uint8
        ``and_map`` after thinning until stable.
    iterations : int
        Thinning passes that changed at least one pixel.
    """

    gx: np.ndarray
    gy: np.ndarray
    edge_v: np.ndarray
    edge_h: np.ndarray
    and_map: np.ndarray
    thinned: np.ndarray
    iterations: int

    @property
    def strength(self) -> np.ndarray:
        """(H, W) int16 corner strength ``min(|gx|, |gy|)`` where ``and_map`` is 1, else 0."""
        s = np.minimum(np.abs(self.gx), np.abs(self.gy))
        return np.where(self.and_map != 0, s, 0).astype(np.int16)


def thin_corner_map(and_map, rule: str = "signed", max_iterations: int = 64) -> tuple[np.ndarray, int]:
    """Kalomiros and Lygouras's thinning rule a-c iterated until stable.

    Parameters
    ----------
    and_map : (H, W) bool or 0/1 integer array
    rule : {"signed", "absolute"}
    max_iterations : int

    Returns
    -------
    thinned : (H, W) uint8 0/1
    iterations : int
        Passes that changed something.
    """
    m = np.asarray(and_map)
    if m.ndim != 2 or m.size == 0:
        raise InputError(f"and_map must be a non-empty (H, W) array; got shape {m.shape}")
    if m.dtype != bool and (m.dtype.kind not in "iu" or m.min() < 0 or m.max() > 1):
        raise InputError("and_map must be boolean or hold only 0 and 1")
    if rule not in THINNING_RULES:
        raise InputError(f"rule must be one of {sorted(THINNING_RULES)}; got {rule!r}")
    if not isinstance(max_iterations, int) or max_iterations < 1:
        raise InputError(f"max_iterations must be an integer >= 1; got {max_iterations!r}")
    src = np.ascontiguousarray(m, dtype=np.uint8)
    out, n = _kernels.thin_until_stable(src, THINNING_RULES[rule], max_iterations)
    return out, int(n)


def prewitt_corner_maps(image, config: PrewittConfig | None = None) -> PrewittCornerMaps:
    """All integer intermediate maps of the Prewitt-AND corner detector.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8
        Grey, or RGB as scikit-image (converted to grey with ITU-R 601 weights, as at every image
        door); convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``.
    config : PrewittConfig, optional

    Returns
    -------
    PrewittCornerMaps
    """
    cfg = config or PrewittConfig()
    img = as_gray_u8(image, "image")
    gx, gy = gradient3x3_u8(img, 1, BORDER_ZERO)
    t = np.int16(cfg.edge_threshold)
    edge_v = (np.abs(gx) > t).astype(np.uint8)
    edge_h = (np.abs(gy) > t).astype(np.uint8)
    and_map = edge_v & edge_h
    thinned, n = thin_corner_map(and_map, cfg.rule, cfg.max_iterations)
    return PrewittCornerMaps(gx, gy, edge_v, edge_h, and_map, thinned, n)


def blob_points(thinned: np.ndarray, strength: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One point per 8-connected blob of ``thinned``: centroid and maximum ``strength``.

    Returns ``uv (N, 2) float32`` and ``score (N,) float32`` sorted by descending score (ties in
    raster order of the blobs' first pixels)."""
    cu, cv, smax = _kernels.blob_centroids(np.ascontiguousarray(thinned, dtype=np.uint8),
                                           np.ascontiguousarray(strength))
    n = len(cu)
    uv = np.stack([cu, cv], axis=1).astype(np.float32)
    score = smax.astype(np.float32)
    order = np.lexsort((np.arange(n), -smax))
    return uv[order], score[order]


def detect_prewitt(image, config: PrewittConfig | None = None, max_corners: int | None = None) -> Features:
    """Kalomiros and Lygouras's Prewitt-AND corners with the thinning rule.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8
        Grey, or RGB as scikit-image (converted to grey with ITU-R 601 weights, as at every image
        door); convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``.
    config : PrewittConfig, optional
    max_corners : int or None
        Keep the strongest ``max_corners`` points.

    Returns
    -------
    Features
        ``score`` = blob's largest ``min(|gx|, |gy|)``, strongest first.
    """
    cfg = config or PrewittConfig()
    if max_corners is not None and (not isinstance(max_corners, int | np.integer) or max_corners < 0):
        raise InputError(f"max_corners must be an integer >= 0 or None; got {max_corners!r}")
    maps = prewitt_corner_maps(image, cfg)
    strength = maps.strength
    uv, score = blob_points(maps.thinned, strength)
    if max_corners is not None:
        uv, score = uv[:max_corners], score[:max_corners]
    if cfg.subpixel and len(uv):
        # refine from the blob's strongest surviving pixel nearest the centroid
        uv = refine_subpixel(strength.astype(np.float32), np.rint(uv))
    return Features(uv=uv, score=score, detector="prewitt")
